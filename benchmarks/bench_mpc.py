"""Event-triggered MPC step time (horizon 20) against do-mpc, and a 1000-run PETC Monte Carlo.

Part 1: the median time of one MPC step (update of the QP's bounds + OSQP warm-started
solve, :meth:`fishocp.control.mpc.MPCController.solve`) of the
default :class:`~fishocp.control.mpc.EventTriggeredMPC` (``cost="petc"``, horizon 20,
servo bound 0.5 rad) on the sequence of observer states ``x' = [x_bar; q_3]`` of a
pi/4 step run (Fig. 4.4 scenario, states visited in order, so that the warm start
sees what it sees in the loop).  Peers, on the same states:

* the same QP through qpsolvers/OSQP built and solved cold every step
  (``solver="qpsolvers"``);
* the same MPC written with do-mpc (discrete model ``x'+ = A' x' + B' u``, stage cost
  ``rho (u + K_a x')^2``, no terminal cost, the same bound; do-mpc's IPOPT with its own
  warm start from the previous solution), if do-mpc is installed.

Each peer runs the whole sequence ``REPEATS`` times; a repetition's figure is the
median over its steps, and the printed figure the median of the repetitions.  The
first inputs are compared (max difference) so that the tools solve the same problem.

Part 2: ``RUNS`` Monte Carlo runs of the 25-s PETC scenario
(``problems/steering_petc_step.toml``, 3 s straight + 22 s of control, CCR 2 Hz,
camera noise): wall time and runs/s of :meth:`SteeringScenario.simulate`.

Timings are printed, never asserted.

    python benchmarks/bench_mpc.py
"""
from __future__ import annotations

import statistics
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from fishocp.applications.steering.loop import run_loop
from fishocp.control.mpc.loop import EventTriggeredMPCLoop
from fishocp.control.mpc.problem import EventTriggeredMPC, augmented_model, petc_gain
from fishocp.io.problem_files import load

ROOT = Path(__file__).resolve().parents[1]
HORIZON, REPEATS, RUNS = 20, 5, 1000


def visited_states(problem: Any) -> np.ndarray:
    """Observer states ``[x_bar; q_3]`` (n, 4) of one MPC run of the scenario, in time order."""
    compiled = EventTriggeredMPC(horizon=HORIZON).compile()
    states: list[np.ndarray] = []

    def record(ctl: EventTriggeredMPCLoop, k: int) -> None:
        states.append(np.append(ctl.observer.xbar, ctl.observer.q3))

    run_loop(EventTriggeredMPCLoop(compiled), problem.settings(), problem.windows(), problem.channels[0],
             np.random.default_rng(0), on_step=lambda c, k: record(c, k) if k >= 6 else None)
    return np.array(states)


def time_fishocp(states: np.ndarray, solver: str) -> tuple[float, np.ndarray]:
    """Median step time (s) over ``REPEATS`` passes and the first inputs of the last pass."""
    ctrl = EventTriggeredMPC(horizon=HORIZON).compile(solver)
    medians, u0 = [], np.zeros(len(states))
    for _ in range(REPEATS):
        times = []
        for i, x in enumerate(states):
            t0 = time.perf_counter()
            _, plan = ctrl.solve(x)
            times.append(time.perf_counter() - t0)
            u0[i] = plan.inputs[0]
        medians.append(statistics.median(times))
    return statistics.median(medians), u0


def build_do_mpc(problem: EventTriggeredMPC) -> Any:
    """The same MPC with do-mpc: discrete linear model, ``rho (u + K_a x')^2``, servo bound."""
    import casadi as ca
    import do_mpc

    Aa, Ba = augmented_model()
    Ka = petc_gain(problem.gains)
    model = do_mpc.model.Model("discrete")
    x = model.set_variable("_x", "x", (4, 1))
    u = model.set_variable("_u", "u", (1, 1))
    model.set_rhs("x", ca.DM(Aa) @ x + ca.DM(Ba) @ u)
    model.setup()
    mpc = do_mpc.controller.MPC(model)
    mpc.set_param(n_horizon=problem.horizon, t_step=0.5, n_robust=0, store_full_solution=False,
                  nlpsol_opts={"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0,
                               "ipopt.tol": 1e-8})
    dev = u + ca.DM(Ka[None, :]) @ x
    mpc.set_objective(mterm=ca.DM(0.0) * x[0], lterm=problem.input_weight * dev**2)
    mpc.set_rterm(u=0.0)
    mpc.bounds["lower", "_u", "u"] = -problem.bias_max
    mpc.bounds["upper", "_u", "u"] = problem.bias_max
    mpc.setup()
    return mpc


def time_do_mpc(states: np.ndarray) -> tuple[float, np.ndarray]:
    """Median ``make_step`` time (s) over ``REPEATS`` passes and the first inputs of the last pass."""
    mpc = build_do_mpc(EventTriggeredMPC(horizon=HORIZON))
    mpc.x0 = states[0]
    mpc.set_initial_guess()
    medians, u0 = [], np.zeros(len(states))
    for _ in range(REPEATS):
        times = []
        for i, x in enumerate(states):
            t0 = time.perf_counter()
            u = mpc.make_step(x.reshape(4, 1))
            times.append(time.perf_counter() - t0)
            u0[i] = float(np.asarray(u).ravel()[0])
        medians.append(statistics.median(times))
    return statistics.median(medians), u0


def main() -> None:
    step = load(ROOT / "problems" / "steering_petc_step.toml")
    states = visited_states(step)
    print(f"MPC step, horizon {HORIZON}, {len(states)} visited states, {REPEATS} passes (medians)")
    t_warm, u_warm = time_fishocp(states, "osqp")
    t_cold, u_cold = time_fishocp(states, "qpsolvers")
    print(f"  fishocp OSQP warm start (update + solve): {t_warm * 1e6:9.1f} us")
    print(f"  qpsolvers/OSQP cold (build + solve):      {t_cold * 1e6:9.1f} us   ratio {t_cold / t_warm:6.1f}x"
          f"   max |du0| {np.max(np.abs(u_cold - u_warm)):.1e} rad")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            import do_mpc
        t_do, u_do = time_do_mpc(states)
        print(f"  do-mpc {do_mpc.__version__} (IPOPT, warm):            {t_do * 1e6:9.1f} us   ratio "
              f"{t_do / t_warm:6.1f}x   max |du0| {np.max(np.abs(u_do - u_warm)):.1e} rad")
    except ImportError as exc:
        print(f"  do-mpc not available ({exc}); compared against the cold qpsolvers solve only")

    print(f"\nMonte Carlo: {RUNS} runs of the 25-s PETC scenario (problems/steering_petc_step.toml)")
    t0 = time.perf_counter()
    sol = step.simulate(runs=RUNS)
    wall = time.perf_counter() - t0
    r = sol.results[0]
    print(f"  wall time {wall:.2f} s   {RUNS / wall:.1f} runs/s   "
          f"(mean triggers {r['triggers']:.1f}, mean steady MSE {r['mse_total']:.4f} rad^2)")


if __name__ == "__main__":
    main()
