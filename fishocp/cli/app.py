"""The ``fishocp`` Typer application, its exit codes and the error boundary shared by every command.

Exit codes: 0 success (every result has an ok status), 1 a solver or scenario did
not reach a usable result, 2 bad input (file, schema, values, unknown solver, an
output path that cannot be written).  Whatever goes wrong, a command prints one
line on stderr (``--json``: one JSON error object on stdout) and never a
traceback.  Command modules register themselves on :data:`app`; :mod:`fishocp.cli`
imports them.
"""
from __future__ import annotations

import contextlib
import json
import re
import sys
from collections.abc import Iterator
from typing import Any

import typer

__all__ = ["app", "main", "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT", "fail", "guard", "error_line", "emit_json",
           "warn"]

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Optimal control and MPC for bio-inspired underwater robots.")

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


@app.callback()
def _root() -> None:
    """Optimal control and MPC for bio-inspired underwater robots."""


def error_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line (newlines folded), never empty."""
    text = str(exc) or type(exc).__name__
    return re.sub(r"\s*\n\s*", "; ", text.strip())


def emit_json(obj: Any) -> None:
    """Print ``obj`` as exactly one JSON object on stdout (non-finite numbers as ``null``/``"inf"``)."""
    try:
        text = json.dumps(obj, allow_nan=False)
    except (TypeError, ValueError):
        from fishocp.core.serialize import jsonable

        text = json.dumps(jsonable(obj), allow_nan=False, default=str)
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def warn(text: str) -> None:
    """One unwrapped line on stderr."""
    sys.stderr.write(text.replace("\n", "; ") + "\n")
    sys.stderr.flush()


def fail(exc: BaseException, as_json: bool, code: int, kind: str | None = None) -> None:
    """Report ``exc`` (one JSON error object on stdout with ``--json``, else one line on stderr) and exit ``code``."""
    kind = kind or type(exc).__name__
    message = error_line(exc)
    if as_json:
        emit_json({"error": {"type": kind, "message": message, "exit_code": code}})
    else:
        warn(f"error ({kind}): {message}")
    raise typer.Exit(code)


def _classify(exc: BaseException) -> tuple[int, str | None, str | None]:
    """Exit code, type name and message override for an exception that escaped a command."""
    from fishocp.core.errors import BackendUnavailable, ConfigError, FishocpError, ProblemError

    if isinstance(exc, (ConfigError, ProblemError, BackendUnavailable)):
        return EXIT_BAD_INPUT, None, None
    if isinstance(exc, FishocpError):  # SolveFailed, NoSolution: a result that is not usable
        return EXIT_FAILED, None, None
    if isinstance(exc, OSError):
        where = exc.filename if exc.filename is not None else "a file"
        return EXIT_BAD_INPUT, "ConfigError", f"{where}: {exc.strerror or exc}"
    if isinstance(exc, MemoryError):
        return EXIT_BAD_INPUT, "ProblemError", "the problem asks for more memory than there is; reduce its sizes"
    if isinstance(exc, RecursionError):
        return EXIT_BAD_INPUT, "ConfigError", "the input is nested too deeply"
    if isinstance(exc, OverflowError):
        return EXIT_BAD_INPUT, "ProblemError", f"a value is too large: {exc}"
    return EXIT_FAILED, "InternalError", f"{type(exc).__name__}: {error_line(exc)} (please report this)"


def _passthrough() -> tuple[type[BaseException], ...]:
    """The command-line framework's own exits and usage errors, which :func:`guard` lets through.

    Typer up to 0.2x raises click's classes (click is then its dependency); later versions carry
    their own (``typer.Exit``, ``typer.Abort``, ``typer.TyperException``) and need no click.
    """
    kinds: list[type[BaseException]] = [typer.Exit, typer.Abort]
    if hasattr(typer, "TyperException"):
        kinds.append(typer.TyperException)
    try:
        import click
    except ImportError:
        return tuple(kinds)
    return (*kinds, click.exceptions.Exit, click.exceptions.Abort, click.ClickException)


@contextlib.contextmanager
def guard(as_json: bool) -> Iterator[None]:
    """Turn anything raised inside into one error line (or JSON object) and its exit code.

    ``typer.Exit`` passes through; fishocp's bad-input errors exit 2, other fishocp
    errors 1; ``OSError`` (an unreadable path), ``MemoryError``, ``RecursionError``
    and ``OverflowError`` exit 2 naming what was too large; anything else is an
    internal error, exit 1, still without a traceback.
    """
    try:
        yield
    except _passthrough():
        raise
    except KeyboardInterrupt:
        raise typer.Exit(130) from None
    except Exception as exc:  # noqa: BLE001 - the boundary of the command line
        code, kind, message = _classify(exc)
        fail(exc if message is None else _Message(message), as_json, code, kind or type(exc).__name__)


class _Message(Exception):
    """An error whose message was rewritten for the command line."""


def main() -> None:
    """Console-script entry point."""
    from . import codegen, gains, reproduce, simulate, solve, sweep  # noqa: F401  (register the commands)

    try:
        app()
    except KeyboardInterrupt:  # pragma: no cover
        sys.exit(130)
