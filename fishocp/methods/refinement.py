"""Switching-time refinement of a grid solution of a minimum-time OCP.

A grid solve pins switching instants to grid points.  Refinement reads the arc
structure off the grid solution -- input at a bound (bang), a state constraint
active (boundary arc), or neither (free) -- and re-solves with the arc durations
as decision variables:

* bang arc: the input is the bound;
* boundary arc of constraint ``h(x) = 0`` with relative degree ``r``: the entry
  point satisfies ``h = L_f h = ... = L_f^{r-1} h = 0`` and the input is the
  boundary control ``u_b(x)`` solving ``L_f^r h(x, u) = 0`` (Lie derivatives of
  the model's own CasADi ``f``), so the state stays on the constraint exactly;
* free arc: a piecewise-constant input on a sub-grid scaled with the arc.

The switching times then come out as continuous variables, not grid points.
For the triple integrator every arc integrates exactly with RK4, so the refined
final time equals the analytic one to solver tolerance.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from fishocp.models.base import rk4_step
from fishocp.results.trajectory import Arc, ArcKind

from .min_time_ocp import MinTimeOCP
from .nlp import NLP

__all__ = ["ArcPlan", "detect_arcs", "boundary_law", "RefinedTranscription", "transcribe_arcs", "UnsupportedArcs"]


class UnsupportedArcs(Exception):
    """The detected arc structure cannot be transcribed (no boundary control exists).

    Raised by :func:`boundary_law` / :func:`transcribe_arcs` and caught by the
    minimum-time backends, which then report the unrefined grid solution with a
    status that says so; it never reaches a user.
    """


@dataclass(frozen=True)
class ArcPlan:
    """An arc read off a grid solution.

    Attributes
    ----------
    kind
        Bang (upper/lower), boundary or free.
    first, last
        Grid intervals ``first..last`` (inclusive) it covers.
    state, side
        For boundary arcs: index of the constrained state and ``+1`` (upper) / ``-1`` (lower).
    """

    kind: ArcKind
    first: int
    last: int
    state: int = -1
    side: int = 0

    @property
    def count(self) -> int:
        """Number of grid intervals covered."""
        return self.last - self.first + 1


def detect_arcs(ocp: MinTimeOCP, x: np.ndarray, u: np.ndarray, tol: float = 1e-3) -> list[ArcPlan]:
    """Classify grid intervals and merge them into arcs.

    An interval is on a boundary arc when both its end nodes are within
    ``tol`` (scaled) of the same finite state bound; else it is a bang when the
    input is within ``tol`` of a bound; else free.  Single free intervals between
    two other arcs are switching artefacts of the grid and are dropped (their
    time goes to the neighbours, which the refinement re-balances).
    """
    n = u.shape[0]
    xs = ocp.x_scale
    labels: list[tuple[ArcKind, int, int]] = []
    span = ocp.u_ub - ocp.u_lb
    for k in range(n):
        label: tuple[ArcKind, int, int] | None = None
        for i in range(ocp.model.nx):
            for side, bound in ((1, ocp.x_ub[i]), (-1, ocp.x_lb[i])):
                if np.isfinite(bound) and all(abs(x[j, i] - bound) <= tol * xs[i] for j in (k, k + 1)):
                    label = (ArcKind.BOUNDARY, i, side)
        if label is None:
            if np.all(u[k] >= ocp.u_ub - tol * span):
                label = (ArcKind.UPPER, -1, 0)
            elif np.all(u[k] <= ocp.u_lb + tol * span):
                label = (ArcKind.LOWER, -1, 0)
            else:
                label = (ArcKind.FREE, -1, 0)
        labels.append(label)
    arcs: list[ArcPlan] = []
    for k, (kind, i, side) in enumerate(labels):
        if arcs and (arcs[-1].kind, arcs[-1].state, arcs[-1].side) == (kind, i, side):
            arcs[-1] = ArcPlan(kind, arcs[-1].first, k, i, side)
        else:
            arcs.append(ArcPlan(kind, k, k, i, side))
    return _regularise(arcs)


def _same(a: ArcPlan, b: ArcPlan) -> bool:
    return (a.kind, a.state, a.side) == (b.kind, b.state, b.side)


def _regularise(arcs: list[ArcPlan], short: int = 2) -> list[ArcPlan]:
    """Remove grid artefacts from a raw arc sequence.

    * a free arc of at most ``short`` intervals between two other arcs is the
      interval that contains a switching instant: dropped;
    * anything between two boundary arcs of the same constraint is chattering
      along the constraint (the grid checks it only at nodes): absorbed.
    Neighbouring arcs of the same kind are merged after each pass.
    """
    def merge(seq: list[ArcPlan]) -> list[ArcPlan]:
        out: list[ArcPlan] = []
        for arc in seq:
            if out and _same(out[-1], arc):
                out[-1] = ArcPlan(arc.kind, out[-1].first, arc.last, arc.state, arc.side)
            elif out and arc.first > out[-1].last + 1:  # close a gap left by a dropped arc
                out.append(ArcPlan(arc.kind, out[-1].last + 1, arc.last, arc.state, arc.side))
            else:
                out.append(arc)
        return out

    seq = merge(arcs)
    changed = True
    while changed:
        changed = False
        for j in range(1, len(seq) - 1):
            prev, arc, nxt = seq[j - 1], seq[j], seq[j + 1]
            if prev.kind is ArcKind.BOUNDARY and _same(prev, nxt) and not _same(arc, prev):
                seq = merge(seq[:j] + [ArcPlan(prev.kind, arc.first, arc.last, prev.state, prev.side)] + seq[j + 1:])
                changed = True
                break
            if arc.kind is ArcKind.FREE and arc.count <= short:
                seq = merge(seq[:j] + seq[j + 1:])
                changed = True
                break
    return seq


def boundary_law(ocp: MinTimeOCP, state: int, side: int) -> tuple[ca.Function, ca.Function, int]:
    """Entry conditions and boundary control for the constraint ``side * (x_i - bound) <= 0``.

    Returns
    -------
    entry
        ``entry(x) -> [h, L_f h, ..., L_f^{r-1} h]`` (all zero at arc entry).
    control
        ``control(x) -> u_b`` keeping ``L_f^r h = 0``.
    order
        The relative degree ``r``.
    """
    model = ocp.model
    if model.nu != 1:
        raise UnsupportedArcs("boundary arcs need a single input")
    x = ca.SX.sym("x", model.nx)
    u = ca.SX.sym("u", model.nu)
    bound = ocp.x_ub[state] if side > 0 else ocp.x_lb[state]
    rhs = model.f(x, u)
    derivs = [x[state] - bound]
    while not ca.depends_on(derivs[-1], u):
        if len(derivs) > model.nx:
            raise UnsupportedArcs(f"state {state} is not influenced by the input")
        derivs.append(ca.jtimes(derivs[-1], x, rhs))
    last = derivs.pop()
    gain = ca.jacobian(last, u)
    drift = ca.substitute(last, u, ca.DM.zeros(model.nu))
    u_b = -drift / gain
    return ca.Function("entry", [x], [ca.vertcat(*derivs)]), ca.Function("u_boundary", [x], [u_b]), len(derivs)


@dataclass(frozen=True, eq=False)
class RefinedTranscription:
    """The multi-arc NLP and how to read it back."""

    ocp: MinTimeOCP
    arcs: tuple[ArcPlan, ...]
    subintervals: tuple[int, ...]
    steps: int
    nlp: NLP
    t_scale: float
    laws: dict[int, ca.Function]
    index: dict[str, list[slice]]

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[Arc]]:
        """Nodes ``t``, ``x``, ``u`` (physical) and the arcs, from scaled ``w``."""
        ocp = self.ocp
        durations = w[self.index["tau"][0]] * self.t_scale
        xs = [ocp.x_offset + w[s] * ocp.x_scale for s in self.index["x"]]
        t_nodes, x_nodes, u_nodes, arcs = [0.0], [xs[0]], [], []
        node, start = 0, 0.0
        free = iter(self.index["u"])
        for a, (plan, m) in enumerate(zip(self.arcs, self.subintervals)):
            h = durations[a] / m
            arcs.append(Arc(plan.kind, start, float(durations[a])))
            for j in range(m):
                xk = xs[node]
                if plan.kind is ArcKind.UPPER:
                    uk = ocp.u_ub.copy()
                elif plan.kind is ArcKind.LOWER:
                    uk = ocp.u_lb.copy()
                elif plan.kind is ArcKind.BOUNDARY:
                    uk = np.asarray(self.laws[a](xk), float).ravel()
                else:
                    uk = w[next(free)] * ocp.u_scale
                u_nodes.append(uk)
                node += 1
                t_nodes.append(start + (j + 1) * h)
                x_nodes.append(xs[node])
            start += float(durations[a])
        u_nodes.append(u_nodes[-1])
        return np.asarray(t_nodes), np.asarray(x_nodes), np.asarray(u_nodes), arcs


def transcribe_arcs(ocp: MinTimeOCP, arcs: list[ArcPlan], t_scale: float, steps: int = 1,
                    min_subintervals: int = 1) -> RefinedTranscription:
    """Multiple shooting over arcs whose durations are decision variables."""
    model = ocp.model
    nx, nu = model.nx, model.nu
    xs, us = ocp.x_scale, ocp.u_scale
    subs = tuple(max(min_subintervals, a.count) for a in arcs)
    # step Functions built once in SX and called on MX symbols: the NLP graph stays small
    off = ocp.x_offset
    xs_sym, u_sym, h_sym = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("h")
    # the dynamics in scaled states, x_s' = f(off + S x_s, u) / S, integrated as such
    f_scaled = ca.Function("f_scaled", [xs_sym, u_sym], [model.f(off + xs_sym * xs, u_sym) / xs])
    shoot = ca.Function("shoot", [xs_sym, u_sym, h_sym], [rk4_step(f_scaled, xs_sym, u_sym, h_sym, steps)])
    tau = ca.MX.sym("tau", len(arcs))
    w_x = [ca.MX.sym(f"X{k}", nx) for k in range(sum(subs) + 1)]
    w, lbw, ubw, g, lbg, ubg = [tau], [np.zeros(len(arcs))], [np.full(len(arcs), np.inf)], [], [], []
    index: dict[str, list[slice]] = {"tau": [slice(0, len(arcs))], "x": [], "u": []}
    offset = len(arcs)

    def add_var(sym: ca.MX, lb: np.ndarray, ub: np.ndarray, key: str) -> None:
        nonlocal offset
        w.append(sym)
        lbw.append(lb)
        ubw.append(ub)
        index[key].append(slice(offset, offset + sym.shape[0]))
        offset += sym.shape[0]

    laws: dict[int, ca.Function] = {}
    node = 0
    add_var(w_x[0], (ocp.x0 - off) / xs, (ocp.x0 - off) / xs, "x")
    for a, (plan, m) in enumerate(zip(arcs, subs)):
        h = tau[a] * t_scale / m
        if plan.kind is ArcKind.BOUNDARY:
            entry, law, _ = boundary_law(ocp, plan.state, plan.side)
            laws[a] = law
            x_phys = off + xs_sym * xs
            f_cl = ca.Function("f_closed_loop", [xs_sym, u_sym], [model.f(x_phys, law(x_phys)) / xs])
            shoot_cl = ca.Function("shoot_closed_loop", [xs_sym, h_sym],
                                   [rk4_step(f_cl, xs_sym, ca.DM.zeros(nu), h_sym, steps)])
            law_scaled = ca.Function("u_boundary_scaled", [xs_sym], [law(x_phys) / us])
            g.append(entry(off + w_x[node] * xs) / np.maximum(xs[plan.state], 1e-300))
            lbg.append(np.zeros(entry.size1_out(0)))
            ubg.append(np.zeros(entry.size1_out(0)))
        for j in range(m):
            xk = w_x[node]
            if plan.kind is ArcKind.UPPER:
                x_next = shoot(xk, ca.DM(ocp.u_ub), h)
            elif plan.kind is ArcKind.LOWER:
                x_next = shoot(xk, ca.DM(ocp.u_lb), h)
            elif plan.kind is ArcKind.BOUNDARY:
                x_next = shoot_cl(xk, h)
                g.append(law_scaled(xk))
                lbg.append(ocp.u_lb / us)
                ubg.append(ocp.u_ub / us)
            else:
                uk = ca.MX.sym(f"U{a}_{j}", nu)
                add_var(uk, ocp.u_lb / us, ocp.u_ub / us, "u")
                x_next = shoot(xk, uk * us, h)
            node += 1
            last = node == sum(subs)
            lb = (ocp.xf_lb if last else ocp.x_lb) - off
            ub = (ocp.xf_ub if last else ocp.x_ub) - off
            lb, ub = lb / xs, ub / xs
            add_var(w_x[node], lb, ub, "x")
            g.append(w_x[node] - x_next)
            lbg.append(np.zeros(nx))
            ubg.append(np.zeros(nx))
    nlp = NLP(
        w=ca.vertcat(*w),
        f=ca.sum1(tau),  # scaled total time
        g=ca.vertcat(*g),
        lbw=np.concatenate([np.ravel(v) for v in lbw]),
        ubw=np.concatenate([np.ravel(v) for v in ubw]),
        lbg=np.concatenate([np.ravel(v) for v in lbg]),
        ubg=np.concatenate([np.ravel(v) for v in ubg]),
    )
    return RefinedTranscription(ocp, tuple(arcs), subs, steps, nlp, t_scale, laws, index)


def refined_guess(rt: RefinedTranscription, t_grid: np.ndarray, flow) -> np.ndarray:
    """Scaled initial point for the refined NLP from a grid solution's nodes and flow."""
    ocp = rt.ocp
    w0 = np.zeros(rt.nlp.w.shape[0])
    starts = [t_grid[a.first] for a in rt.arcs]
    ends = [t_grid[a.last + 1] for a in rt.arcs]
    # stretch the arcs so they tile [0, T]
    for a in range(len(rt.arcs) - 1):
        ends[a] = starts[a + 1]
    ends[-1] = t_grid[-1]
    starts[0] = 0.0
    durations = np.array(ends) - np.array(starts)
    w0[rt.index["tau"][0]] = durations / rt.t_scale
    node_times = [0.0]
    for a, m in enumerate(rt.subintervals):
        node_times += list(starts[a] + durations[a] * np.arange(1, m + 1) / m)
    x_nodes, u_nodes = flow(np.asarray(node_times))
    for s, xk in zip(rt.index["x"], x_nodes):
        w0[s] = (xk - ocp.x_offset) / ocp.x_scale
    free_nodes = []
    k = 0
    for a, (plan, m) in enumerate(zip(rt.arcs, rt.subintervals)):
        for j in range(m):
            if plan.kind is ArcKind.FREE:
                free_nodes.append(u_nodes[k])
            k += 1
    for s, uk in zip(rt.index["u"], free_nodes):
        w0[s] = uk / ocp.u_scale
    return w0
