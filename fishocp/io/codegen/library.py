"""A generated C library: its files, written to a directory atomically, and its manifest.

Every generator returns a :class:`LibraryFiles` (file name -> text, plus what to compile);
:func:`write_library` writes it into a fresh temporary sibling of the target directory
and renames it into place, so a failure leaves either the old directory or nothing,
never a half-written library.
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from fishocp.core.errors import ProblemError

from .cwriter import Precision, fishocp_version

__all__ = ["LibraryFiles", "GeneratedLibrary", "write_library"]

MANIFEST = "fishocp_codegen.json"
"""Name of the manifest written beside the sources (kind, prefix, precision, files, include dirs)."""


@dataclass(frozen=True)
class LibraryFiles:
    """What a generator produced, before it is written.

    Attributes
    ----------
    kind
        Controller family (``"osfc"``, ``"petc"``, ``"pid"``, ``"mpc"``, ``"model"``).
    prefix
        Prefix of every exported C name.
    precision
        :class:`Precision`.
    files
        Relative path -> text (``/``-separated paths).
    sources
        The ``.c`` files to compile, relative paths.
    headers
        The public headers, relative paths.
    include_dirs
        Directories to pass with ``-I``, relative (``"."`` is the library directory).
    info
        JSON-safe details for the manifest (dimensions, names, sample time, solver).
    """

    kind: str
    prefix: str
    precision: Precision
    files: Mapping[str, str]
    sources: tuple[str, ...]
    headers: tuple[str, ...]
    include_dirs: tuple[str, ...] = (".",)
    info: Mapping[str, Any] = field(default_factory=dict)

    def manifest(self) -> dict[str, Any]:
        """The manifest as a dictionary (what :data:`MANIFEST` holds)."""
        return {"generator": f"fishocp {fishocp_version()}", "kind": self.kind, "prefix": self.prefix,
                "precision": self.precision.value, "headers": list(self.headers), "sources": list(self.sources),
                "include_dirs": list(self.include_dirs), "info": dict(self.info)}


@dataclass(frozen=True)
class GeneratedLibrary:
    """A library on disk.

    Attributes
    ----------
    directory
        Where it was written.
    kind, prefix, precision, sources, headers, include_dirs, info
        As in :class:`LibraryFiles`; paths are absolute here.
    """

    directory: Path
    kind: str
    prefix: str
    precision: Precision
    sources: tuple[Path, ...]
    headers: tuple[Path, ...]
    include_dirs: tuple[Path, ...]
    info: Mapping[str, Any]

    @classmethod
    def load(cls, directory: str | os.PathLike[str]) -> GeneratedLibrary:
        """Read a library back from its manifest.

        Raises
        ------
        ProblemError
            No manifest in ``directory``.
        """
        d = Path(directory)
        try:
            data = json.loads((d / MANIFEST).read_text())
        except (OSError, ValueError) as exc:
            raise ProblemError(f"{d}: not a generated library ({MANIFEST} unreadable: {exc})") from exc
        return cls(directory=d, kind=data["kind"], prefix=data["prefix"], precision=Precision(data["precision"]),
                   sources=tuple(d / s for s in data["sources"]), headers=tuple(d / h for h in data["headers"]),
                   include_dirs=tuple(d / i for i in data["include_dirs"]), info=data.get("info", {}))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary (paths as strings)."""
        return {"directory": str(self.directory), "kind": self.kind, "prefix": self.prefix,
                "precision": self.precision.value, "headers": [str(h) for h in self.headers],
                "sources": [str(s) for s in self.sources], "include_dirs": [str(i) for i in self.include_dirs],
                "info": dict(self.info)}


def write_library(lib: LibraryFiles, directory: str | os.PathLike[str], *, force: bool = False) -> GeneratedLibrary:
    """Write ``lib`` into ``directory`` atomically.

    The files go to a temporary directory beside ``directory``, which is then renamed
    into place; an existing ``directory`` is replaced only with ``force`` (and only
    after the new one is complete).

    Raises
    ------
    ProblemError
        ``directory`` exists and ``force`` is false, or it is a file, or it cannot be written.
    """
    target = Path(directory).absolute()
    if target.exists() and not target.is_dir():
        raise ProblemError(f"`{target}` exists and is not a directory")
    if target.exists() and not force:
        raise ProblemError(f"`{target}` exists; pass force=True (--force) to replace it")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial", dir=target.parent))
    except OSError as exc:
        raise ProblemError(f"cannot create the output directory beside `{target}`: {exc}") from exc
    try:
        for rel, text in sorted(lib.files.items()):
            path = tmp / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            with open(path, "w", encoding="utf-8", newline="\n") as fh:
                fh.write(text if text.endswith("\n") else text + "\n")
        (tmp / MANIFEST).write_text(json.dumps(lib.manifest(), indent=2, sort_keys=True) + "\n", encoding="utf-8")
        os.chmod(tmp, 0o755)
        old = None
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent))
            os.rmdir(old)
            os.replace(target, old)
        os.replace(tmp, target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        raise ProblemError(f"cannot write the library to `{target}`: {exc}") from exc
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return GeneratedLibrary(directory=target, kind=lib.kind, prefix=lib.prefix, precision=lib.precision,
                            sources=tuple(target / s for s in lib.sources),
                            headers=tuple(target / h for h in lib.headers),
                            include_dirs=tuple(target / i for i in lib.include_dirs), info=dict(lib.info))
