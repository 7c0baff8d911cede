"""Backends for gain problems: ``control`` (python-control, direct) and ``sdp`` (ε-maximising P).

``control`` designs the gains with ``control.place`` / ``acker`` / ``place_varga`` /
``dlqr`` / ``lqr`` / ``dlqe`` / ``lqe`` and certifies them with ``control.dlyap`` (``lyap`` in
continuous time) for the problem's Q (identity by default); a continuous design with
``discretise`` is sampled with ``control.c2d`` and certified again in discrete time.  A design
whose certificate fails (:mod:`.verdict`: an unstable loop, also one that ``allow_unstable`` let
through, a Lyapunov matrix that does not solve its equation, a sampled loop that is unstable)
keeps its gains with the status ``not_certified``, as do given gain sets (``gain_analysis``) whose
certificate fails; a numerical failure inside python-control is ``solver_error``.  ``sdp`` does
the same and then searches the Lyapunov matrix P that maximises the event-trigger bound ε of
Eq. 4.13 (:func:`~fishocp.methods.lti.trigger_bound.maximise_trigger_bound`, cvxpy + an open SDP
solver; ``pip install 'fishocp[sdp]'``).  Neither iterates on the gains, so ``iterations`` is 0
for ``control`` and the number of SDPs for ``sdp``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from fishocp.core.errors import ConfigError, FishocpError, ProblemError
from fishocp.core.registry import kinds, register_backend
from fishocp.core.solution import SolveStats
from fishocp.core.status import Status, map_status
from fishocp.core.validation import require_in, require_int
from fishocp.methods.lti.certificates import Certificates, LyapunovCertificate, certify, loop_matrices
from fishocp.methods.lti.design import (
    PoleMethod,
    kalman_gain,
    lqr_gain,
    place_gain,
    reference_gain,
    repeated_beyond,
    unstable,
)
from fishocp.methods.lti.discretise import discretise_loop
from fishocp.methods.lti.kalman import kalman_schedule
from fishocp.methods.lti.model import warn_user
from fishocp.methods.lti.trigger_bound import maximise_trigger_bound

from .problem import LQR, GainAnalysis, GainSynthesis, Kalman, PartialPoles, TimeVaryingKalman
from .solution import GainAnalysisSolution, GainSolution, RiccatiRecord
from .specs import format_modes
from .verdict import loop_failures, sampled_failures, unstable_poles

__all__ = ["ControlOptions", "SDPOptions", "solve_control", "solve_sdp"]

_DESIGN_ERRORS = (ValueError, ArithmeticError, RuntimeError, TypeError, ImportError)
"""What python-control / slycot / numpy raise when a design step fails numerically
(``control.ControlArgument`` is a TypeError, slycot errors are RuntimeErrors,
``control.ControlSlycot`` -- slycot missing -- an ImportError)."""

RICCATI_METHODS = ("scipy", "slycot")

SDP_STATUS = {"optimal": Status.OPTIMAL, "inaccurate": Status.OPTIMAL_INACCURATE}
"""The SDP search's outcome codes; anything else (a cvxpy status) is a solver error."""


@dataclass(frozen=True)
class ControlOptions:
    """Options of the ``control`` backend.

    Attributes
    ----------
    pole_method
        ``"auto"`` (``place``, Ackermann fallback for repeated single-input poles), ``"place"``
        (``"yt"``: Tits-Yang, ``control.place``), ``"acker"`` or ``"varga"``
        (``control.place_varga``, needs slycot) (:class:`~fishocp.methods.lti.design.PoleMethod`).
    riccati_method
        Riccati / Lyapunov solver python-control uses for LQR and Kalman designs: ``"scipy"``
        (default) or ``"slycot"``.
    """

    pole_method: PoleMethod = PoleMethod.AUTO
    riccati_method: str = "scipy"

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "pole_method", PoleMethod.parse(self.pole_method))
        except ValueError:
            raise ConfigError(f"option `pole_method` must be one of {[m.value for m in PoleMethod] + ['yt']} "
                              f"(got {self.pole_method!r})") from None
        if self.riccati_method not in RICCATI_METHODS:
            raise ConfigError(f"option `riccati_method` must be one of {list(RICCATI_METHODS)} "
                              f"(got {self.riccati_method!r})")


@dataclass(frozen=True)
class SDPOptions(ControlOptions):
    """Options of the ``sdp`` backend (those of ``control`` plus the search's).

    Attributes
    ----------
    sdp_solver
        cvxpy solver name: an open SDP solver, ``"CLARABEL"`` (default) or ``"SCS"``.
    rtol
        Relative width of the final bisection bracket on ε.
    max_solves
        Largest number of SDPs in the bisection.
    """

    sdp_solver: str = "CLARABEL"
    rtol: float = 1e-4
    max_solves: int = 60

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.sdp_solver, str) or not self.sdp_solver:
            raise ConfigError(f"option `sdp_solver` must be a cvxpy solver name (got {self.sdp_solver!r})")
        require_in("rtol", self.rtol, 0.0, 1.0, closed=(False, False))
        require_int('max_solves', self.max_solves, minimum=1)


_ACCEPTED = " (allow_unstable = true accepted them: the gains are returned, not certified)"
"""Appended to the reason of an unstable loop that ``allow_unstable`` let through."""


def _stability_warnings(name: str, cert: Certificates) -> list[str]:
    if cert.stable:
        return []
    label = f" ({name})" if name else ""
    if cert.continuous:
        return [f"UNSTABLE{label}: spectral abscissa {cert.spectral_abscissa:.6g} >= 0; "
                f"pole(s) in the closed right half-plane: {unstable_poles(cert)}"]
    return [f"UNSTABLE{label}: spectral radius {cert.spectral_radius:.6g} >= 1; "
            f"pole(s) outside the unit circle: {unstable_poles(cert)}"]


def _check_repeated(field: str, poles: np.ndarray, B: np.ndarray, method: PoleMethod, partial: bool) -> None:
    """Refuse what python-control's placement methods cannot do, naming the field (bad input)."""
    if partial or method is PoleMethod.VARGA:
        return
    m = B.shape[1]
    if method is PoleMethod.ACKER and m != 1:
        raise ProblemError(f"`{field}`: pole_method 'acker' (Ackermann's formula) is single-input only; "
                           f"the pair has {m} inputs: use 'place' or 'varga'")
    if method is PoleMethod.ACKER or (method is PoleMethod.AUTO and m == 1):
        return  # Ackermann takes repeated poles (AUTO falls back to it)
    rank = int(np.linalg.matrix_rank(B))
    repeated = repeated_beyond(poles, rank)
    if repeated:
        which = ", ".join(f"{format_modes([z])} ({k} times)" for z, k in repeated)
        raise ProblemError(f"`{field}.poles` repeats {which}, more often than the {rank} independent input(s) "
                           f"(rank B = {rank}) allow for control.place; spread the poles or use pole_method 'varga'")


def _failed(common: dict, status: Status, message: str) -> GainSolution:
    return GainSolution(status=status, message=message,
                        stats=SolveStats(wall_time=0.0, iterations=0, backend_status="error"), **common)


def _broken_certificate(problem: GainSynthesis, cert: Certificates, poles: np.ndarray | None,
                        observer_poles: np.ndarray | None) -> str:
    """Why a stabilising design's certificate fails (empty when it holds).

    LQR and Kalman designs claim a stable loop (the stabilising Riccati solution); pole
    placement claims the requested poles, so a loop that came out unstable although every
    requested pole lies inside the stability region (unit circle, left half-plane) has failed
    numerically.
    """
    cont = cert.continuous

    def broken(values: np.ndarray) -> bool:
        return bool(np.any(~np.isfinite(values)) or np.any(unstable(values, cont)))

    def worst(values: np.ndarray) -> str:
        return (f"largest Re pole {np.max(values.real):.6g} >= 0" if cont
                else f"largest |pole| {np.max(np.abs(values)):.6g} >= 1")

    reasons = []
    if broken(cert.closed_loop_poles):
        lqr = isinstance(problem.feedback, LQR)
        asked_stable = poles is not None and not np.any(unstable(poles, cont))
        if lqr or asked_stable:
            what = f"the LQR gain ({'lqr' if cont else 'dlqr'})" if lqr else "the placed gain"
            reasons.append(f"{what} leaves the closed loop unstable ({worst(cert.closed_loop_poles)}): "
                           "the design is numerically unreliable (check the weights' scaling)")
    if cert.observer_poles is not None and broken(cert.observer_poles):
        kalman = isinstance(problem.observer, Kalman)
        asked_stable = observer_poles is not None and not np.any(unstable(observer_poles, cont))
        if kalman or asked_stable:
            reasons.append(f"the observer gain leaves A - L C unstable ({worst(cert.observer_poles)})")
    return "; ".join(reasons)


def _synthesise(problem: GainSynthesis, options: ControlOptions, solver: str) -> GainSolution:
    start = time.perf_counter()
    model = problem.model
    cont = model.continuous
    A, B, C, D = model.matrices()
    n = model.n
    A_fb, B_fb = problem.feedback_pair()
    warnings: list[str] = []
    riccati = kalman = schedule = None
    observer_method = None
    L = Kd = None
    riccati_method = options.riccati_method
    common = dict(problem=problem, solver=solver, name=problem.name, model=model, convention=problem.convention,
                  requested_poles=problem.requested_poles(), requested_observer_poles=problem.requested_observer_poles())
    fb, obs = problem.feedback, problem.observer
    if not isinstance(fb, LQR):
        _check_repeated("feedback", common["requested_poles"], B_fb, options.pole_method, isinstance(fb, PartialPoles))
    if obs is not None and not isinstance(obs, Kalman):
        _check_repeated("observer", common["requested_observer_poles"], C.T, options.pole_method,
                        isinstance(obs, PartialPoles))
    try:
        if isinstance(fb, LQR):
            Q, R, N = fb.matrices(A_fb.shape[0], model.m, "feedback")
            K_fb, X = lqr_gain(A_fb, B_fb, Q, R, N, continuous=cont, method=riccati_method)
            riccati = RiccatiRecord(A=A_fb, B=B_fb, Q=Q, R=R, X=X, N=N, continuous=cont)
            feedback_method = "lqr" if cont else "dlqr"
        else:
            alpha = fb.alpha if isinstance(fb, PartialPoles) else None
            poles = fb.model_poles(model.dt, A_fb.shape[0], "feedback")
            placement = place_gain(A_fb, B_fb, poles, options.pole_method, continuous=cont, alpha=alpha)
            K_fb, feedback_method = placement.gain, placement.method.value
            if placement.warning:
                warn_user(f"feedback: {placement.warning}")
                warnings.append(f"feedback: {placement.warning}")
        K, H = (K_fb[:, :n], -K_fb[:, n:]) if problem.integral else (K_fb, None)
        if isinstance(obs, Kalman):
            G, W, V = obs.matrices(model, "observer")
            L, Pk = kalman_gain(A, G, C, W, V, continuous=cont, method=riccati_method)
            kalman = RiccatiRecord(A=A.T, B=C.T, Q=G @ W @ G.T, R=V, X=Pk, continuous=cont)
            observer_method = "lqe" if cont else "dlqe"
            if isinstance(obs, TimeVaryingKalman):
                steps = round(obs.horizon / model.dt) if not cont else obs.points - 1
                times = np.linspace(0.0, obs.horizon, obs.points) if cont else np.arange(steps + 1) * model.dt
                schedule = kalman_schedule(A, G, C, W, V, obs.initial_covariance(n, "observer"), times, cont, Pk)
                observer_method = "time-varying " + observer_method
        elif obs is not None:
            alpha = obs.alpha if isinstance(obs, PartialPoles) else None
            poles = obs.model_poles(model.dt, n, "observer")
            placement = place_gain(A.T, C.T, poles, options.pole_method, continuous=cont, alpha=alpha)
            L, observer_method = placement.gain.T, placement.method.value
            if placement.warning:
                warn_user(f"observer: {placement.warning}")
                warnings.append(f"observer: {placement.warning}")
        if problem.reference_gain:
            Kd = reference_gain(A, B, C, D, K, continuous=cont)
        cert = certify(model, K, L, H, problem.lyapunov_weight())
    except FishocpError:
        raise
    except _DESIGN_ERRORS as exc:
        hint = " (pip install slycot, or 'fishocp[slycot]')" if isinstance(exc, ImportError) else ""
        return _failed(common, Status.SOLVER_ERROR, f"design failed: {type(exc).__name__}: {exc}{hint}".strip())
    warnings += _stability_warnings(problem.name, cert)
    methods = f"{feedback_method}{', ' + observer_method if observer_method else ''}"
    status = Status.OPTIMAL
    message = f"direct design ({methods}); P from {'lyap' if cont else 'dlyap'}"
    broken = _broken_certificate(problem, cert, common["requested_poles"], common["requested_observer_poles"])
    failures = [broken] if broken else loop_failures(cert)
    if failures:
        status = Status.NOT_CERTIFIED
        accepted = _ACCEPTED if problem.allow_unstable and not cert.stable and not broken else ""
        message = f"{'; '.join(failures)}{accepted}; {message}"
    discretised = None
    if problem.discretise is not None:
        spec = problem.discretise
        try:
            discretised = discretise_loop(model, K, L, H, Kd, spec.dt, spec.method, spec.plant_method,
                                          spec.prewarp_frequency, spec.alpha, name=problem.name)
        except _DESIGN_ERRORS as exc:
            return _failed(common, Status.SOLVER_ERROR, f"discretisation failed: {type(exc).__name__}: {exc}")
        where = f"discretised at dt = {spec.dt:g} s (controller {spec.method}, plant {spec.plant_method})"
        sampled = sampled_failures(discretised)
        if sampled:
            status = Status.NOT_CERTIFIED
            hint = "" if discretised.stable else ": sample faster or design slower poles"
            accepted = _ACCEPTED if problem.allow_unstable and not discretised.stable else ""
            message += f"; {where}: {'; '.join(sampled)}{hint}{accepted}"
        else:
            message += f"; {where}: spectral radius {discretised.spectral_radius:.6g}"
            if discretised.sigma_bound is not None:
                message += f", ε = {discretised.sigma_bound:.3g}"
    return GainSolution(status=status, message=message,
                        stats=SolveStats(wall_time=time.perf_counter() - start, iterations=0, backend_status="direct"),
                        K=problem.convention.sign * K, L=L, H=H, Kd=Kd, certificates=cert,
                        feedback_method=feedback_method, observer_method=observer_method,
                        riccati=riccati, kalman=kalman, kalman_schedule=schedule, discretised=discretised,
                        warnings=tuple(warnings), **common)


def _analyse(problem: GainAnalysis, solver: str) -> GainAnalysisSolution:
    """Certificates of every given gain set; a set is ``optimal`` only when they hold (:mod:`.verdict`)."""
    results = []
    lyap = "lyap" if problem.model.continuous else "dlyap"
    for gains in problem.gain_sets:
        K, L, H, Kd = gains.arrays(problem.model)
        cert = certify(problem.model, K, L, H, problem.lyapunov_weight(H is not None))
        failures = loop_failures(cert)
        status = Status.NOT_CERTIFIED if failures else Status.OPTIMAL
        message = f"analysis of given gains; P from {lyap}"
        if failures:
            message = f"not certified: {'; '.join(failures)}; {message}"
        results.append(GainSolution(
            problem=problem, status=status, solver=solver, message=message,
            stats=SolveStats(wall_time=0.0, iterations=0, backend_status="direct"),
            name=gains.name, model=problem.model, convention=gains.convention,
            K=gains.convention.sign * K, L=L, H=H, Kd=Kd, certificates=cert, feedback_method="given",
            observer_method=None if L is None else "given", warnings=tuple(_stability_warnings(gains.name, cert))))
    return _analysis_solution(problem, solver, tuple(results))


def _analysis_solution(problem: GainAnalysis, solver: str, results: tuple[GainSolution, ...],
                       stats: SolveStats | None = None, suffix: str = "") -> GainAnalysisSolution:
    """The analysis of several sets: ``optimal`` when every set is, else the worst set's status, naming the sets."""
    bad = [r for r in results if not r.status.ok]
    message = f"{len(results)} gain set(s) analysed"
    if bad:
        message += "; NOT CERTIFIED: " + "; ".join(f"{r.name}: {r.message}" for r in bad)
    else:
        message += "; all stable, Lyapunov certificates hold"
    status = max((r.status for r in results), key=_severity)
    return GainAnalysisSolution(problem=problem, status=status, solver=solver, message=message + suffix,
                                stats=stats or SolveStats(wall_time=0.0, iterations=0, backend_status="direct"),
                                results=results)


def _severity(status: Status) -> tuple[bool, bool]:
    """Order of statuses from best to worst: ok, usable but not ok (not certified, inaccurate), no solution."""
    return (not status.has_solution, status.is_inaccurate)


@register_backend("control", supports=kinds("gain_synthesis", "gain_analysis"), options=ControlOptions,
                  requires=("control",), priority=100)
def solve_control(problem: GainSynthesis | GainAnalysis, options: ControlOptions) -> GainSolution | GainAnalysisSolution:
    """Direct design and certification with python-control; P from ``dlyap`` with the problem's Q."""
    if isinstance(problem, GainAnalysis):
        return _analyse(problem, "control")
    return _synthesise(problem, options, "control")


def _maximise(sol: GainSolution, options: SDPOptions) -> GainSolution:
    """Replace the Lyapunov certificate of ``sol`` by the ε-maximising one."""
    import dataclasses

    if sol.certificates is None:
        return sol
    cert = sol.certificates
    if sol.model.continuous:
        return dataclasses.replace(sol, message=sol.message + "; ε of Eq. 4.13 is for sampled loops: "
                                   "nothing to maximise in continuous time (P from lyap kept)")
    if cert.lyapunov is None:  # an unstable loop: its status already says not_certified
        return dataclasses.replace(sol, message=sol.message + "; Λ is not Schur stable: no Lyapunov matrix exists "
                                   "to maximise ε over")
    loop = loop_matrices(sol.model, sol.gain, sol.H)
    start = time.perf_counter()
    result = maximise_trigger_bound(loop.Lam, loop.M, cert.lyapunov.sigma_bound, solver=options.sdp_solver,
                                    rtol=options.rtol, max_solves=options.max_solves)
    stats = SolveStats(wall_time=time.perf_counter() - start, iterations=result.solves, backend_status=result.status)
    status = max(sol.status, map_status(SDP_STATUS, result.status), key=_severity)  # the search never certifies more
    if result.P is None or result.bound is None:
        return dataclasses.replace(sol, status=status, stats=stats,
                                   message=f"SDP search failed ({result.message}); P and ε are those of dlyap")
    if result.bound.sigma <= cert.lyapunov.sigma_bound:
        return dataclasses.replace(sol, status=status, stats=stats,
                                   message=f"{result.message}; no P beats the dlyap one (ε = {cert.lyapunov.sigma_bound:.6g})")
    Q = result.P - loop.Lam.T @ result.P @ loop.Lam
    Q = (Q + Q.T) / 2
    smallest = min(float(np.min(np.linalg.eigvalsh(Q))), float(np.min(np.linalg.eigvalsh(result.P))))
    if not smallest > 0.0:  # the SDP's P must itself be a Lyapunov matrix (Eq. 4.8), whatever the solver said
        return dataclasses.replace(sol, status=Status.NOT_CERTIFIED, stats=stats,
                                   message=f"{result.message}; the SDP's P is no Lyapunov certificate "
                                           f"(smallest eigenvalue of P or P - Λ'PΛ {smallest:.3g} <= 0): "
                                           "P and ε are those of dlyap")
    lyap = LyapunovCertificate(P=result.P, Q=Q, method="sdp", residual=0.0, bound=result.bound)
    return dataclasses.replace(sol, status=status, stats=stats, message=result.message,
                               certificates=dataclasses.replace(cert, lyapunov=lyap))


@register_backend("sdp", supports=kinds("gain_synthesis", "gain_analysis"), options=SDPOptions,
                  requires=("control", "cvxpy"), priority=0, extra="sdp")
def solve_sdp(problem: GainSynthesis | GainAnalysis, options: SDPOptions) -> GainSolution | GainAnalysisSolution:
    """As ``control``, then the Lyapunov matrix P maximising ε of Eq. 4.13 (LMI bisection, cvxpy)."""
    if isinstance(problem, GainAnalysis):
        results = tuple(_maximise(r, options) for r in _analyse(problem, "sdp").results)
        searched = [f"{r.name}: {r.message}" for r in results if r.status.ok]
        return _analysis_solution(problem, "sdp", results, suffix="".join(f"; {m}" for m in searched))
    sol = _synthesise(problem, options, "sdp")
    return sol if not sol.status.has_solution else _maximise(sol, options)
