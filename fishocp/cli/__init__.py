"""The ``fishocp`` command line: ``solve``, ``gains``, ``simulate``, ``sweep``, ``codegen`` and ``reproduce``, one module per command.

Importing this package registers every command on :data:`app`.
"""
from . import codegen, gains, reproduce, simulate, solve, sweep  # noqa: F401  (register the commands)
from .app import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, app, main
from .solve import solve_file

__all__ = ["app", "main", "solve_file", "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT"]
