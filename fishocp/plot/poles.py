"""Pole maps and step responses of designed loops (matplotlib, imported when drawing)."""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["plot_pole_map", "plot_step_response"]


def plot_pole_map(ax: Any, poles: Mapping[str, np.ndarray | None], *, continuous: bool, title: str = "") -> Any:
    """Poles in the z-plane (unit circle drawn) or the s-plane (imaginary axis drawn).

    Parameters
    ----------
    ax
        Matplotlib axes.
    poles
        Label -> poles; the labels ``requested`` (+), ``closed loop`` (x), ``observer`` (o),
        ``sampled loop`` (diamond) get their own markers, others dots.  None entries are skipped.
    continuous
        s-plane (True) or z-plane (False).
    """
    styles = {"requested": dict(marker="+", ms=12, color="k"), "closed loop": dict(marker="x", ms=9, color="C0"),
              "observer": dict(marker="o", mfc="none", ms=8, color="C1"),
              "sampled loop": dict(marker="D", mfc="none", ms=7, color="C2"),
              "exp(sT)": dict(marker="+", ms=10, color="C3")}
    if continuous:
        ax.axvline(0.0, color="0.6", lw=1)
        ax.axhline(0.0, color="0.85", lw=0.8)
    else:
        t = np.linspace(0, 2 * np.pi, 400)
        ax.plot(np.cos(t), np.sin(t), color="0.6", lw=1)
        ax.set_aspect("equal")
    for label, values in poles.items():
        if values is None or len(values) == 0:
            continue
        values = np.asarray(values, dtype=complex)
        style = styles.get(label, dict(marker=".", ms=8))
        ax.plot(values.real, values.imag, ls="none", label=label, **style)
    ax.set_xlabel("Re s [rad/s]" if continuous else "Re z")
    ax.set_ylabel("Im s [rad/s]" if continuous else "Im z")
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=7)
    return ax


def plot_step_response(axes: Sequence[Any], t: np.ndarray, outputs: np.ndarray, names: Sequence[str], *,
                       discrete: bool, label: str = "", input_name: str = "") -> Sequence[Any]:
    """Responses of the closed loop's outputs to a unit step on one input, one panel per output.

    Parameters
    ----------
    axes
        One axes per output.
    t
        Times, s.
    outputs
        Output signals, shape (len(names), len(t)).
    names
        Output names (``y`` then ``u``).
    discrete
        Draw as a staircase (sample-and-hold).
    input_name
        The input stepped (named in the title of the first panel).
    """
    for ax, name, y in zip(axes, names, np.atleast_2d(outputs)):
        if discrete:
            ax.step(t, y, where="post", label=label)
        else:
            ax.plot(t, y, label=label)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    if input_name and len(axes):
        axes[0].set_title(f"unit step on {input_name}", fontsize=10)
    if len(axes):
        axes[-1].set_xlabel("time [s]")
    return axes
