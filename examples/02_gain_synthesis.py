"""Sec. 4.1-4.2.1 of the seed: steering gains of the robotic fish, designed and certified
======================================================================================

Designs the OSFC of Sec. 4.1 (``problems/gains_osfc_seed.toml``: state feedback from
continuous-time poles, observer, reference gain of Eq. 4.3) and the PETC gains of Eq. 4.20
(``problems/gains_petc_seed.toml``: integral action of Eq. 4.5-4.7), analyses every gain set the
seed prints (``problems/gains_analyse_seed.toml``) and writes

* ``02_gain_pole_maps.png``: closed-loop and observer poles in the z-plane, designed vs printed,
  including the experimental gains of Sec. 4.2.4, which are unstable on the identified model;
* ``02_gain_step_response.png``: nominal closed-loop heading and bias for ψ_d = 1 rad (OSFC,
  Sec. 4.1) and ψ_d = π/4 rad (PETC, Fig. 4.4), with the observer in the loop;
* ``02_gain_bcd_lqr.png``, ``02_gain_bcd_poles.png``: the continuous-time designs for the BCD
  linearised at 5 m (``problems/gains_bcd_*.toml``), their poles in s, the poles of the loop
  sampled at 0.2 s in z, and the step responses of both (``GainSolution.plot()``).

Run: ``python examples/02_gain_synthesis.py``
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import control  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fishocp.io.problem_files import load

# sphinx-gallery (the docs) runs the script without ``__file__``, with ``sys.argv[0]`` set to it
HERE = Path(globals().get("__file__", sys.argv[0])).resolve().parent
ROOT = HERE.parent
OUT = HERE / "out"


def step(solution, reference: float, duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Heading and bias of the nominal closed loop for a constant reference, from rest."""
    loop = solution.closed_loop()
    t = np.arange(0.0, duration + 1e-9, solution.model.dt)
    response = control.forced_response(loop, T=t, U=reference * np.ones_like(t))
    y = np.asarray(response.outputs)
    return t, y[0], y[1]


def pole_maps(designs: dict, printed) -> plt.Figure:
    """One panel per controller: designed poles (+ requested) and the printed gains' poles."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.4))
    theta = np.linspace(-0.45, 0.45, 200)
    panels = [("OSFC, Sec. 4.1", designs["osfc"], printed["osfc"]),
              ("PETC, Eq. 4.20", designs["petc"], printed["petc"]),
              ("experiment, Sec. 4.2.4", None, printed["petc_experiment"])]
    for ax, (title, design, given) in zip(axes, panels):
        ax.plot(np.cos(theta), np.sin(theta), color="0.5", lw=1, label="|z| = 1")
        if design is not None:
            req = design.requested_poles
            ax.plot(req.real, req.imag, "+", color="k", ms=13, label="requested")
            ax.plot(design.closed_loop_poles.real, design.closed_loop_poles.imag, "x", color="C0", ms=9,
                    label="designed closed loop")
            ax.plot(design.observer_poles.real, design.observer_poles.imag, "o", mfc="none", color="C1", ms=8,
                    label="designed observer")
        cl = given.closed_loop_poles
        ax.plot(cl.real, cl.imag, "s", mfc="none", color="C3" if not given.stable else "C2", ms=10,
                label=f"printed gains ({'stable' if given.stable else 'UNSTABLE'})")
        ax.set_xlim(-0.05, 1.12)
        ax.set_ylim(-0.3, 0.3)
        ax.set_xlabel("Re z")
        ax.set_ylabel("Im z")
        ax.set_title(f"{title}: ρ = {given.spectral_radius:.4f} (printed)", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return fig


def step_responses(designs: dict, printed) -> plt.Figure:
    """Heading ψ and bias δ for the designed and printed gain sets."""
    fig, (ax_y, ax_u) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    cases = [("OSFC designed", designs["osfc"], 1.0, "C0", "-"),
             ("OSFC printed (K, Kd of Sec. 4.1)", printed["osfc"], 1.0, "C0", "--"),
             ("PETC designed", designs["petc"], math.pi / 4, "C2", "-"),
             ("PETC printed (Eq. 4.20)", printed["petc"], math.pi / 4, "C2", "--"),
             ("experiment K (Sec. 4.2.4)", printed["petc_experiment"], math.pi / 4, "C3", ":")]
    for label, sol, ref, color, style in cases:
        t, y, u = step(sol, ref, 60.0)
        ax_y.step(t, y, where="post", color=color, ls=style, label=label)
        ax_u.step(t, u, where="post", color=color, ls=style)
    for ref in (1.0, math.pi / 4):
        ax_y.axhline(ref, color="0.6", lw=0.8)
    ax_y.set_ylim(-0.2, 1.6)
    ax_y.set_ylabel("heading ψ [rad]")
    ax_u.set_ylabel("bias δ [rad]")
    ax_u.set_xlabel("time [s]")
    ax_u.set_ylim(-4, 2)
    ax_y.legend(fontsize=8)
    ax_y.set_title("Nominal closed loop on the identified model (Eq. 4.1), observer in the loop")
    fig.tight_layout()
    return fig


def main() -> None:
    """Design, analyse, print the comparison and write the figures."""
    OUT.mkdir(parents=True, exist_ok=True)
    designs = {name: load(ROOT / "problems" / f"gains_{name}_seed.toml").solve().raise_for_status()
               for name in ("osfc", "petc")}
    # the experimental set of Sec. 4.2.4 is unstable on Eq. 4.1: the analysis is not_certified, its numbers usable
    printed = load(ROOT / "problems" / "gains_analyse_seed.toml").solve().raise_for_status(allow_inaccurate=True)
    for name, sol in designs.items():
        seed = printed[name]
        print(f"{name}: K designed {np.round(sol.K, 4).tolist()} vs printed {seed.K.tolist()}; "
              f"ε = {sol.sigma_bound:.3g}; residuals {sol.residuals().to_dict()}")
    print(f"experiment gains stable: {printed['petc_experiment'].stable} "
          f"(spectral radius {printed['petc_experiment'].spectral_radius:.4f})")
    for fig, name in ((pole_maps(designs, printed), "02_gain_pole_maps.png"),
                      (step_responses(designs, printed), "02_gain_step_response.png")):
        fig.savefig(OUT / name, dpi=120)
        plt.close(fig)
        print(f"wrote {OUT / name}")
    for name in ("lqr", "poles"):
        sol = load(ROOT / "problems" / f"gains_bcd_{name}_5m.toml").solve().raise_for_status()
        print(f"bcd_{name}: {sol.message}; margins {sol.certificates.margins}")
        fig = sol.plot()[0].figure
        fig.savefig(OUT / f"02_gain_bcd_{name}.png", dpi=120)
        plt.close(fig)
        print(f"wrote {OUT / f'02_gain_bcd_{name}.png'}")


if __name__ == "__main__":
    main()
