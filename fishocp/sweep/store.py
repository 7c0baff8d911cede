"""A sweep's output directory: manifest, Parquet part files written atomically, resume, reading back.

Layout of ``DIR``::

    sweep.json                 manifest: what was swept (the fingerprint decides whether a re-run resumes)
    rows/part-<task>.parquet   the rows of one task
    summary.json               the summary of the last complete run

A part file is written under a temporary name, flushed to disk and renamed
(``os.replace``, atomic on POSIX): a part file is either absent or complete.  A task whose
part file exists is finished and is skipped on a re-run; one that was running when the
process died left at most a temporary file, which the re-run deletes before redoing the
task.  Task names are deterministic, so a row can never be written twice.  A lock on
``DIR/.lock`` keeps two sweeps from writing into one directory at once (the kernel drops it
when the process dies, even by SIGKILL).
"""
from __future__ import annotations

import contextlib
import json
import os
import uuid
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from fishocp.core.errors import ConfigError

__all__ = ["Store", "read_rows", "read_sweep", "MANIFEST", "ROWS", "SORT_KEYS"]

MANIFEST = "sweep.json"
ROWS = "rows"
SORT_KEYS = ("point", "entry", "run")
_PREFIX, _SUFFIX, _TMP = "part-", ".parquet", ".tmp-"


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system lets a directory be opened
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + _TMP + uuid.uuid4().hex[:8])
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


class Store:
    """The output directory of one sweep.

    Parameters
    ----------
    root
        The directory (created if missing).
    manifest
        What this sweep is; must hold ``fingerprint``.

    Raises
    ------
    ConfigError
        ``root`` holds a different sweep, or files that are not a sweep's, or another sweep is
        writing into it.
    """

    def __init__(self, root: str | Path, manifest: Mapping[str, Any]) -> None:
        self.root = Path(root)
        self.rows = self.root / ROWS
        self.manifest = dict(manifest)
        self._lock_fd: int | None = None

    def __enter__(self) -> Store:
        self.open()
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def open(self) -> None:
        """Create or check the directory, take the lock, delete partial part files."""
        import fcntl

        if self.root.exists() and not self.root.is_dir():
            raise ConfigError(f"--out {self.root}: exists and is not a directory")
        self.root.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.root / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise ConfigError(f"--out {self.root}: another sweep is writing into this directory") from None
        self._lock_fd = fd
        path = self.root / MANIFEST
        if path.exists():
            try:
                old = json.loads(path.read_text())
            except (OSError, json.JSONDecodeError) as exc:
                self.close()
                raise ConfigError(f"--out {self.root}: unreadable {MANIFEST} ({exc})") from exc
            if old.get("fingerprint") != self.manifest["fingerprint"]:
                self.close()
                chunk = old.get("chunk")
                hint = (f" (it was cut into tasks of {chunk} runs: give chunk = {chunk} to resume it)"
                        if chunk is not None and chunk != self.manifest.get("chunk") else "")
                raise ConfigError(f"--out {self.root} holds another sweep (of {old.get('file') or old.get('kind')!r}, "
                                  f"keys {list(old.get('spec', {}).get('over', {}))}){hint}; use a new directory to "
                                  "start this one, or the same arguments to resume that one")
        else:
            others = [p.name for p in self.root.iterdir() if p.name not in (".lock", ROWS)]
            if others or (self.rows.exists() and any(self.rows.iterdir())):
                self.close()
                raise ConfigError(f"--out {self.root}: not empty and not a sweep's output (found {sorted(others)[:5]})")
            _atomic_write_bytes(path, (json.dumps(self.manifest, indent=2) + "\n").encode())
        self.rows.mkdir(exist_ok=True)
        for p in self.rows.iterdir():
            if _TMP in p.name:
                p.unlink()

    def close(self) -> None:
        """Release the lock."""
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    def finished(self) -> set[str]:
        """Names of the tasks whose part file exists."""
        if not self.rows.exists():
            return set()
        return {p.name[len(_PREFIX):-len(_SUFFIX)] for p in self.rows.iterdir()
                if p.name.startswith(_PREFIX) and p.name.endswith(_SUFFIX)}

    def write(self, task: str, table: Any) -> Path:
        """Write the rows of ``task`` atomically; returns the part file."""
        import pyarrow.parquet as pq

        final = self.rows / f"{_PREFIX}{task}{_SUFFIX}"
        tmp = final.with_name(final.name + _TMP + uuid.uuid4().hex[:8])
        pq.write_table(table, tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, final)
        _fsync_dir(self.rows)
        return final

    def write_summary(self, summary: Mapping[str, Any]) -> None:
        """``summary.json`` (atomically)."""
        _atomic_write_bytes(self.root / "summary.json", (json.dumps(summary, indent=2) + "\n").encode())


def _parts(root: Path) -> Iterator[Path]:
    rows = root / ROWS
    if rows.exists():
        yield from sorted(p for p in rows.iterdir() if p.name.startswith(_PREFIX) and p.name.endswith(_SUFFIX))


def read_rows(root: str | Path, *, lazy: bool = False) -> Any:
    """The rows of a sweep's output directory.

    Parameters
    ----------
    root
        The directory ``fishocp sweep --out`` wrote.
    lazy
        Return a :class:`pyarrow.dataset.Dataset` over the part files (nothing read yet)
        instead of a :class:`pandas.DataFrame` sorted by point, entry and run.

    Raises
    ------
    ConfigError
        ``root`` is not a sweep's output.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    root = Path(root)
    if not (root / MANIFEST).exists():
        raise ConfigError(f"{root}: not a sweep's output (no {MANIFEST})")
    files = list(_parts(root))
    if lazy:
        import pyarrow.dataset as ds

        schema = pa.unify_schemas([pq.read_schema(f) for f in files]) if files else pa.schema([])
        return ds.dataset([str(f) for f in files], format="parquet", schema=schema)
    if not files:
        import pandas as pd

        return pd.DataFrame(columns=list(SORT_KEYS))
    table = pa.concat_tables([pq.read_table(f) for f in files], promote_options="default")
    frame = table.to_pandas()
    keys = [k for k in SORT_KEYS if k in frame.columns]
    return frame.sort_values(keys, kind="stable").reset_index(drop=True)


read_sweep = read_rows
"""``fishocp.read_sweep(DIR)``: :func:`read_rows`."""
