"""``fishocp codegen FILE --out DIR``: write the C99 library of the controller or model a problem file describes.

* a gain problem (``gain_synthesis``; ``gain_analysis`` with ``--set NAME``): the OSFC of
  the designed gains (Eq. 4.2-4.7);
* a steering scenario: one of its ``[[controllers]]`` (``--controller NAME|INDEX``; PETC
  robot and remote side, OSFC, PID, AHC, or the event-triggered MPC through OSQP), with the
  scenario's servo bound;
* a ``linear_mpc`` scenario: its :class:`~fishocp.LinearMPC` (the QP through OSQP, with the
  polish of soft-box steps);
* a problem with a CasADi model (the BCD problems): the model's dynamics and RK4 step.

Exit codes: 0 written, 2 bad input (unreadable file, a failed design, a kind that cannot
be generated, an existing ``--out`` without ``--force``).
"""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from .app import EXIT_BAD_INPUT, EXIT_OK, app, emit_json, fail, guard

__all__ = ["codegen", "codegen_target"]


def _pick_controller(problem: Any, which: str | None) -> Any:
    from fishocp.core.errors import ConfigError

    specs = list(problem.controllers)
    if which is None:
        if len(specs) == 1:
            return specs[0]
        raise ConfigError(f"the scenario has {len(specs)} controllers; choose one with --controller "
                          f"(names: {[s.name for s in specs]}, or an index 0..{len(specs) - 1})")
    for i, s in enumerate(specs):
        if which in (s.name, str(i), s.kind.value):
            return s
    raise ConfigError(f"no controller {which!r}; names: {[s.name for s in specs]} (or an index 0..{len(specs) - 1})")


def codegen_target(path: str | Path, *, controller: str | None = None, gain_set: str | None = None) -> tuple[Any, dict[str, Any]]:
    """What ``fishocp codegen FILE`` generates: ``(object, options)`` for :func:`fishocp.export_c`.

    Raises
    ------
    ConfigError
        Unreadable file, unknown controller or gain set.
    NoSolution
        The gain design failed.
    ProblemError
        The file's problem has nothing that can be generated.
    """
    from fishocp.core.errors import ConfigError, NoSolution, ProblemError
    from fishocp.io.problem_files import read_problem_file
    from fishocp.problems.gains import GainAnalysis, GainSynthesis

    spec = read_problem_file(path)
    problem = spec.problem
    if isinstance(problem, (GainSynthesis, GainAnalysis)):
        solution = problem.solve(spec.solver, **spec.options)
        if isinstance(problem, GainAnalysis):
            if gain_set is None:
                raise ConfigError(f"{path}: a gain analysis holds several gain sets; choose one with --set "
                                  f"(sets: {[r.name for r in solution.results]})")
            solution = solution[gain_set]
        if solution.K is None or not solution.status.has_solution:
            raise NoSolution(f"{path}: the gain design failed ({solution.status.value}: {solution.message})")
        return solution, {}
    if hasattr(problem, "controllers"):
        from fishocp.applications.steering.scenario import ControllerKind

        entry = _pick_controller(problem, controller)
        bound = float(problem.settings().bias_max) if hasattr(problem, "settings") else 0.5
        if entry.kind is ControllerKind.MPC:
            return entry.mpc(), {}
        return entry.factory()(), {"u_max": bound}
    if getattr(type(problem), "kind", "") == "linear_mpc":  # a LinearMPC scenario: its controller, through OSQP
        return problem.controller(), {}
    model = getattr(problem, "model", None)
    if model is not None and hasattr(model, "f") and hasattr(model, "state_names"):
        return model, {}
    raise ProblemError(f"{path}: kind {problem.kind!r} has no controller or CasADi model to generate C code for")


@app.command()
def codegen(
    file: Annotated[Path, typer.Argument(help="Problem file (TOML): a gain problem, a steering scenario or a BCD problem")],
    out: Annotated[Path, typer.Option("--out", help="Output directory of the C library (written atomically)")],
    precision: Annotated[str, typer.Option(help="float32 or float64")] = "float64",
    prefix: Annotated[str | None, typer.Option(help="Prefix of the C names (default: the controller kind)")] = None,
    force: Annotated[bool, typer.Option("--force", help="Replace an existing output directory")] = False,
    controller: Annotated[str | None, typer.Option(help="Scenario controller: name, kind or index")] = None,
    gain_set: Annotated[str | None, typer.Option("--set", help="Gain set of a gain analysis")] = None,
    transform: Annotated[str, typer.Option(help="OSFC/PETC state coordinates: auto (Schur basis for float32), "
                                                "schur or original")] = "auto",
    no_polish: Annotated[bool, typer.Option("--no-polish", help="MPC: leave out the active-set polish of OSQP "
                                                                "iterates that stop short (saves its static KKT "
                                                                "matrix; such steps keep OSQP's status)")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object describing the library")] = False,
) -> None:
    """Generate a self-contained C99 library (init/step/reset) for a controller or a model."""
    from fishocp.core.errors import BackendUnavailable, ConfigError, NoSolution, ProblemError
    from fishocp.io.codegen import export_c

    with guard(as_json):
        try:
            target, options = codegen_target(file, controller=controller, gain_set=gain_set)
            if transform != "auto":
                options["transform"] = transform
            if no_polish:
                options["polish"] = False
            lib = export_c(target, out, precision=precision, prefix=prefix, force=force, **options)
        except (ConfigError, ProblemError, NoSolution, BackendUnavailable) as exc:
            fail(exc, as_json, EXIT_BAD_INPUT)
            return
    if as_json:
        emit_json(lib.to_dict())
    else:
        files = ", ".join(p.name for p in (*lib.headers, *lib.sources[:3]))
        more = f" (+{len(lib.sources) - 3} solver sources)" if len(lib.sources) > 3 else ""
        print(f"{lib.kind} library `{lib.prefix}` ({lib.precision.value}) written to {lib.directory}: {files}{more}")
    raise typer.Exit(EXIT_OK)
