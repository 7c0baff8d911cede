"""Switching-time refinement of a grid solution of a minimum-time OCP.

A grid solve pins switching instants to grid points.  Refinement reads the arc
structure off the grid solution -- input at a bound (bang), a state constraint
active (boundary arc), or neither (free) -- and re-solves with the arc durations
as decision variables:

* bang arc: the input is the bound;
* boundary arc of constraint ``h(x) = 0`` with relative degree ``r``: the entry
  point satisfies ``h = L_f h = ... = L_f^{r-1} h = 0`` and the input is the
  boundary control ``u_b(x)`` solving ``L_f^r h(x, u) = 0`` (Lie derivatives of
  the model's own CasADi ``f``), so the state stays on the constraint exactly.
  ``h`` is a state bound ``x_i - bound`` or an active path constraint
  ``g_j(x, u) - bound`` (relative degree 0 when it depends on the input; the
  boundary control must then be affine in the input to have a closed form);
* free arc: a piecewise-constant input on a sub-grid scaled with the arc.

The switching times then come out as continuous variables, not grid points.
For the triple integrator every arc integrates exactly with RK4, so the refined
final time equals the analytic one to solver tolerance.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from fishocp.models.base import rk4_step
from fishocp.results.trajectory import Arc, ArcKind

from .min_time_ocp import MinTimeOCP
from .nlp import NLP

__all__ = ["ArcPlan", "detect_arcs", "boundary_law", "RefinedTranscription", "transcribe_arcs", "UnsupportedArcs",
           "dense_violation"]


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
    constraint
        For boundary arcs of a path constraint: its index in ``MinTimeOCP.path`` (``state`` is -1).
    """

    kind: ArcKind
    first: int
    last: int
    state: int = -1
    side: int = 0
    constraint: int = -1

    @property
    def key(self) -> tuple[ArcKind, int, int, int]:
        """What makes two arcs the same arc: kind and constraint."""
        return (self.kind, self.state, self.side, self.constraint)

    @property
    def count(self) -> int:
        """Number of grid intervals covered."""
        return self.last - self.first + 1


def detect_arcs(ocp: MinTimeOCP, x: np.ndarray, u: np.ndarray, tol: float = 1e-3) -> list[ArcPlan]:
    """Classify grid intervals and merge them into arcs.

    An interval is a bang when the input is within ``tol`` of a bound (a state
    that only creeps away from its bound, such as a depth leaving the surface
    under full input, is not on a boundary arc); else it is on a boundary arc
    when both its end nodes are within ``tol`` (scaled) of the same finite state
    bound, or of the same finite bound of a path constraint (scaled by that
    constraint's range over the grid); else free.  Single
    free intervals between two other arcs are switching artefacts of the grid and
    are dropped (their time goes to the neighbours, which the refinement re-balances).
    """
    n = u.shape[0]
    xs = ocp.x_scale
    near_path = _path_activity(ocp, x, u, tol)
    labels: list[tuple[ArcKind, int, int, int]] = []
    span = ocp.u_ub - ocp.u_lb
    for k in range(n):
        label: tuple[ArcKind, int, int, int] | None = None
        if np.all(u[k] >= ocp.u_ub - tol * span):
            label = (ArcKind.UPPER, -1, 0, -1)
        elif np.all(u[k] <= ocp.u_lb + tol * span):
            label = (ArcKind.LOWER, -1, 0, -1)
        if label is None:
            for i in range(ocp.model.nx):
                for side, bound in ((1, ocp.x_ub[i]), (-1, ocp.x_lb[i])):
                    if np.isfinite(bound) and all(abs(x[j, i] - bound) <= tol * xs[i] for j in (k, k + 1)):
                        label = (ArcKind.BOUNDARY, i, side, -1)
        if label is None:
            label = next(((ArcKind.BOUNDARY, -1, side, j) for j, side in near_path(k)), None)
        labels.append(label or (ArcKind.FREE, -1, 0, -1))
    arcs: list[ArcPlan] = []
    for k, (kind, i, side, j) in enumerate(labels):
        if arcs and arcs[-1].key == (kind, i, side, j):
            arcs[-1] = replace(arcs[-1], last=k)
        else:
            arcs.append(ArcPlan(kind, k, k, i, side, j))
    return _regularise(arcs)


def _path_activity(ocp: MinTimeOCP, x: np.ndarray, u: np.ndarray, tol: float):
    """``near(k) -> [(j, side), ...]``: path constraints active at both ends of interval ``k``.

    A constraint is active at a node when it is within ``tol`` of a finite bound,
    relative to the farthest it gets from that bound over the grid (at least 1e-12).
    """
    if ocp.path is None:
        return lambda k: []
    n = u.shape[0]
    at = np.array([[np.asarray(ocp.path(x[k + e], u[k]), float).ravel() for e in (0, 1)] for k in range(n)])
    lb, ub = np.asarray(ocp.path_lb, float), np.asarray(ocp.path_ub, float)
    active = []
    for side, bound in ((1, ub), (-1, lb)):
        finite = np.isfinite(bound)
        dist = np.abs(at - np.where(finite, bound, 0.0))              # (n, 2, ng); unused where the bound is infinite
        scale = np.maximum(np.max(dist, axis=(0, 1)), 1e-12)          # how far the constraint gets from this bound
        active.append((side, finite & np.all(dist <= tol * scale, axis=1)))   # (n, ng)

    def near(k: int) -> list[tuple[int, int]]:
        return [(j, side) for side, mask in active for j in np.flatnonzero(mask[k])]
    return near


def _same(a: ArcPlan, b: ArcPlan) -> bool:
    return a.key == b.key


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
                out[-1] = replace(out[-1], last=arc.last)
            elif out and arc.first > out[-1].last + 1:  # close a gap left by a dropped arc
                out.append(replace(arc, first=out[-1].last + 1))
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
                seq = merge(seq[:j] + [replace(prev, first=arc.first, last=arc.last)] + seq[j + 1:])
                changed = True
                break
            if arc.kind is ArcKind.FREE and arc.count <= short:
                seq = merge(seq[:j] + seq[j + 1:])
                changed = True
                break
    return seq


def boundary_law(ocp: MinTimeOCP, state: int, side: int, constraint: int = -1
                 ) -> tuple[ca.Function, ca.Function, int, ca.Function]:
    """Entry conditions and boundary control for an active constraint.

    The constraint is ``side * (x_i - bound) <= 0`` for a state bound (``state = i``),
    or ``side * (g_j(x, u) - bound) <= 0`` for path constraint ``constraint = j``.

    Returns
    -------
    entry
        ``entry(x) -> [h, L_f h, ..., L_f^{r-1} h]`` (all zero at arc entry; empty when ``r = 0``).
    control
        ``control(x) -> u_b`` keeping ``L_f^r h = 0``.
    order
        The relative degree ``r``.
    rate
        ``rate(x, u) -> side * L_f^r h(x, u)``: at the exit point the next arc's input must
        make it ``<= 0`` (the state leaves the constraint towards the admissible side).

    Raises
    ------
    UnsupportedArcs
        More than one input, an input that does not reach the constraint, or a
        boundary control that is not affine in the input.
    """
    model = ocp.model
    if model.nu != 1:
        raise UnsupportedArcs("boundary arcs need a single input")
    x = ca.SX.sym("x", model.nx)
    u = ca.SX.sym("u", model.nu)
    rhs = model.f(x, u)
    if constraint >= 0:
        bound = (ocp.path_ub if side > 0 else ocp.path_lb)[constraint]
        derivs = [ocp.path(x, u)[constraint] - bound]
        what = f"path constraint {constraint}"
    else:
        bound = ocp.x_ub[state] if side > 0 else ocp.x_lb[state]
        derivs = [x[state] - bound]
        what = f"state {state}"
    while not ca.depends_on(derivs[-1], u):
        if len(derivs) > model.nx:
            raise UnsupportedArcs(f"{what} is not influenced by the input")
        derivs.append(ca.jtimes(derivs[-1], x, rhs))
    last = derivs.pop()
    gain = ca.jacobian(last, u)
    if ca.depends_on(gain, u):
        raise UnsupportedArcs(f"the boundary control of {what} is not affine in the input")
    drift = ca.substitute(last, u, ca.DM.zeros(model.nu))
    u_b = -drift / ca.substitute(gain, u, ca.DM.zeros(model.nu))
    entry = ca.vertcat(*derivs) if derivs else ca.DM.zeros(0, 1)
    return (ca.Function("entry", [x], [entry]), ca.Function("u_boundary", [x], [u_b]), len(derivs),
            ca.Function("exit_rate", [x, u], [side * last]))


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
    leaving: tuple[ca.Function, ca.MX] | None = None   # (exit rate, exit node) of the boundary arc just left
    add_var(w_x[0], (ocp.x0 - off) / xs, (ocp.x0 - off) / xs, "x")
    for a, (plan, m) in enumerate(zip(arcs, subs)):
        h = tau[a] * t_scale / m
        if plan.kind is ArcKind.BOUNDARY:
            entry, law, order, rate = boundary_law(ocp, plan.state, plan.side, plan.constraint)
            laws[a] = law
            x_phys = off + xs_sym * xs
            f_cl = ca.Function("f_closed_loop", [xs_sym, u_sym], [model.f(x_phys, law(x_phys)) / xs])
            shoot_cl = ca.Function("shoot_closed_loop", [xs_sym, h_sym],
                                   [rk4_step(f_cl, xs_sym, ca.DM.zeros(nu), h_sym, steps)])
            law_scaled = ca.Function("u_boundary_scaled", [xs_sym], [law(x_phys) / us])
            entry_scale = 1.0 if plan.constraint >= 0 else np.maximum(xs[plan.state], 1e-300)
            if order and node == 0:
                # entering at the fixed initial state: the conditions hold there or the arc cannot start there
                miss = float(np.max(np.abs(np.asarray(entry(ocp.x0), float)) / entry_scale))
                if miss > 1e-9:
                    raise UnsupportedArcs(f"the first arc is a boundary arc, but the initial state is {miss:.3g} "
                                          "(scaled) off its entry conditions")
            elif order:
                g.append(entry(off + w_x[node] * xs) / entry_scale)
                lbg.append(np.zeros(order))
                ubg.append(np.zeros(order))
        for j in range(m):
            xk = w_x[node]
            if plan.kind is ArcKind.UPPER:
                u_phys = ca.DM(ocp.u_ub)
                x_next = shoot(xk, u_phys, h)
            elif plan.kind is ArcKind.LOWER:
                u_phys = ca.DM(ocp.u_lb)
                x_next = shoot(xk, u_phys, h)
            elif plan.kind is ArcKind.BOUNDARY:
                x_next = shoot_cl(xk, h)
                u_phys = law_scaled(xk) * us
                g.append(law_scaled(xk))
                lbg.append(ocp.u_lb / us)
                ubg.append(ocp.u_ub / us)
            else:
                uk = ca.MX.sym(f"U{a}_{j}", nu)
                add_var(uk, ocp.u_lb / us, ocp.u_ub / us, "u")
                u_phys = uk * us
                x_next = shoot(xk, u_phys, h)
            if leaving is not None:   # the input after a boundary arc takes the state off the constraint
                g.append(leaving[0](off + leaving[1] * xs, u_phys))
                lbg.append(np.array([-np.inf]))
                ubg.append(np.zeros(1))
                leaving = None
            if ocp.path is not None:  # the other path constraints hold at every node (the arc's own by its law)
                _append_path(g, lbg, ubg, ocp, off + xk * xs, u_phys, plan.constraint)
            node += 1
            last = node == sum(subs)
            lb = (ocp.xf_lb if last else ocp.x_lb) - off
            ub = (ocp.xf_ub if last else ocp.x_ub) - off
            lb, ub = lb / xs, ub / xs
            add_var(w_x[node], lb, ub, "x")
            g.append(w_x[node] - x_next)
            lbg.append(np.zeros(nx))
            ubg.append(np.zeros(nx))
            if plan.kind is ArcKind.BOUNDARY and j == m - 1:  # the boundary control is admissible up to the exit
                g.append(law_scaled(w_x[node]))
                lbg.append(ocp.u_lb / us)
                ubg.append(ocp.u_ub / us)
                leaving = (rate, w_x[node])
            if last and ocp.path is not None and not _depends_on_input(ocp):
                _append_path(g, lbg, ubg, ocp, off + w_x[node] * xs, ca.DM.zeros(nu), plan.constraint)
    lbw_all, ubw_all = np.concatenate([np.ravel(v) for v in lbw]), np.concatenate([np.ravel(v) for v in ubw])
    lbg_all, ubg_all = np.concatenate([np.ravel(v) for v in lbg]), np.concatenate([np.ravel(v) for v in ubg])
    n_eq, n_free = int(np.sum(lbg_all == ubg_all)), int(np.sum(lbw_all < ubw_all))
    if n_eq > n_free:
        raise UnsupportedArcs(f"the detected arcs over-constrain the refined NLP ({n_eq} equality constraints, "
                              f"{n_free} free variables)")
    nlp = NLP(
        w=ca.vertcat(*w),
        f=ca.sum1(tau),  # scaled total time
        g=ca.vertcat(*g),
        lbw=lbw_all,
        ubw=ubw_all,
        lbg=lbg_all,
        ubg=ubg_all,
    )
    return RefinedTranscription(ocp, tuple(arcs), subs, steps, nlp, t_scale, laws, index)


def dense_violation(ocp: MinTimeOCP, flow, t_nodes: np.ndarray, per: int = 8) -> float:
    """Largest violation of the state bounds and path constraints between the nodes.

    ``flow(t) -> (x, u)`` is sampled ``per`` times per interval; state violations are
    scaled by ``x_scale``, path-constraint ones by the constraint's range over the samples
    (at least 1).  Grid and refined NLPs hold the constraints at nodes only; this is what
    they cannot see.
    """
    t_nodes = np.asarray(t_nodes, float)
    frac = np.arange(1, per) / per
    t = np.sort(np.concatenate([t_nodes, (t_nodes[:-1, None] + np.diff(t_nodes)[:, None] * frac).ravel()]))
    x, u = flow(t)
    x, u = np.atleast_2d(x), np.atleast_2d(u)
    with np.errstate(invalid="ignore"):
        over = np.maximum(x - ocp.x_ub, ocp.x_lb - x) / ocp.x_scale
    worst = float(np.nanmax(np.maximum(over, 0.0), initial=0.0))
    if ocp.path is not None:
        values = np.array([np.asarray(ocp.path(xk, uk), float).ravel() for xk, uk in zip(x, u)])
        lb, ub = np.asarray(ocp.path_lb, float), np.asarray(ocp.path_ub, float)
        scale = np.maximum(np.ptp(values, axis=0), 1.0)
        with np.errstate(invalid="ignore"):
            viol = np.maximum(np.nan_to_num(values - ub, nan=0.0, neginf=0.0), np.nan_to_num(lb - values, nan=0.0,
                                                                                          neginf=0.0)) / scale
        worst = max(worst, float(np.max(np.maximum(viol, 0.0), initial=0.0)))
    return worst


def _append_path(g: list, lbg: list, ubg: list, ocp: MinTimeOCP, x: ca.MX, u: ca.MX, skip: int) -> None:
    """Path constraints at one node, except constraint ``skip`` (held by its arc's boundary control)."""
    keep = [j for j in range(len(ocp.path_lb)) if j != skip]
    if keep:
        values = ocp.path(x, u)
        g.append(ca.vertcat(*[values[j] for j in keep]))
        lbg.append(np.asarray(ocp.path_lb, float)[keep])
        ubg.append(np.asarray(ocp.path_ub, float)[keep])


def _depends_on_input(ocp: MinTimeOCP) -> bool:
    x, u = ca.SX.sym("x", ocp.model.nx), ca.SX.sym("u", ocp.model.nu)
    return bool(ca.depends_on(ocp.path(x, u), u))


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
