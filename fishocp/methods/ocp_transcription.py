"""Transcriptions of a general OCP (:class:`~fishocp.methods.ocp_spec.OCPSpec`) into one NLP.

Two families, on ``N`` equal intervals of length ``h = T / N``:

* **multiple shooting** -- the state at every node is a variable and each interval is
  closed by a gap constraint ``x_{k+1} = F(x_k, u_k)``; ``F`` is ``steps`` classical
  RK4 steps, CVODES (variable-order BDF), or the model's own step for a discrete model;
* **direct collocation** -- a polynomial of degree ``d`` through the node and ``d``
  Gauss-Legendre or Gauss-Radau points per interval; the collocation equations
  ``h f(x_j, u_k) = sum_r C_rj x_r`` and the continuity ``x_{k+1} = sum_r D_r x_r``
  are constraints, the integral cost the quadrature ``h sum_j B_j L(x_j, u_k)``.

The variables are laid out stage by stage, ``[x_0, g_0, u_0, c_0, x_1, g_1, u_1, c_1,
..., x_N, g_N]``, where ``g_k`` carries the free final time and the parameters as
stage-constant copies (``g_{k+1} = g_k``) and ``c_k`` the collocation states: the layout
fatrop's structure detection expects (IPOPT does not mind).  Every variable is scaled,
``v_s = (v - offset) / scale``, and the dynamics are integrated in scaled states, so a
small move far from the origin stays well conditioned.

The per-interval work is one CasADi Function mapped over the intervals, so the NLP
graph stays small however many intervals and sub-steps there are.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from fishocp.core.errors import ProblemError

from .nlp import NLP
from .ocp_spec import OCPSpec

__all__ = ["Transcription", "transcribe", "collocation_coefficients", "METHODS", "INTEGRATORS", "SCHEMES"]

METHODS = ("multiple_shooting", "collocation")
INTEGRATORS = ("rk4", "cvodes")
SCHEMES = ("legendre", "radau")


@functools.lru_cache(maxsize=32)
def collocation_coefficients(degree: int, scheme: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(tau, C, D, B)`` of a collocation scheme on ``[0, 1]``.

    ``tau = [0, tau_1..tau_d]``; ``C[r, j]`` is the derivative at ``tau_j`` of the
    Lagrange basis polynomial ``l_r``; ``D[r] = l_r(1)``; ``B[r] = int_0^1 l_r``.
    """
    tau = np.append(0.0, ca.collocation_points(degree, scheme))
    C = np.zeros((degree + 1, degree + 1))
    D = np.zeros(degree + 1)
    B = np.zeros(degree + 1)
    for j in range(degree + 1):
        basis = np.poly1d([1.0])
        for r in range(degree + 1):
            if r != j:
                basis *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = basis(1.0)
        deriv = np.polyder(basis)
        for r in range(degree + 1):
            C[j, r] = deriv(tau[r])
        B[j] = np.polyint(basis)(1.0)
    for arr in (tau, C, D, B):
        arr.setflags(write=False)
    return tau, C, D, B


@dataclass(frozen=True, eq=False)
class Transcription:
    """A transcribed NLP and how to read it back.

    Attributes
    ----------
    spec
        The problem transcribed.
    intervals, method, integrator, steps, degree, scheme
        The discretisation.
    nlp
        The scaled NLP.
    t_scale
        Scale of the final time (its guess), s.
    """

    spec: OCPSpec
    intervals: int
    method: str
    integrator: str
    steps: int
    degree: int
    scheme: str
    nlp: NLP
    t_scale: float
    objective_scale: float
    size: int = 0
    """Instructions of the stage Function times the intervals: how big the expanded (SX) NLP would be."""

    @property
    def n_globals(self) -> int:
        """Stage-constant variables per stage: the free final time and the parameters."""
        return int(self.spec.free_time) + self.spec.np

    @property
    def n_colloc(self) -> int:
        """Collocation states per stage."""
        return self.degree * self.spec.nx if self.method == "collocation" else 0

    @property
    def stride(self) -> int:
        """Variables per stage (all but the last)."""
        s = self.spec
        return s.nx + self.n_globals + s.nu + self.n_colloc

    @property
    def tau(self) -> np.ndarray:
        """Collocation points ``[0, tau_1..tau_d]`` on ``[0, 1]`` (collocation only)."""
        return collocation_coefficients(self.degree, self.scheme)[0]

    def unpack(self, w: np.ndarray) -> dict[str, np.ndarray | float]:
        """Physical ``T``, ``x`` (N+1, nx), ``u`` (N, nu), ``p`` (np,) and ``xc`` (N, d, nx) from scaled ``w``."""
        s, n = self.spec, self.intervals
        w = np.asarray(w, float).ravel()
        body = w[: n * self.stride].reshape(n, self.stride)
        last = w[n * self.stride:]
        nx, ng, nu = s.nx, self.n_globals, s.nu
        xs = np.vstack([body[:, :nx], last[None, :nx]])
        x = s.x_offset + xs * s.x_scale
        u = body[:, nx + ng: nx + ng + nu] * s.u_scale
        g_last = last[nx:]
        T = float(g_last[0] * self.t_scale) if s.free_time else float(self._fixed_T())
        p = g_last[int(s.free_time):] * s.p_scale if s.np else np.zeros(0)
        xc = body[:, nx + ng + nu:].reshape(n, self.degree, nx) * s.x_scale + s.x_offset if self.n_colloc else None
        return {"T": T, "x": x, "u": u, "p": p, "xc": xc}

    def _fixed_T(self) -> float:
        s = self.spec
        return s.T_fixed if s.T_fixed is not None else float(self.intervals * s.dt)

    def pack(self, T: float, x: np.ndarray, u: np.ndarray, p: np.ndarray | None = None,
             xc: np.ndarray | None = None) -> np.ndarray:
        """Scaled ``w`` from physical ``T``, ``x`` (N+1, nx), ``u`` (N, nu), ``p``, collocation states ``xc``."""
        s, n = self.spec, self.intervals
        x = np.asarray(x, float).reshape(n + 1, s.nx)
        u = np.asarray(u, float).reshape(-1, s.nu)[:n]
        xs = (x - s.x_offset) / s.x_scale
        us = u / s.u_scale
        gl = []
        if s.free_time:
            gl.append(T / self.t_scale)
        if s.np:
            pv = s.p_guess if p is None else p
            gl.extend(np.asarray(pv, float) / s.p_scale)
        gcol = np.tile(np.asarray(gl, float), (n, 1)) if gl else np.zeros((n, 0))
        if self.n_colloc:
            if xc is None:  # interpolate the nodes linearly at the collocation points
                tau = self.tau[1:]
                xc = x[:-1, None, :] + tau[None, :, None] * (x[1:, None, :] - x[:-1, None, :])
            cs = ((np.asarray(xc, float) - s.x_offset) / s.x_scale).reshape(n, -1)
        else:
            cs = np.zeros((n, 0))
        body = np.hstack([xs[:n], gcol, us, cs]).ravel()
        return np.concatenate([body, xs[n], np.asarray(gl, float)])

    def initial_guess(self, guess=None, T: float | None = None) -> np.ndarray:
        """Scaled ``w0`` from ``guess(t) -> (x, u)`` (or the spec's guess, or a straight line)."""
        s, n = self.spec, self.intervals
        T = float(s.time_guess if T is None else T)
        t = np.linspace(0.0, T, n + 1)
        guess = guess or s.guess
        if guess is not None:
            x, u = guess(t)
            x = _guess_rows("x", x, (n + 1, s.nx))
            u = _guess_rows("u", u, (-1, s.nu))[:n]
            xc = None
            if self.n_colloc:
                tc = t[:-1, None] + (T / n) * self.tau[None, 1:]
                xc = _guess_rows("x", guess(tc.ravel())[0], (n * self.degree, s.nx)).reshape(n, self.degree, s.nx)
        else:
            x, u = straight_line(s, t), np.tile(_mid(s.u_lb, s.u_ub), (n, 1))
            xc = None
        return self.pack(T, x, u, None, xc)


def _guess_rows(which: str, value: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The ``x`` or ``u`` of a user's ``guess(t)`` as rows ``shape`` (one per time; -1: any number)."""
    arr = np.asarray(value, float)
    rows, cols = shape
    if arr.size == 0 or arr.size % cols or (rows != -1 and arr.size != rows * cols):
        want = f"({'len(t)' if rows == -1 else rows}, {cols})"
        raise ProblemError(f"`guess` must return {which} of shape {want} for the times it is given (got shape "
                           f"{arr.shape})")
    return arr.reshape(rows, cols)


def _mid(lb: np.ndarray, ub: np.ndarray) -> np.ndarray:
    """A point inside ``[lb, ub]``: 0 if inside, else the nearest bound or the middle."""
    return np.clip(np.zeros_like(lb), lb, ub)


def straight_line(s: OCPSpec, t: np.ndarray) -> np.ndarray:
    """States on a line from the initial box's centre to the terminal box's centre (free ends: the start)."""
    a = _centre(s.x0_lb, s.x0_ub, _centre(s.x_lb, s.x_ub, np.zeros(s.nx)))
    b = _centre(s.xf_lb, s.xf_ub, a)
    frac = t / t[-1] if t[-1] > 0 else np.zeros_like(t)
    x = a + np.outer(frac, b - a)
    return np.clip(x, s.x_lb, s.x_ub)


def _centre(lb: np.ndarray, ub: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    out = np.array(fallback, float, copy=True)
    both = np.isfinite(lb) & np.isfinite(ub)
    out[both] = 0.5 * (lb[both] + ub[both])
    out[np.isfinite(lb) & ~np.isfinite(ub)] = np.maximum(out, lb)[np.isfinite(lb) & ~np.isfinite(ub)]
    out[~np.isfinite(lb) & np.isfinite(ub)] = np.minimum(out, ub)[~np.isfinite(lb) & np.isfinite(ub)]
    return out


def transcribe(spec: OCPSpec, intervals: int, *, method: str = "multiple_shooting", integrator: str = "rk4",
               steps: int = 1, degree: int = 3, scheme: str = "legendre", smoothing: float = 0.0) -> Transcription:
    """Transcribe ``spec`` on ``intervals`` equal intervals.

    Parameters
    ----------
    spec
        The problem.
    intervals
        Number of intervals ``N``.
    method
        ``"multiple_shooting"`` or ``"collocation"``.
    integrator
        Shooting integrator: ``"rk4"`` (``steps`` sub-steps) or ``"cvodes"``; ignored for
        collocation and discrete models.
    degree, scheme
        Collocation polynomial degree and points (``"legendre"``, ``"radau"``).
    smoothing
        Weight of ``mean_k ||(u_{k+1} - u_k) / u_scale||^2`` added to the scaled
        objective (used by the minimum-time refinement's grid solve only).

    Raises
    ------
    ProblemError
        Unknown method, integrator or scheme.
    """
    if method not in METHODS:
        raise ProblemError(f"`method` must be one of {list(METHODS)} (got {method!r})")
    if integrator not in INTEGRATORS:
        raise ProblemError(f"`integrator` must be one of {list(INTEGRATORS)} (got {integrator!r})")
    if scheme not in SCHEMES:
        raise ProblemError(f"`scheme` must be one of {list(SCHEMES)} (got {scheme!r})")
    if spec.discrete and method == "collocation":
        raise ProblemError("`method` = 'collocation' needs continuous dynamics; a discrete step is transcribed "
                           "by multiple shooting")
    s, N = spec, intervals
    nx, nu, npar = s.nx, s.nu, s.np
    t_scale = float(s.time_guess)
    obj_scale = t_scale if s.min_time else 1.0
    ng = int(s.free_time) + npar
    d = degree if method == "collocation" else 0

    # ---- one stage, symbolic in scaled variables (SX) ----------------------------------
    Sym = ca.MX if (integrator == "cvodes" and method == "multiple_shooting" and not s.discrete) else ca.SX
    xs_k = Sym.sym("x", nx)
    gl_k = Sym.sym("g", ng)
    us_k = Sym.sym("u", nu)
    cs_k = Sym.sym("c", d * nx)
    t_k = Sym.sym("t")                                     # start time of the interval, s (fixed T) or fraction
    T_sym = gl_k[0] * t_scale if s.free_time else ca.DM(_fixed_T(s, N))
    p_phys = gl_k[int(s.free_time):] * ca.DM(s.p_scale) if npar else ca.DM.zeros(0)
    h = T_sym / N
    t0 = t_k * T_sym                                       # t_k is the interval's start as a fraction of T
    off, xsc, usc = ca.DM(s.x_offset), ca.DM(s.x_scale), ca.DM(s.u_scale)
    u_phys = us_k * usc

    def rhs_scaled(xs, t):
        return s.f(off + xs * xsc, u_phys, p_phys) / xsc

    def lag(xs, t):
        return s.lagrange(off + xs * xsc, u_phys, p_phys, t) if s.lagrange is not None else ca.DM(0)

    colloc_eq = ca.DM.zeros(0)
    if s.discrete:
        x_end = (s.f(off + xs_k * xsc, u_phys, p_phys) - off) / xsc
        quad = lag(xs_k, t0) * h if s.lagrange is not None else ca.DM(0)
    elif method == "collocation":
        tau, C, D, B = collocation_coefficients(d, scheme)
        pts = [xs_k] + [cs_k[j * nx:(j + 1) * nx] for j in range(d)]
        eqs, quad = [], ca.DM(0)
        for j in range(1, d + 1):
            xp = sum(C[r, j] * pts[r] for r in range(d + 1))
            tj = t0 + tau[j] * h
            eqs.append(h * rhs_scaled(pts[j], tj) - xp)
            if s.lagrange is not None:
                quad = quad + B[j] * lag(pts[j], tj) * h
        colloc_eq = ca.vertcat(*eqs)
        x_end = sum(D[r] * pts[r] for r in range(d + 1))
    elif integrator == "rk4":
        x_end, quad = xs_k, ca.DM(0)
        dt = h / steps
        for m in range(steps):
            tm = t0 + m * dt
            k1, q1 = rhs_scaled(x_end, tm), lag(x_end, tm)
            k2, q2 = rhs_scaled(x_end + dt / 2 * k1, tm + dt / 2), lag(x_end + dt / 2 * k1, tm + dt / 2)
            k3, q3 = rhs_scaled(x_end + dt / 2 * k2, tm + dt / 2), lag(x_end + dt / 2 * k2, tm + dt / 2)
            k4, q4 = rhs_scaled(x_end + dt * k3, tm + dt), lag(x_end + dt * k3, tm + dt)
            x_end = x_end + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if s.lagrange is not None:
                quad = quad + dt / 6 * (q1 + 2 * q2 + 2 * q3 + q4)
    else:  # CVODES over the interval, time normalised to [0, 1]
        x_end, quad = _cvodes_stage(s, xs_k, us_k, gl_k, t_k, T_sym, N)
    node_g = _path_at(s, xs_k, us_k, p_phys, t0)
    stage = ca.Function("stage", [xs_k, gl_k, us_k, cs_k, t_k], [x_end, quad, colloc_eq, node_g])
    stages = stage.map(N)

    # ---- the NLP, MX symbols per stage -------------------------------------------------
    X = [ca.MX.sym(f"X{k}", nx) for k in range(N + 1)]
    G = [ca.MX.sym(f"G{k}", ng) for k in range(N + 1)]
    U = [ca.MX.sym(f"U{k}", nu) for k in range(N)]
    Cc = [ca.MX.sym(f"C{k}", d * nx) for k in range(N)]
    x_lb, x_ub = (s.x_lb - s.x_offset) / s.x_scale, (s.x_ub - s.x_offset) / s.x_scale
    g_lb, g_ub = _global_bounds(s, t_scale)
    w, lbw, ubw = [], [], []
    for k in range(N + 1):
        if k == 0:
            lo, hi = (s.x0_lb - s.x_offset) / s.x_scale, (s.x0_ub - s.x_offset) / s.x_scale
        elif k == N:
            lo, hi = (s.xf_lb - s.x_offset) / s.x_scale, (s.xf_ub - s.x_offset) / s.x_scale
        else:
            lo, hi = x_lb, x_ub
        w += [X[k], G[k]]
        lbw += [lo, g_lb]
        ubw += [hi, g_ub]
        if k < N:
            w += [U[k], Cc[k]]
            lbw += [s.u_lb / s.u_scale, np.tile(x_lb, d)]
            ubw += [s.u_ub / s.u_scale, np.tile(x_ub, d)]
    t_frac = ca.DM(np.arange(N) / N).T
    x_next, quad, ceq, pg = stages(ca.horzcat(*X[:-1]), ca.horzcat(*G[:-1]), ca.horzcat(*U), ca.horzcat(*Cc), t_frac)
    # constraints stage by stage: [collocation_k, gap_k, path_k], then the terminal ones
    g, lbg, ubg = [], [], []
    n_path = 0 if s.path is None else s.lbg.size
    for k in range(N):
        if d:
            g.append(ceq[:, k])
            lbg.append(np.zeros(d * nx))
            ubg.append(np.zeros(d * nx))
        g.append(ca.vertcat(X[k + 1] - x_next[:, k], G[k + 1] - G[k]))
        lbg.append(np.zeros(nx + ng))
        ubg.append(np.zeros(nx + ng))
        if n_path:
            g.append(pg[:, k])
            lbg.append(s.lbg)
            ubg.append(s.ubg)
    T_end = G[N][0] * t_scale if s.free_time else _fixed_T(s, N)
    p_end = G[N][int(s.free_time):] * ca.DM(s.p_scale) if npar else ca.DM.zeros(0)
    x_N = off + X[N] * xsc
    if n_path and _path_state_only(s):
        g.append(s.path(x_N, ca.DM.zeros(nu), p_end, T_end))   # state-only path constraints hold at the end too
        lbg.append(s.lbg)
        ubg.append(s.ubg)
    if s.terminal is not None:
        g.append(s.terminal(x_N, p_end, T_end))
        lbg.append(s.lbh)
        ubg.append(s.ubh)
    f = ca.sum2(quad)
    if s.mayer is not None:
        f = f + s.mayer(x_N, p_end, T_end)
    if s.min_time:
        f = f + s.time_weight * T_end
    if s.input_rate_weight > 0 and N > 1:
        f = f + s.input_rate_weight * ca.sumsqr(ca.horzcat(*U[1:]) * usc - ca.horzcat(*U[:-1]) * usc)
    f = f / obj_scale
    if smoothing > 0 and N > 1:
        f = f + smoothing * ca.sumsqr(ca.horzcat(*U[1:]) - ca.horzcat(*U[:-1])) / (N - 1)
    nlp = NLP(w=ca.vertcat(*w), f=f, g=ca.vertcat(*g),
              lbw=np.concatenate([np.ravel(v) for v in lbw]), ubw=np.concatenate([np.ravel(v) for v in ubw]),
              lbg=np.concatenate([np.ravel(v) for v in lbg]) if lbg else np.zeros(0),
              ubg=np.concatenate([np.ravel(v) for v in ubg]) if ubg else np.zeros(0))
    size = stage.n_instructions() * N if Sym is ca.SX else 0
    return Transcription(spec, N, method, integrator, steps, d, scheme, nlp, t_scale, obj_scale, size)


def _fixed_T(s: OCPSpec, N: int) -> float:
    return float(s.T_fixed) if s.T_fixed is not None else float(N * s.dt)


def _global_bounds(s: OCPSpec, t_scale: float) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = [], []
    if s.free_time:
        lo.append(s.T_lb / t_scale)
        hi.append(s.T_ub / t_scale)
    if s.np:
        lo.extend(s.p_lb / s.p_scale)
        hi.extend(s.p_ub / s.p_scale)
    return np.asarray(lo, float), np.asarray(hi, float)


def _path_state_only(s: OCPSpec) -> bool:
    x, u, p, t = ca.SX.sym("x", s.nx), ca.SX.sym("u", s.nu), ca.SX.sym("p", s.np), ca.SX.sym("t")
    return not ca.depends_on(s.path(x, u, p, t), u)


def _path_at(s: OCPSpec, xs, us, p_phys, t):
    if s.path is None:
        return ca.DM.zeros(0)
    return s.path(ca.DM(s.x_offset) + xs * ca.DM(s.x_scale), us * ca.DM(s.u_scale), p_phys, t)


def _cvodes_stage(s: OCPSpec, xs_k, us_k, gl_k, t_k, T_sym, N: int):
    """One interval by CVODES in normalised time ``tau in [0, 1]`` with ``[u, g, t_k]`` as parameters."""
    nx, nu, ng = s.nx, s.nu, gl_k.shape[0]
    x = ca.SX.sym("x", nx)
    u = ca.SX.sym("u", nu)
    gl = ca.SX.sym("g", ng)
    tk = ca.SX.sym("tk")
    tau = ca.SX.sym("tau")
    T = gl[0] * float(s.time_guess) if s.free_time else ca.DM(_fixed_T(s, N))
    p = gl[int(s.free_time):] * ca.DM(s.p_scale) if s.np else ca.DM.zeros(0)
    h = T / N
    t = tk * T + tau * h
    xp = ca.DM(s.x_offset) + x * ca.DM(s.x_scale)
    up = u * ca.DM(s.u_scale)
    dae = {"x": x, "p": ca.vertcat(u, gl, tk), "t": tau, "ode": h * s.f(xp, up, p) / ca.DM(s.x_scale)}
    if s.lagrange is not None:
        dae["quad"] = h * s.lagrange(xp, up, p, t)
    F = ca.integrator("interval", "cvodes", dae, 0.0, 1.0, {"reltol": 1e-10, "abstol": 1e-10})
    out = F(x0=xs_k, p=ca.vertcat(us_k, gl_k, t_k))
    quad = out["qf"] if s.lagrange is not None else ca.DM(0)
    return out["xf"], quad
