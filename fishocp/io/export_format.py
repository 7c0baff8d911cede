"""The output formats of ``fishocp gains`` (a module of its own so the command line can name them cheaply)."""
from __future__ import annotations

import enum

__all__ = ["ExportFormat"]


class ExportFormat(enum.StrEnum):
    """Output formats of ``fishocp gains``."""

    TABLE = "table"
    JSON = "json"
    YAML = "yaml"
    C_HEADER = "c-header"
