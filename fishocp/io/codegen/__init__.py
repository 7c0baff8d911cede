"""C code generation: embeddable C99 libraries for the controllers and the CasADi models.

:func:`export_c` writes the library of a gain solution (OSFC), a :class:`fishocp.OSFC`,
:class:`fishocp.PETC` (robot and remote side), :class:`fishocp.PID` / :class:`fishocp.AHC`,
the event-triggered MPC (OSQP's generated solver) or a CasADi model (dynamics and RK4
step).  One module per family: :mod:`.osfc`, :mod:`.petc`, :mod:`.pid`, :mod:`.mpc`,
:mod:`.models`; :mod:`.cwriter` emits the C text, :mod:`.library` writes it atomically,
:mod:`.build` compiles it with the system C compiler.
"""
from __future__ import annotations

import os
from typing import Any

from fishocp.core.errors import NoSolution, ProblemError

from .cwriter import Precision
from .library import MANIFEST as MANIFEST_NAME
from .library import GeneratedLibrary, LibraryFiles, write_library

__all__ = ["export_c", "generate", "Precision", "GeneratedLibrary", "LibraryFiles", "MANIFEST_NAME"]

_DEFAULT_PREFIX = {"osfc": "osfc", "petc": "petc", "pid": "pid", "ahc": "ahc", "mpc": "mpc", "model": "model"}


def generate(obj: Any, precision: Precision | str = Precision.FLOAT64, prefix: str | None = None,
             **options: Any) -> LibraryFiles:
    """The library of ``obj`` in memory (see :func:`export_c`; nothing is written).

    Raises
    ------
    NoSolution
        A gain solution that failed (no gains).
    ProblemError
        A kind that cannot be generated, or bad options.
    """
    from fishocp.control.mpc import EventTriggeredMPC
    from fishocp.control.mpc.controller import MPCController
    from fishocp.control.mpc.loop import EventTriggeredMPCLoop
    from fishocp.control.osfc import OSFC
    from fishocp.control.petc import PETC
    from fishocp.control.pid import AHC, PID
    from fishocp.problems.gains.solution import GainAnalysisSolution, GainSolution

    from .mpc import AffineQP

    if isinstance(obj, GainAnalysisSolution):
        raise ProblemError("a gain analysis holds several gain sets; export one of them (solution[name])")
    if isinstance(obj, GainSolution):
        from .osfc import ObserverFeedback, generate_osfc

        if not obj.status.has_solution or obj.K is None:
            raise NoSolution(f"gain set {obj.name or '(unnamed)'} failed ({obj.status.value}: {obj.message}); "
                             "there is nothing to generate")
        spec = ObserverFeedback.from_solution(obj, u_max=options.pop("u_max", None), names=options.pop("names", ()))
        transform = options.pop("transform", "auto")
        _no_more(options)
        return generate_osfc(spec, precision, prefix or obj.name or "osfc", transform)
    if isinstance(obj, OSFC):
        from .osfc import ObserverFeedback, generate_osfc

        spec = ObserverFeedback.from_osfc(obj, u_max=options.pop("u_max", 0.5), names=options.pop("names", ()))
        transform = options.pop("transform", "auto")
        _no_more(options)
        return generate_osfc(spec, precision, prefix or "osfc", transform)
    if isinstance(obj, PETC):
        from .petc import generate_petc

        _known(generate_petc, options)
        return generate_petc(obj, precision, prefix or "petc", **options)
    if isinstance(obj, (PID, AHC)):
        from .pid import generate_pid

        _known(generate_pid, options)
        return generate_pid(obj, precision, prefix or type(obj).__name__.lower(), **options)
    if isinstance(obj, (EventTriggeredMPC, MPCController, EventTriggeredMPCLoop, AffineQP)) or callable(
            getattr(obj, "affine_qp", None)):
        from .mpc import generate_mpc

        _known(generate_mpc, options)
        return generate_mpc(obj, precision, prefix or "mpc", **options)
    if hasattr(obj, "f") and hasattr(obj, "state_names"):
        from .models import generate_model

        _known(generate_model, options)
        return generate_model(obj, precision, prefix or type(obj).__name__.lower(), **options)
    raise ProblemError(f"no C code generator for {type(obj).__name__}; supported: GainSolution, OSFC, PETC, PID, "
                       "AHC, EventTriggeredMPC (or an object with affine_qp()), CasADi models")


def _no_more(options: dict[str, Any]) -> None:
    if options:
        raise ProblemError(f"unknown code generation options {sorted(options)}")


def _known(generator: Any, options: dict[str, Any]) -> None:
    """Refuse options that are not keyword-only parameters of ``generator``."""
    import inspect

    allowed = {n for n, p in inspect.signature(generator).parameters.items() if p.kind is p.KEYWORD_ONLY}
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise ProblemError(f"unknown code generation options {unknown} for this kind; allowed: {sorted(allowed)}")


def export_c(obj: Any, directory: str | os.PathLike[str], *, precision: Precision | str = Precision.FLOAT64,
             prefix: str | None = None, force: bool = False, **options: Any) -> GeneratedLibrary:
    """Write the C99 library of a controller, gain solution or model into ``directory``.

    Parameters
    ----------
    obj
        A :class:`fishocp.GainSolution` (OSFC with its integrator and reference gain), a
        :class:`fishocp.OSFC`, :class:`fishocp.PETC`, :class:`fishocp.PID`, :class:`fishocp.AHC`,
        an :class:`fishocp.EventTriggeredMPC` (or its compiled controller), a :class:`fishocp.LinearMPC`
        (or any object whose ``affine_qp()`` describes its QP), or a CasADi model.  The same as
        ``obj.export_c(directory, ...)`` on the classes that have the method.
    directory
        Output directory; written atomically (a temporary sibling renamed into place).
    precision
        ``"float64"`` (default) or ``"float32"``.
    prefix
        Prefix of every C name (default: the kind, or the gain set's name).
    force
        Replace an existing ``directory``.
    **options
        Per kind: ``u_max`` (input bound, rad; OSFC/PETC/PID), ``anti_windup`` (PID),
        ``history`` (PETC), ``steps`` (model RK4 sub-steps), ``names``, ``transform``
        (OSFC/PETC state coordinates: ``"auto"`` -- the orthogonal Schur basis of ``A`` for
        float32, the original coordinates for float64 --, ``"schur"`` or ``"original"``;
        see :mod:`fishocp.io.codegen.coordinates`).

    Returns
    -------
    GeneratedLibrary

    Raises
    ------
    NoSolution
        The gain solution failed.
    ProblemError
        A kind that cannot be generated, a bad option, or ``directory`` exists without ``force``.
    """
    from pathlib import Path

    target = Path(directory)
    if target.exists() and not force:  # refuse before doing any work
        raise ProblemError(f"`{target}` exists; pass force=True (--force) to replace it")
    return write_library(generate(obj, precision, prefix, **options), target, force=force)
