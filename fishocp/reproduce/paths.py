"""Where the project's problem files are: ``problems/`` beside the package (a source checkout or editable install)."""
from __future__ import annotations

import os
from pathlib import Path

from fishocp.core.errors import ConfigError

__all__ = ["project_root", "problem_path"]

_ENV = "FISHOCP_ROOT"


def project_root() -> Path:
    """The directory holding ``problems/``: ``$FISHOCP_ROOT``, the package's parent, or the working directory.

    Raises
    ------
    ConfigError
        None of them holds a ``problems/`` directory (an installed wheel without the sources).
    """
    candidates = [Path(os.environ[_ENV])] if os.environ.get(_ENV) else []
    candidates += [Path(__file__).resolve().parents[2], Path.cwd()]
    for root in candidates:
        if (root / "problems").is_dir():
            return root
    raise ConfigError(f"no problems/ directory found (looked in {', '.join(str(c) for c in candidates)}); "
                      f"run from a fishocp source checkout or set {_ENV}")


def problem_path(name: str) -> Path:
    """``problems/<name>`` of the project (``name`` may include a subdirectory)."""
    return project_root() / "problems" / name
