"""Re-planning a dive from the BCD's moving state when the target changes mid-dive (Sec. 5.2.3-5.2.4)
==================================================================================================

The BCD tracks the fastest jerk-limited plan within the input bound from 5 m to 6 m (PDA
controller, 1 mm depth noise).  After 15 s, while it is sinking, the target changes to 5.5 m:
the plan is re-planned from the estimated depth, velocity and acceleration -- a
``MinTimeJerk`` with a moving start (Eq. 5.25-5.27 at the current depth), solved in closed
form -- and the device tracks the new plan.  The measured state is noisy and may exceed the
plan's velocity bound (the closed form then brakes back first); the re-plan from the old
plan's own moving state is also solved by IPOPT, and the measured one compared with ruckig
when ruckig is installed.

Run: ``python examples/10_replan_mid_dive.py`` (prints only); ``--plot`` shows the figure,
``--png PATH`` saves it.
"""
from __future__ import annotations

import argparse

import numpy as np

import fishocp
from fishocp.applications.bcd.replan import acceleration_of, replanned_problem


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plot", action="store_true", help="show the figure")
    ap.add_argument("--png", help="save the figure to this file")
    args = ap.parse_args()

    common = dict(plans=("safe_virtual",), controllers=("pda",), seed=1, settle_time=10.0)
    straight = fishocp.BCDTracking(5.0, 6.0, **common).simulate()
    scenario = fishocp.BCDTracking(5.0, 6.0, retarget_time=15.0, retarget_depth=5.5, **common)
    replanned = scenario.simulate()
    for name, sol in (("5 m -> 6 m", straight), ("5 m -> 6 m, 5.5 m from 15 s", replanned)):
        (row,) = sol.results
        again = f", re-plan {row['replan_time']:.1f} s" if "replan_time" in row else ""
        print(f"{name:28s}: {sol.status}, plan {row['plan_time']:.1f} s{again}, "
              f"rmse {row['tracking_rmse'] * 1e3:.2f} mm, final error {row['final_error'] * 1e3:.2f} mm, "
              f"peak |u| {row['peak_input_ratio']:.2f} u_max")

    # the re-planning problem itself, from the state the run measured at 30 s
    run = replanned.traces["runs"]["safe_virtual/pda"]
    k = int(round(scenario.retarget_time / scenario.dt))
    est, x = run["estimate"][k], run["x"][k]
    acc = float(acceleration_of(scenario.planning_problem.model)(np.array([est[0], est[1], x[2]])))
    planning = scenario.planning_problem
    safe = planning.safe_virtual()
    problem = replanned_problem(planning, safe, est, acc, scenario.retarget_depth)
    closed = problem.solve()
    print(f"re-plan from depth {est[0]:.4f} m, velocity {est[1] * 1e3:.3f} mm/s, acceleration {acc * 1e6:.3f} um/s^2: "
          f"closed form {closed.final_time:.6f} s ({closed.structure}, {closed.status})")
    if problem.needs_brake:  # noise and tracking error: faster than the plan's bound, so the closed form brakes first
        print("  (the measured velocity exceeds the plan's bound: the closed form brakes back first; IPOPT cannot "
              "start outside its box)")
    # analytic against numerical from a moving state inside the bounds: the old plan's own state at 15 s
    ref = straight.traces["runs"]["safe_virtual/pda"]["reference"]
    on_plan = replanned_problem(planning, safe, np.array([ref.position[k], ref.velocity[k]]),
                                float(ref.acceleration[k]), scenario.retarget_depth)
    a_sol, n_sol = on_plan.solve(), on_plan.solve("ipopt")
    print(f"re-plan from the plan's state (velocity {ref.velocity[k] * 1e3:.3f} mm/s): closed form "
          f"{a_sol.final_time:.6f} s ({a_sol.structure}, {a_sol.status}), IPOPT {n_sol.final_time:.6f} s "
          f"({n_sol.status}, relative difference {abs(n_sol.final_time / a_sol.final_time - 1):.1e})")
    try:
        import ruckig
    except ImportError:
        ruckig = None
    if ruckig is not None:
        inp = ruckig.InputParameter(1)
        inp.current_position, inp.current_velocity, inp.current_acceleration = [est[0]], [est[1]], [acc]
        inp.target_position, inp.max_jerk = [problem.target], [problem.jerk_max]
        inp.max_velocity, inp.max_acceleration = [problem.velocity_max], [1e3]
        traj = ruckig.Trajectory(1)
        ruckig.Ruckig(1).calculate(inp, traj)
        print(f"ruckig: {traj.duration:.6f} s (relative difference {abs(traj.duration / closed.final_time - 1):.1e})")

    if args.plot or args.png:
        import matplotlib

        if not args.plot:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 6), layout="constrained")
        for label, sol in (("no change", straight), ("target 5.5 m at 15 s", replanned)):
            r = sol.traces["runs"]["safe_virtual/pda"]
            ax[0].plot(r["t"], r["x"][:, 0], label=f"depth, {label}")
            ax[1].plot(r["t"], r["x"][:, 1] * 1e3, label=label)
            ref_t = np.arange(len(r["reference"].position)) * scenario.dt
            ax[0].plot(ref_t, r["reference"].position, "--", color="gray", linewidth=1)
        ax[0].axvline(scenario.retarget_time, color="red", linewidth=1)
        ax[1].axvline(scenario.retarget_time, color="red", linewidth=1)
        ax[0].invert_yaxis()
        ax[0].set_ylabel("depth [m]")
        ax[1].set_ylabel("velocity [mm/s]")
        ax[1].set_xlabel("time [s]")
        ax[0].legend(fontsize="small")
        if args.png:
            fig.savefig(args.png, dpi=120)
            print(f"saved {args.png}")
        if args.plot:
            plt.show()


if __name__ == "__main__":
    main()
