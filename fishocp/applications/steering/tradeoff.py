"""Transmissions against heading error: the trade-off curves of PETC, OSFC, PID and the MPC.

Each controller family is swept over the one knob that sets how often it talks to the
robot, on one channel, with common random numbers (every point uses the same seeds, so the
plant, sensor and channel draws are shared):

* PETC (Eq. 4.14-4.19): the relative threshold ``sigma`` of Eq. 4.19;
* the dropout-aware MPC (:mod:`fishocp.control.mpc`): the deadband ``floor`` of the
  input-gap trigger (:class:`~fishocp.control.triggers.InputGapTrigger`);
* OSFC (Eq. 4.21) and PID (Sec. 4.2.4), which send at every slot: the channel's slot rate.

A point is ``(transmissions per run, mean steady-state MSE)``, transmissions counting lost
packets too.  One family *dominates* another at a point when it reaches at most the other's
MSE with fewer transmissions.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .scenario import ControllerKind, ControllerSpec, SteeringScenario

__all__ = ["TradeoffPoint", "tradeoff_points", "plot_tradeoff", "dominating_point"]


@dataclass(frozen=True)
class TradeoffPoint:
    """One configuration of a controller family on the trade-off plane.

    Attributes
    ----------
    family
        ``"PETC"``, ``"MPC"``, ``"OSFC"`` or ``"PID"``.
    knob, value
        The swept parameter (``"sigma"``, ``"floor"`` in rad^2, ``"rate"`` in Hz) and its value.
    transmissions
        Packets sent per run (lost ones too), mean over the runs.
    mse
        Steady-state heading MSE (rad^2), mean over the runs and sub-tasks (``mse_total``).
    mse_std
        Run-to-run standard deviation of the MSE, rad^2.
    bias_violations
        Commands beyond the servo bound per run, mean.
    """

    family: str
    knob: str
    value: float
    transmissions: float
    mse: float
    mse_std: float
    bias_violations: float


def tradeoff_points(scenario: SteeringScenario, *, petc_sigmas: Sequence[float] = (0.1, 0.2, 0.3, 0.5, 1.0),
                    mpc_floors: Sequence[float] = (0.001, 0.01, 0.03, 0.1, 0.3),
                    rates: Sequence[float] = (2.0, 1.0, 0.5), runs: int | None = None,
                    horizon: int = 20) -> list[TradeoffPoint]:
    """Sweep every family over its knob on the scenario's first channel.

    Parameters
    ----------
    scenario
        A steering scenario; its controllers are replaced, its first channel is used (for OSFC
        and PID with the slot rate replaced by each of ``rates``; when the sub-tasks set their
        own rates, as Table 4.1's do, OSFC and PID get the one point of the scenario's rates).
    petc_sigmas, mpc_floors, rates
        The knob values (empty: leave the family out).
    runs
        Monte Carlo runs per point (default the scenario's).
    horizon
        MPC horizon, samples, when the scenario has no input-gap MPC entry.

    The PETC and MPC points vary the scenario's own first PETC entry and first input-gap MPC
    entry (keeping e.g. Table 4.1's initial send), or default entries when it has none.

    Returns
    -------
    list of TradeoffPoint
        In the order PETC, MPC, OSFC, PID.
    """
    channel = scenario.channels[0]

    def base(kind: ControllerKind, default: ControllerSpec, **match: Any) -> ControllerSpec:
        for c in scenario.controllers:  # the file's own entry of that kind keeps its options
            if c.kind is kind and all(getattr(c, k) == v for k, v in match.items()):
                return c
        return default

    petc = base(ControllerKind.PETC, ControllerSpec(kind=ControllerKind.PETC))
    mpc = base(ControllerKind.MPC, ControllerSpec(kind=ControllerKind.MPC, horizon=horizon, trigger="input_gap"),
               trigger="input_gap")
    specs: list[tuple[str, str, float, ControllerSpec, Any]] = []
    specs += [("PETC", "sigma", s, dataclasses.replace(petc, sigma=s, name=""), channel) for s in petc_sigmas]
    specs += [("MPC", "floor", f, dataclasses.replace(mpc, floor=f, name=""), channel) for f in mpc_floors]
    if any(t.rate is not None for t in scenario.schedule):  # sub-tasks set their own rates (Table 4.1)
        rates = (channel.rate,) if rates else ()
    for family, kind in (("OSFC", ControllerKind.OSFC), ("PID", ControllerKind.PID)):
        specs += [(family, "rate", r, ControllerSpec(kind=kind), dataclasses.replace(channel, rate=r))
                  for r in rates]
    out = []
    for family, knob, value, spec, chan in specs:
        sc = scenario.replace(controllers=(spec,), channels=(chan,))
        r = sc.simulate(runs=runs).results[0]
        out.append(TradeoffPoint(family, knob, float(value), float(r["transmissions"]), float(r["mse_total"]),
                                 float(r.get("mse_total_std", np.nan)), float(r["bias_violations"])))
    return out


def dominating_point(points: Sequence[TradeoffPoint], family: str, than: TradeoffPoint) -> TradeoffPoint | None:
    """The point of ``family`` with the fewest transmissions among those at most ``than``'s MSE and
    strictly fewer transmissions, or ``None``."""
    better = [p for p in points if p.family == family and p.mse <= than.mse and p.transmissions < than.transmissions]
    return min(better, key=lambda p: p.transmissions) if better else None


def plot_tradeoff(points: Sequence[TradeoffPoint], ax: Any = None, title: str | None = None) -> Any:
    """Transmissions per run (x) against steady-state MSE (y), one line per family, knob values annotated.

    Parameters
    ----------
    points
        From :func:`tradeoff_points`.
    ax
        A matplotlib axes, or ``None`` for a new figure.
    title
        Axes title.

    Returns
    -------
    matplotlib.axes.Axes
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4.5))
    markers = {"PETC": "o", "MPC": "s", "OSFC": "^", "PID": "v"}
    for family in dict.fromkeys(p.family for p in points):
        pts = sorted((p for p in points if p.family == family), key=lambda p: p.transmissions)
        x, y = [p.transmissions for p in pts], [p.mse for p in pts]
        ax.plot(x, y, marker=markers.get(family, "."), label=family)
        for p in pts:
            ax.annotate(f"{p.value:g}", (p.transmissions, p.mse), textcoords="offset points", xytext=(3, 3),
                        fontsize=7)
    ax.set_xlabel("transmissions per run [packets]")
    ax.set_ylabel("steady-state MSE [rad$^2$]")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(title="knob: PETC sigma, MPC floor [rad$^2$], OSFC/PID rate [Hz]", fontsize=8, title_fontsize=8)
    if title:
        ax.set_title(title)
    return ax
