"""The ``fishocp`` Typer application, its exit codes and the error printer shared by every command.

Exit codes: 0 success, 1 a solver or scenario did not reach a usable result, 2 bad
input (file, schema, values, unknown solver).  Command modules register themselves
on :data:`app`; :mod:`fishocp.cli` imports them.
"""
from __future__ import annotations

import json
import sys

import typer

__all__ = ["app", "main", "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "fail"]

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Optimal control and MPC for bio-inspired underwater robots.")

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


@app.callback()
def _root() -> None:
    """Optimal control and MPC for bio-inspired underwater robots."""


def fail(exc: Exception, as_json: bool, code: int) -> None:
    """Report ``exc`` (one JSON error object on stdout with ``--json``, else one line on stderr) and exit ``code``."""
    kind = type(exc).__name__
    if as_json:
        print(json.dumps({"error": {"type": kind, "message": str(exc)}}))
    else:
        from rich.console import Console
        from rich.markup import escape

        Console(stderr=True).print(f"[red]error[/] ({kind}): {escape(str(exc))}", markup=True, highlight=False)
    raise typer.Exit(code)


def main() -> None:
    """Console-script entry point."""
    from . import gains, simulate, solve, sweep  # noqa: F401  (register the commands)

    try:
        app()
    except KeyboardInterrupt:  # pragma: no cover
        sys.exit(130)
