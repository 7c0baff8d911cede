"""Backends for gain problems: ``control`` (python-control, direct) and ``sdp`` (ε-maximising P).

``control`` designs the gains with ``control.place`` / ``acker`` / ``dlqr`` / ``dlqe`` and
certifies them with ``control.dlyap`` for the problem's Q (identity by default).  ``sdp`` does
the same and then searches the Lyapunov matrix P that maximises the event-trigger bound ε of
Eq. 4.13 (:func:`~fishocp.methods.lti.trigger_bound.maximise_trigger_bound`, cvxpy + an open SDP
solver; ``pip install 'fishocp[sdp]'``).  Neither iterates on the gains, so ``iterations`` is 0
for ``control`` and the number of SDPs for ``sdp``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from fishocp.core.errors import ConfigError
from fishocp.core.registry import kinds, register_backend
from fishocp.core.solution import SolveStats
from fishocp.core.status import Status, map_status
from fishocp.core.validation import require_in, require_int
from fishocp.methods.lti.certificates import Certificates, LyapunovCertificate, certify, loop_matrices
from fishocp.methods.lti.design import PoleMethod, augment_integral, kalman_gain, lqr_gain, place_gain, reference_gain
from fishocp.methods.lti.model import warn_user
from fishocp.methods.lti.trigger_bound import maximise_trigger_bound

from .problem import LQR, GainAnalysis, GainSynthesis, Kalman
from .solution import GainAnalysisSolution, GainSolution, RiccatiRecord

__all__ = ["ControlOptions", "SDPOptions", "solve_control", "solve_sdp"]

_DESIGN_ERRORS = (ValueError, ArithmeticError, RuntimeError, TypeError)
"""What python-control / slycot / numpy raise when a design step fails numerically
(``control.ControlArgument`` is a TypeError, slycot errors are RuntimeErrors)."""

SDP_STATUS = {"optimal": Status.OPTIMAL, "inaccurate": Status.OPTIMAL_INACCURATE}
"""The SDP search's outcome codes; anything else (a cvxpy status) is a solver error."""


@dataclass(frozen=True)
class ControlOptions:
    """Options of the ``control`` backend.

    Attributes
    ----------
    pole_method
        ``"auto"`` (``place``, Ackermann fallback for repeated single-input poles), ``"place"``
        or ``"acker"`` (:class:`~fishocp.methods.lti.design.PoleMethod`).
    """

    pole_method: PoleMethod = PoleMethod.AUTO

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "pole_method", PoleMethod(self.pole_method))
        except ValueError:
            raise ConfigError(f"option `pole_method` must be one of {[m.value for m in PoleMethod]} "
                              f"(got {self.pole_method!r})") from None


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


def _stability_warnings(name: str, cert: Certificates) -> list[str]:
    if cert.stable:
        return []
    bad = [z for z in np.concatenate([cert.closed_loop_poles, cert.observer_poles if cert.observer_poles is not None else []])
           if abs(z) >= 1]
    poles = ", ".join(f"{z.real:.6g}{z.imag:+.3g}j" if abs(z.imag) > 0 else f"{z.real:.6g}" for z in bad)
    return [f"UNSTABLE{f' ({name})' if name else ''}: spectral radius {cert.spectral_radius:.6g} >= 1; "
            f"pole(s) outside the unit circle: {poles}"]


def _broken_certificate(problem: GainSynthesis, cert: Certificates, poles: np.ndarray | None,
                        observer_poles: np.ndarray | None) -> str:
    """Why a stabilising design's certificate fails (empty when it holds).

    LQR and Kalman designs claim a stable loop (the stabilising Riccati solution); pole
    placement claims the requested poles, so a loop that came out unstable although every
    requested pole lies inside the unit circle has failed numerically.
    """
    reasons = []
    cl = np.abs(cert.closed_loop_poles)
    if np.any(~np.isfinite(cl)) or np.max(cl, initial=0.0) >= 1.0:
        lqr = isinstance(problem.feedback, LQR)
        asked_stable = poles is not None and np.all(np.abs(poles) < 1.0)
        if lqr or asked_stable:
            what = "the LQR gain (dlqr)" if lqr else "the placed gain"
            reasons.append(f"{what} leaves the closed loop unstable (largest |pole| {np.max(cl):.6g} >= 1): "
                           "the design is numerically unreliable (check the weights' scaling)")
    if cert.observer_poles is not None:
        ob = np.abs(cert.observer_poles)
        kalman = isinstance(problem.observer, Kalman)
        asked_stable = observer_poles is not None and np.all(np.abs(observer_poles) < 1.0)
        if (np.any(~np.isfinite(ob)) or np.max(ob, initial=0.0) >= 1.0) and (kalman or asked_stable):
            reasons.append(f"the observer gain leaves A - L C unstable (largest |pole| {np.max(ob):.6g} >= 1)")
    return "; ".join(reasons)


def _synthesise(problem: GainSynthesis, options: ControlOptions, solver: str) -> GainSolution:
    model = problem.model
    A, B, C, D = model.matrices()
    n = model.n
    A_fb, B_fb = augment_integral(A, B, C, D) if problem.integral else (A, B)
    warnings: list[str] = []
    riccati = kalman = None
    observer_method = None
    L = Kd = None
    common = dict(problem=problem, solver=solver, name=problem.name, model=model, convention=problem.convention,
                  requested_poles=problem.requested_poles(), requested_observer_poles=problem.requested_observer_poles())
    try:
        if isinstance(problem.feedback, LQR):
            Q, R, N = problem.feedback.matrices(A_fb.shape[0], model.m, "feedback")
            K_fb, X = lqr_gain(A_fb, B_fb, Q, R, N)
            riccati = RiccatiRecord(A=A_fb, B=B_fb, Q=Q, R=R, X=X, N=N)
            feedback_method = "dlqr"
        else:
            placement = place_gain(A_fb, B_fb, common["requested_poles"], options.pole_method)
            K_fb, feedback_method = placement.gain, placement.method.value
            if placement.warning:
                warn_user(f"feedback: {placement.warning}")
                warnings.append(f"feedback: {placement.warning}")
        K, H = (K_fb[:, :n], -K_fb[:, n:]) if problem.integral else (K_fb, None)
        if isinstance(problem.observer, Kalman):
            G, W, V = problem.observer.matrices(model, "observer")
            L, Pk = kalman_gain(A, G, C, W, V)
            kalman = RiccatiRecord(A=A.T, B=C.T, Q=G @ W @ G.T, R=V, X=Pk)
            observer_method = "dlqe"
        elif problem.observer is not None:
            placement = place_gain(A.T, C.T, common["requested_observer_poles"], options.pole_method)
            L, observer_method = placement.gain.T, placement.method.value
            if placement.warning:
                warn_user(f"observer: {placement.warning}")
                warnings.append(f"observer: {placement.warning}")
        if problem.reference_gain:
            Kd = reference_gain(A, B, C, D, K)
    except _DESIGN_ERRORS as exc:
        return GainSolution(status=Status.SOLVER_ERROR, message=f"design failed: {exc}",
                            stats=SolveStats(wall_time=0.0, iterations=0, backend_status="error"), **common)
    cert = certify(model, K, L, H, problem.lyapunov_weight())
    warnings += _stability_warnings(problem.name, cert)
    status, message = Status.OPTIMAL, (f"direct design ({feedback_method}"
                                       f"{', ' + observer_method if observer_method else ''}); P from dlyap")
    broken = _broken_certificate(problem, cert, common["requested_poles"], common["requested_observer_poles"])
    if broken:
        status, message = Status.NOT_CERTIFIED, f"{broken}; {message}"
    return GainSolution(status=status, message=message,
                        stats=SolveStats(wall_time=0.0, iterations=0, backend_status="direct"),
                        K=problem.convention.sign * K, L=L, H=H, Kd=Kd, certificates=cert,
                        feedback_method=feedback_method, observer_method=observer_method,
                        riccati=riccati, kalman=kalman, warnings=tuple(warnings), **common)


def _analyse(problem: GainAnalysis, solver: str) -> GainAnalysisSolution:
    results = []
    for gains in problem.gain_sets:
        K, L, H, Kd = gains.arrays(problem.model)
        cert = certify(problem.model, K, L, H, problem.lyapunov_weight(H is not None))
        results.append(GainSolution(
            problem=problem, status=Status.OPTIMAL, solver=solver, message="analysis of given gains; P from dlyap",
            stats=SolveStats(wall_time=0.0, iterations=0, backend_status="direct"),
            name=gains.name, model=problem.model, convention=gains.convention,
            K=gains.convention.sign * K, L=L, H=H, Kd=Kd, certificates=cert, feedback_method="given",
            observer_method=None if L is None else "given", warnings=tuple(_stability_warnings(gains.name, cert))))
    unstable = [r.name for r in results if not r.stable]
    message = f"{len(results)} gain set(s) analysed" + (f"; UNSTABLE: {', '.join(unstable)}" if unstable else "; all stable")
    return GainAnalysisSolution(problem=problem, status=Status.OPTIMAL, solver=solver, message=message,
                                stats=SolveStats(wall_time=0.0, iterations=0, backend_status="direct"),
                                results=tuple(results))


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
    if cert.lyapunov is None:
        return dataclasses.replace(sol, status=Status.INFEASIBLE,
                                   message="Λ is not Schur stable: no Lyapunov matrix exists to maximise ε over")
    loop = loop_matrices(sol.model, sol.gain, sol.H)
    start = time.perf_counter()
    result = maximise_trigger_bound(loop.Lam, loop.M, cert.lyapunov.sigma_bound, solver=options.sdp_solver,
                                    rtol=options.rtol, max_solves=options.max_solves)
    stats = SolveStats(wall_time=time.perf_counter() - start, iterations=result.solves, backend_status=result.status)
    status = map_status(SDP_STATUS, result.status)
    if result.P is None or result.bound is None:
        return dataclasses.replace(sol, status=status, stats=stats,
                                   message=f"SDP search failed ({result.message}); P and ε are those of dlyap")
    if result.bound.sigma <= cert.lyapunov.sigma_bound:
        return dataclasses.replace(sol, status=status, stats=stats,
                                   message=f"{result.message}; no P beats the dlyap one (ε = {cert.lyapunov.sigma_bound:.6g})")
    Q = result.P - loop.Lam.T @ result.P @ loop.Lam
    lyap = LyapunovCertificate(P=result.P, Q=(Q + Q.T) / 2, method="sdp", residual=0.0, bound=result.bound)
    return dataclasses.replace(sol, status=status, stats=stats, message=result.message,
                               certificates=dataclasses.replace(cert, lyapunov=lyap))


@register_backend("sdp", supports=kinds("gain_synthesis", "gain_analysis"), options=SDPOptions,
                  requires=("control", "cvxpy"), priority=0, extra="sdp")
def solve_sdp(problem: GainSynthesis | GainAnalysis, options: SDPOptions) -> GainSolution | GainAnalysisSolution:
    """As ``control``, then the Lyapunov matrix P maximising ε of Eq. 4.13 (LMI bisection, cvxpy)."""
    if isinstance(problem, GainAnalysis):
        import dataclasses

        base = _analyse(problem, "sdp")
        results = tuple(_maximise(r, options) for r in base.results)
        worst = max((r.status for r in results), key=lambda s: (not s.has_solution, s.is_inaccurate))
        return dataclasses.replace(base, results=results, status=worst,
                                   message=base.message + "; " + "; ".join(f"{r.name}: {r.message}" for r in results))
    sol = _synthesise(problem, options, "sdp")
    return sol if not sol.status.has_solution else _maximise(sol, options)
