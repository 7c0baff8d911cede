"""Generated C controllers: code size, RAM, and the C step time against the Python step.

For each controller the library is generated (float64 and float32) and compiled with
``-O2 -std=c99 -Wall -Wextra -Werror``; reported are the bytes of its ``.o`` files (and
``text``/``data``/``bss`` from ``size``), the state struct's ``sizeof``, and the median
time of one ``step`` in a small C harness (1000 batches of 100 calls, median batch / 100;
the MPC: 1e4 single timed solves on 1000 recorded parameter vectors) against the median
Python step.  Run: ``python benchmarks/bench_codegen.py`` (writes a Markdown table).
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from fishocp.control import OSFC, PETC, PID
from fishocp.control.mpc import EventTriggeredMPC
from fishocp.io.codegen import export_c
from fishocp.io.codegen.build import STRICT_FLAGS, compile_objects, find_c_compiler
from fishocp.models.bcd import BCD

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "%(header)s"
%(decls)s
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
static int cmp(const void *a, const void *b) { double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y); }
static double times[%(batches)d];
volatile double sink;
int main(void) {
    int b, i;
    %(setup)s
    for (b = 0; b < %(batches)d; ++b) {
        double t0 = now();
        for (i = 0; i < %(per)d; ++i) { %(call)s }
        times[b] = (now() - t0) / %(per)d;
    }
    qsort(times, %(batches)d, sizeof(double), cmp);
    printf("%%.6e %%d\n", times[%(batches)d / 2], (int)(%(sizeof)s));
    return 0;
}
"""


def _size(objs: list[Path]) -> tuple[int, int, int, int]:
    total = sum(o.stat().st_size for o in objs)
    text = data = bss = 0
    if shutil.which("size"):
        out = subprocess.run(["size", *map(str, objs)], capture_output=True, text=True).stdout.splitlines()[1:]
        for line in out:
            t, d, b = (int(v) for v in line.split()[:3])
            text, data, bss = text + t, data + d, bss + b
    return total, text, data, bss


def _median_py(fn, n: int = 20000) -> float:
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts))


def _c_time(lib, tmp: Path, decls: str, setup: str, call: str, sizeof: str, batches: int, per: int) -> tuple[float, int]:
    cc = find_c_compiler()
    src = tmp / "harness.c"
    header = lib.headers[-1].name if lib.kind != "petc" else None
    src.write_text(HARNESS % {"header": header or f"{lib.prefix}_robot.h", "decls": decls, "setup": setup,
                               "call": call, "sizeof": sizeof, "batches": batches, "per": per})
    exe = tmp / "harness"
    incs = [f"-I{d}" for d in lib.include_dirs]
    cmd = [cc, *STRICT_FLAGS, "-O2", *incs, *map(str, lib.sources), str(src), "-o", str(exe), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()
    return float(out[0]), int(out[1])


def _solve(ctrl, p) -> None:
    ctrl.solve(p[:4], float(p[4]))


def _closed_loop_params(problem, rng) -> list:
    """1000 parameter vectors ``[x0', u_prev]`` of a closed loop on Eq. 4.6 (heading jumps every 50 samples)."""
    from fishocp.control.mpc.problem import augmented_model

    Aa, Ba = augmented_model(problem.model)
    ctrl = problem.compile()
    x, u_prev, out = np.zeros(4), 0.0, []
    for k in range(1000):
        if k % 50 == 0:
            x[:3] += rng.normal(size=3)
        out.append(np.r_[x, u_prev])
        _, plan = ctrl.solve(x, u_prev)
        u_prev = float(plan.inputs[0])
        x = Aa @ x + Ba[:, 0] * u_prev + np.r_[rng.normal(size=3) * 0.05, 0.0]
    return out


def main() -> None:
    if find_c_compiler() is None:
        sys.exit("no C compiler")
    rows = []
    rng = np.random.default_rng(0)
    tmp = Path(tempfile.mkdtemp(prefix="fishocp-bench-codegen-"))
    mpc = EventTriggeredMPC()
    ctrl = mpc.compile()
    X = [np.r_[0.8 * rng.normal(size=4) * np.array([8.0, 16.0, 8.0, 1.0]), 0.0] for _ in range(1000)]
    rate_mpc = EventTriggeredMPC(rate_max=0.2)
    rate_ctrl = rate_mpc.compile()
    XR = _closed_loop_params(rate_mpc, rng)
    for prec in ("float64", "float32"):
        R = "double" if prec == "float64" else "float"
        cases = []
        osfc = OSFC()
        cases.append(("OSFC (Eq. 4.21)", osfc, {}, "osfc_state s; osfc_real y[1] = {0.1}, r[1] = {0}, u[1];",
                      "osfc_init(&s);", "osfc_step(&s, y, r, u); y[0] = 0.999 * y[0] + 1e-3 * u[0];",
                      "sizeof(osfc_state)",
                      lambda: (osfc.remote_packet(0, 0.1), osfc.advance(0.0, 0.0, 0.1))))
        pid = PID()
        cases.append(("PID (Sec. 4.2.4)", pid, {}, "pid_state s; pid_real y = 0.1;", "pid_init(&s);",
                      "y = 0.999 * y + 1e-3 * pid_step(&s, y);", "sizeof(pid_state)",
                      lambda: (pid.remote_packet(0, 0.1), pid.advance(0.0, 0.0, 0.1))))
        petc = PETC()
        petc.reset(0, 0.1)
        cases.append(("PETC robot (Eq. 4.15-4.18)", petc, {}, "petc_robot_state s; volatile petc_real u;",
                      "petc_robot_init(&s); petc_robot_reset_straight(&s, 0, 0.1);",
                      "u = petc_robot_step(&s); if (s.k % 200 == 0) { petc_robot_reset_straight(&s, s.k, 0.1); }",
                      "sizeof(petc_robot_state)",
                      lambda: (petc.robot.advance(min(max(petc.robot.control(), -0.5), 0.5)))))
        cases.append(("PETC remote (Eq. 4.14, 4.17, 4.19)", petc, {"remote": True},
                      '#include "petc_remote.h"\npetc_remote_state s; petc_packet pkt; petc_real y = 0.1;',
                      "petc_remote_init(&s); petc_remote_reset(&s, 0, 0.1);",
                      "if (petc_remote_packet(&s, s.mirror.k, y, &pkt)) { petc_remote_deliver(&s, &pkt, s.mirror.k); } "
                      "petc_remote_advance(&s, y); y = 0.999 * y;",
                      "sizeof(petc_remote_state)",
                      lambda: (petc.remote_packet(petc.mirror.k, 0.1), petc.mirror.advance(0.0),
                               petc.observer.update(0.0, 0.1))))
        params = ",".join(f"{{{','.join(repr(float(v)) for v in x)}}}" for x in X)
        cases.append(("event-triggered MPC, N = 20 (OSQP)", ctrl, {"mpc": True},
                      f"static const mpc_real P_[1000][5] = {{{params}}}; mpc_real out[20]; int it; int j = 0;",
                      "mpc_init();", "mpc_solve(P_[j], out, &it); j = (j + 1) % 1000;", "0",
                      None))
        params = ",".join(f"{{{','.join(repr(float(v)) for v in x)}}}" for x in XR)
        cases.append(("MPC with rate_max = 0.2, N = 20 (OSQP)", rate_ctrl, {"mpc": True, "params": XR},
                      f"static const mpc_real P_[1000][5] = {{{params}}}; mpc_real out[20]; int it; int j = 0;",
                      "mpc_init();", "mpc_solve(P_[j], out, &it); j = (j + 1) % 1000;", "0",
                      None))
        bcd = BCD()
        x0 = bcd.equilibrium(5.0)[0]
        import casadi as ca

        from fishocp.models.base import rk4_step
        xs, us, hs = ca.SX.sym("x", 3), ca.SX.sym("u", 1), ca.SX.sym("h")
        F = ca.Function("F", [xs, us, hs], [rk4_step(bcd.f, xs, us, hs, 1)])
        xv = np.asarray(x0, float).ravel()
        cases.append(("BCD model, RK4 step (Eq. 5.11-5.16)", bcd, {},
                      f"{R} x[3] = {{{', '.join(repr(float(v)) for v in xv)}}}, u[1] = {{0}}, xn[3];",
                      "", "bcd_rk4(x, u, 0.1, xn); sink = xn[0];", "0",
                      lambda: F(xv, 0.0, 0.1)))
        for name, obj, flags, decls, setup, call, sizeof, py in cases:
            d = tmp / f"{prec}_{len(rows)}"
            prefix = "bcd" if isinstance(obj, BCD) else None
            lib = export_c(obj, d / "lib", precision=prec, prefix=prefix)
            objs = compile_objects(lib, d / "obj")
            if lib.kind == "petc":   # count only the side that is measured
                keep = "remote" if flags.get("remote") else "robot"
                objs = [o for o in objs if keep in o.name]
            total, text, data, bss = _size(objs)
            mpc_case = flags.get("mpc", False)
            batches, per = (10000, 1) if mpc_case else (1000, 100)
            t_c, nbytes = _c_time(lib, d, decls, setup, call, sizeof, batches, per)
            if mpc_case:
                it = iter((flags.get("params") or X) * 20)
                t_py = _median_py(lambda: _solve(obj, next(it)), n=10000)
            else:
                t_py = _median_py(py)
            rows.append((name, prec, total, text, data, bss, nbytes, t_c, t_py))
    print("| controller | precision | .o bytes | text | data | bss | state struct B | C step | Python step | ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, prec, total, text, data, bss, nbytes, t_c, t_py in rows:
        print(f"| {name} | {prec} | {total} | {text} | {data} | {bss} | {nbytes or '-'} | {t_c * 1e9:.0f} ns | "
              f"{t_py * 1e6:.1f} µs | {t_py / t_c:.0f}× |")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
