"""Compiling a generated library with the system C compiler (tests, benchmarks, quick checks).

The compiler is found at run time: ``$CC`` if set, else the first of ``cc``, ``gcc``,
``clang`` on ``PATH``.  The flags are the strict set the libraries are written for,
``-std=c99 -Wall -Wextra -Werror``.
"""
from __future__ import annotations

import os
import shlex
import shutil
import subprocess
from collections.abc import Sequence
from pathlib import Path

from fishocp.core.errors import BackendUnavailable, ProblemError

from .library import GeneratedLibrary

__all__ = ["STRICT_FLAGS", "find_c_compiler", "compile_objects", "build_shared", "build_program"]

STRICT_FLAGS: tuple[str, ...] = ("-std=c99", "-Wall", "-Wextra", "-Werror")
"""Warnings the generated code is clean under (every warning an error)."""


def find_c_compiler() -> str | None:
    """The C compiler to use (``$CC``, ``cc``, ``gcc`` or ``clang``), or None when there is none."""
    env = os.environ.get("CC")
    if env:
        first = shlex.split(env)[0]
        return env if shutil.which(first) else None
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _compiler(cc: str | None) -> list[str]:
    cc = cc or find_c_compiler()
    if cc is None:
        raise BackendUnavailable("no C compiler found (set $CC or install cc/gcc/clang)")
    return shlex.split(cc)


def _run(cmd: list[str], what: str) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise ProblemError(f"{what} failed ({shlex.join(cmd)}):\n{proc.stderr.strip()}")


def compile_objects(lib: GeneratedLibrary, out_dir: str | os.PathLike[str], *, cc: str | None = None,
                    flags: Sequence[str] = ("-O2",), extra_sources: Sequence[str | os.PathLike[str]] = ()) -> list[Path]:
    """Compile every source of ``lib`` (and ``extra_sources``) to ``.o`` files in ``out_dir``.

    Returns the object paths, one per source, in order.

    Raises
    ------
    BackendUnavailable
        No C compiler.
    ProblemError
        A compilation failed (the compiler's message is kept).
    """
    cmd0 = _compiler(cc)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    incs = [f"-I{d}" for d in lib.include_dirs]
    objs = []
    for i, src in enumerate([*lib.sources, *map(Path, extra_sources)]):
        obj = out / f"{i:03d}_{Path(src).stem}.o"
        _run([*cmd0, *STRICT_FLAGS, *flags, "-fPIC", *incs, "-c", str(src), "-o", str(obj)], f"compiling {src}")
        objs.append(obj)
    return objs


def build_shared(lib: GeneratedLibrary, output: str | os.PathLike[str], *, cc: str | None = None,
                 flags: Sequence[str] = ("-O2",), extra_sources: Sequence[str | os.PathLike[str]] = ()) -> Path:
    """Compile ``lib`` into the shared library ``output`` (for ``ctypes``), strict flags.

    Raises
    ------
    BackendUnavailable
        No C compiler.
    ProblemError
        Compiling or linking failed.
    """
    output = Path(output)
    objs = compile_objects(lib, output.parent / f"{output.stem}_obj", cc=cc, flags=flags, extra_sources=extra_sources)
    _run([*_compiler(cc), "-shared", *map(str, objs), "-o", str(output), "-lm"], f"linking {output}")
    return output


def build_program(libs: Sequence[GeneratedLibrary], sources: Sequence[str | os.PathLike[str]],
                  output: str | os.PathLike[str], *, cc: str | None = None, flags: Sequence[str] = ("-O2",)) -> Path:
    """Link several generated libraries and the program ``sources`` into the executable ``output``.

    Each library is compiled with its own include directories (its private headers, such
    as OSQP's, never meet another library's); the program's sources see the directory of
    every library's public headers.  Strict flags throughout.

    Raises
    ------
    BackendUnavailable
        No C compiler.
    ProblemError
        Compiling or linking failed (for instance two libraries defining the same name).
    """
    cmd0 = _compiler(cc)
    output = Path(output)
    build = output.parent / f"{output.stem}_obj"
    objs: list[Path] = []
    for i, lib in enumerate(libs):
        objs += compile_objects(lib, build / f"{i:02d}_{lib.prefix}", cc=cc, flags=flags)
    incs = sorted({f"-I{h.parent}" for lib in libs for h in lib.headers})
    for i, src in enumerate(map(Path, sources)):
        obj = build / f"main_{i:03d}_{src.stem}.o"
        _run([*cmd0, *STRICT_FLAGS, *flags, *incs, "-c", str(src), "-o", str(obj)], f"compiling {src}")
        objs.append(obj)
    _run([*cmd0, *map(str, objs), "-o", str(output), "-lm"], f"linking {output}")
    return output
