"""NMPC step time on the BCD: warm-started step vs a cold IPOPT re-solve of the same NLP.

Runs the closed loop of ``problems/bcd_track_5m_to_5p05m.toml`` (virtual plan, noise-free depth),
and at every step also solves the same NLP cold from the reference-based initial point.  Prints
medians over all steps of several repetitions and their ratio.

Run: ``python benchmarks/bench_bcd_nmpc.py [--repeats 3] [--horizon 50]``
"""
from __future__ import annotations

import argparse

import numpy as np

import fishocp
from fishocp.applications.bcd import DepthNMPC


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--horizon", type=int, default=50)
    parser.add_argument("--dt", type=float, default=0.2)
    args = parser.parse_args()
    problem = fishocp.BCDMinTimeDepthChange(5.0, 5.05)
    model = problem.model
    plan = problem.virtual().solve()
    steps = int(np.ceil((plan.final_time + 10.0) / args.dt))
    t = np.arange(steps + args.horizon + 1) * args.dt
    ref = plan.sample(t)
    _, u_ref = (np.asarray(v).ravel() for v in model.inverse_dynamics(ref.position, ref.velocity, ref.acceleration, ref.jerk))
    nmpc = DepthNMPC(model, args.dt, args.horizon, problem.params.u_max, model.max_descent_velocity())
    warm, cold, iters_w, iters_c, gaps = [], [], [], [], []
    for _ in range(args.repeats):
        nmpc.reset()
        x = model.equilibrium(5.0)[0]
        for k in range(steps):
            window = (ref.position[k:k + args.horizon + 1], ref.velocity[k:k + args.horizon + 1], u_ref[k:k + args.horizon])
            # cold first: the warm step records the applied input, which the next NLP's rate term reads
            c = nmpc.step(x, *window, cold=True)
            w = nmpc.step(x, *window)
            warm.append(w.solve_time)
            cold.append(c.solve_time)
            iters_w.append(w.iterations)
            iters_c.append(c.iterations)
            gaps.append(abs(w.u - c.u) / problem.params.u_max)
            x = _advance(model, x, w.u, args.dt)
    print(f"BCD NMPC, horizon {args.horizon} x {args.dt} s, {steps} closed-loop steps x {args.repeats} repetitions")
    print(f"  warm-started step : median {1e3 * np.median(warm):8.2f} ms, median iterations {np.median(iters_w):.0f}")
    print(f"  cold re-solve     : median {1e3 * np.median(cold):8.2f} ms, median iterations {np.median(iters_c):.0f}")
    print(f"  ratio warm / cold : {np.median(warm) / np.median(cold):.3f}")
    print(f"  max |u_warm - u_cold| / u_max over all steps: {max(gaps):.2e}")


def _advance(model, x, u, dt, substeps=10):
    import casadi as ca

    from fishocp.models import rk4_step

    xs, us = ca.SX.sym("x", 3), ca.SX.sym("u", 1)
    if not hasattr(_advance, "step"):
        _advance.step = ca.Function("plant", [xs, us], [rk4_step(model.f, xs, us, dt, substeps)])
    return np.asarray(_advance.step(x, u)).ravel()


if __name__ == "__main__":
    main()
