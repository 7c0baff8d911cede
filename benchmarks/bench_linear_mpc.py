"""``fishocp.LinearMPC.step`` on the steering model (Eq. 4.1), horizon 20, against a hand-written OSQP loop and do-mpc.

Run from the repository root (do-mpc: ``pip install -e ".[peers]"``)::

    python benchmarks/bench_linear_mpc.py --repeats 5

The MPC: ``Q = I``, ``R = 1``, terminal cost the discrete Riccati solution, ``|u| <= 0.5`` rad,
sparse QP (``w = [u_0..u_19, x_1..x_20]``).  The states are those a closed loop visits from
three initial states (the input bound is active in the first steps), in order, so that
each tool's warm start sees what it sees in a loop.

* fishocp: ``mpc.step(x)`` -- bound update, warm-started OSQP solve, decoding of the plan
  and the cost, the frozen step result;
* hand-written: the same QP assembled here with scipy.sparse and solved by ``osqp``
  directly, per step ``update(l=, u=)`` + ``solve()`` only (same OSQP settings: eps 1e-6,
  warm start, no polishing, 4000 iterations);
* do-mpc: the same MPC as a discrete linear do-mpc model (``lterm = x'Qx + u'Ru``, ``mterm =
  x'Px``, the input bound), ``make_step`` (IPOPT, do-mpc's own warm start).

Each tool runs the whole sequence ``--repeats`` times; a repetition's figure is the median
over its steps, the printed figure the median of the repetitions.  The first inputs are
compared so that the tools solve the same problem.  Timings are printed, never asserted.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import scipy.linalg
import scipy.sparse as sp

try:
    import fishocp
except ImportError:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    import fishocp

N, UMAX = 20, 0.5


def model() -> tuple[np.ndarray, np.ndarray]:
    sys_ = fishocp.models.steering.steering_model()
    return np.asarray(sys_.A), np.asarray(sys_.B)


def visited_states() -> np.ndarray:
    A, B = model()
    mpc = fishocp.LinearMPC(fishocp.models.steering.steering_model(), horizon=N, Q=np.eye(3), R=1.0, u_bounds=UMAX)
    states = []
    for x0 in ([0.5, 0.2, 0.1], [-0.4, -0.1, 0.05], [0.1, 0.0, -0.05]):
        x = np.array(x0)
        for _ in range(40):
            states.append(x.copy())
            x = A @ x + B[:, 0] * mpc.step(x).u[0]
    return np.array(states)


def hand_written() -> tuple[object, np.ndarray]:
    """The sparse QP by hand: ``min 1/2 w'Hw  s.t.  [dynamics; bounds]``, and its x0-dependent rows."""
    import osqp

    A, B = model()
    Q, R = np.eye(3), np.eye(1)
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    H = sp.block_diag([sp.kron(sp.eye(N), R)] + [sp.csc_matrix(Q)] * (N - 1) + [sp.csc_matrix(P)], format="csc") * 2
    Aeq = sp.hstack([sp.kron(sp.eye(N), -B), sp.eye(3 * N) - sp.kron(sp.eye(N, k=-1), A)])
    Abox = sp.hstack([sp.eye(N), sp.csc_matrix((N, 3 * N))])
    Acon = sp.vstack([Aeq, Abox], format="csc")
    l0 = np.concatenate([np.zeros(3 * N), -UMAX * np.ones(N)])
    u0 = np.concatenate([np.zeros(3 * N), UMAX * np.ones(N)])
    solver = osqp.OSQP()
    solver.setup(sp.triu(H, format="csc"), np.zeros(H.shape[0]), Acon, l0, u0, verbose=False, polishing=False,
                 warm_starting=True, max_iter=4000, eps_abs=1e-6, eps_rel=1e-6)
    return solver, (l0, u0, A)


def run_hand(states: np.ndarray, repeats: int) -> tuple[float, np.ndarray]:
    solver, (l0, u0, A) = hand_written()
    med, first = [], np.zeros(len(states))
    for _ in range(repeats):
        times = []
        for i, x in enumerate(states):
            t0 = time.perf_counter()
            ax = A @ x
            lo, hi = l0.copy(), u0.copy()
            lo[:3], hi[:3] = ax, ax
            solver.update(l=lo, u=hi)
            res = solver.solve()
            times.append(time.perf_counter() - t0)
            first[i] = res.x[0]
        med.append(statistics.median(times))
    return statistics.median(med), first


def run_fishocp(states: np.ndarray, repeats: int) -> tuple[float, np.ndarray]:
    mpc = fishocp.LinearMPC(fishocp.models.steering.steering_model(), horizon=N, Q=np.eye(3), R=1.0, u_bounds=UMAX)
    med, first = [], np.zeros(len(states))
    for _ in range(repeats):
        times = []
        for i, x in enumerate(states):
            t0 = time.perf_counter()
            s = mpc.step(x)
            times.append(time.perf_counter() - t0)
            first[i] = s.u[0]
        med.append(statistics.median(times))
    return statistics.median(med), first


def run_do_mpc(states: np.ndarray, repeats: int) -> tuple[float, np.ndarray]:
    import casadi as ca
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import do_mpc

    A, B = model()
    P = scipy.linalg.solve_discrete_are(A, B, np.eye(3), np.eye(1))
    m = do_mpc.model.Model("discrete")
    x = m.set_variable("_x", "x", (3, 1))
    u = m.set_variable("_u", "u", (1, 1))
    m.set_rhs("x", ca.DM(A) @ x + ca.DM(B) @ u)
    m.setup()
    mpc = do_mpc.controller.MPC(m)
    mpc.set_param(n_horizon=N, t_step=0.5, n_robust=0, store_full_solution=False,
                  nlpsol_opts={"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0, "ipopt.tol": 1e-8})
    mpc.set_objective(lterm=ca.sumsqr(x) + u**2, mterm=ca.bilin(ca.DM(P), x, x))
    mpc.set_rterm(u=0.0)
    mpc.bounds["lower", "_u", "u"] = -UMAX
    mpc.bounds["upper", "_u", "u"] = UMAX
    mpc.setup()
    mpc.x0 = states[0]
    mpc.set_initial_guess()
    med, first = [], np.zeros(len(states))
    for _ in range(repeats):
        times = []
        for i, xk in enumerate(states):
            t0 = time.perf_counter()
            uk = mpc.make_step(xk.reshape(3, 1))
            times.append(time.perf_counter() - t0)
            first[i] = float(np.asarray(uk).ravel()[0])
        med.append(statistics.median(times))
    return statistics.median(med), first


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    states = visited_states()
    print(f"LinearMPC.step, steering model Eq. 4.1, horizon {N}, |u| <= {UMAX} rad, {len(states)} visited states, "
          f"{args.repeats} passes (medians)")
    t_f, u_f = run_fishocp(states, args.repeats)
    t_h, u_h = run_hand(states, args.repeats)
    print(f"  fishocp LinearMPC.step:             {t_f * 1e6:9.1f} us")
    print(f"  hand-written OSQP update + solve:   {t_h * 1e6:9.1f} us   fishocp / hand-written {t_f / t_h:5.2f}"
          f"   max |du0| {np.max(np.abs(u_f - u_h)):.1e} rad")
    try:
        t_d, u_d = run_do_mpc(states, args.repeats)
        print(f"  do-mpc make_step (IPOPT, warm):     {t_d * 1e6:9.1f} us   do-mpc / fishocp {t_d / t_f:7.1f}"
              f"   max |du0| {np.max(np.abs(u_d - u_f)):.1e} rad")
    except ImportError as exc:
        print(f"  do-mpc not available ({exc})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
