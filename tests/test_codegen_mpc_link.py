"""Two generated MPCs in one program: OSQP's names are private to each library.

``osqp.OSQP.codegen(prefix=...)`` prefixes only the workspace; the generator renames OSQP's
own external names (``osqp_solve``, ``csc_Axpy``, ``QDLDL_factor``, ...) to
``<prefix>_osqp_...`` so that libraries of different prefixes -- here also of different
precisions, where a shared copy of OSQP could not serve both -- link into one executable.
The program runs both closed loops interleaved (each solve alternates between the two
static workspaces) and both must give their Python plans.
"""
from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest
from codegen_support import need_compiler

from fishocp.control.linear_mpc import LinearMPC
from fishocp.control.mpc import EventTriggeredMPC
from fishocp.control.mpc.problem import augmented_model
from fishocp.io.codegen import export_c
from fishocp.io.codegen.build import build_program, compile_objects

STEPS = 300
RESTART = 50          # a start-up (no previous input, solve_free) every 50 samples
_DI = {"A": [[1.0, 0.1], [0.0, 1.0]], "B": [[0.005], [0.1]], "C": [[1.0, 0.0]], "dt": 0.1}  # double integrator


def _driver(prefixes):
    """A program reading ``which free p...`` lines and printing ``status iterations out...``."""
    lines = ["#include <stdio.h>", *[f'#include "{p}.h"' for p in prefixes], "", "int main(void)", "{",
             "    int which, free_rate, st, it, i;", "    double v;"]
    for p in prefixes:
        P = p.upper()
        lines.append(f"    {p}_real p_{p}[{P}_N_PARAMS], o_{p}[{P}_N_OUTPUTS];")
    lines += [f"    {p}_init();" for p in prefixes]
    lines += ["    while (scanf(\"%d %d\", &which, &free_rate) == 2) {"]
    for k, p in enumerate(prefixes):
        P = p.upper()
        lines += [f"        if (which == {k}) {{",
                  f"            for (i = 0; i < {P}_N_PARAMS; ++i) {{ if (scanf(\"%lf\", &v) != 1) {{ return 2; }} "
                  f"p_{p}[i] = ({p}_real)v; }}",
                  f"            st = free_rate ? {p}_solve_free(p_{p}, o_{p}, &it) : {p}_solve(p_{p}, o_{p}, &it);",
                  "            printf(\"%d %d\", st, it);",
                  f"            for (i = 0; i < {P}_N_OUTPUTS; ++i) {{ printf(\" %.17g\", (double)o_{p}[i]); }}",
                  "            printf(\"\\n\");", "        }"]
    lines += ["    }", "    return 0;", "}", ""]
    return "\n".join(lines)


def _steering_loop(rng):
    """Python closed loop of the rate-bounded event-triggered MPC (Eq. 4.6): requests and plans."""
    prob = EventTriggeredMPC(rate_max=0.2)
    ctrl = prob.compile()
    Aa, Ba = augmented_model(prob.model)
    x, u_prev, out = np.zeros(4), 0.0, []
    for k in range(STEPS):
        free = k % RESTART == 0
        if free:
            x[:3] += rng.normal(size=3)
        status, plan = ctrl.solve(x, None if free else u_prev)
        assert status.has_solution
        out.append((free, np.r_[x, 0.0 if free else u_prev], plan.inputs.copy()))
        u_prev = float(plan.inputs[0])
        x = Aa @ x + Ba[:, 0] * u_prev + np.r_[rng.normal(size=3) * 0.05, 0.0]
    return prob, out


def _tracking_loop(rng):
    """Python closed loop of a LinearMPC on a double integrator with reference steps."""
    def make():
        return LinearMPC(_DI, 15, Q=np.diag([10.0, 1.0]), R=0.1, u_bounds=1.0, du_bounds=0.2, eps=1e-5)

    mpc = make()
    A, B = np.array(_DI["A"]), np.array(_DI["B"])
    x, u_prev, out = np.zeros(2), 0.0, []
    for k in range(STEPS):
        free = k % RESTART == 0
        if free:
            r = np.array([rng.uniform(-2.0, 2.0), 0.0])
        step = mpc.step(x, r, u_prev=None if free else np.array([u_prev]))
        assert step.status.has_solution
        out.append((free, np.r_[x, 0.0 if free else u_prev, r, 0.0], step.plan.inputs.ravel().copy()))
        u_prev = float(step.plan.inputs[0, 0])
        x = A @ x + B[:, 0] * u_prev
    return make(), out


def test_two_mpcs_link_into_one_program_and_give_their_python_plans(tmp_path):
    cc = need_compiler()
    rng = np.random.default_rng(7)
    steer, steer_runs = _steering_loop(rng)
    track, track_runs = _tracking_loop(rng)
    libs = [export_c(steer, tmp_path / "steer", prefix="steer", precision="float32"),
            export_c(track, tmp_path / "track", prefix="track", precision="float64")]
    main = tmp_path / "main.c"
    main.write_text(_driver(["steer", "track"]))
    exe = build_program(libs, [main], tmp_path / "two_mpcs", cc=cc)
    script = []
    for (f0, p0, _), (f1, p1, _) in zip(steer_runs, track_runs, strict=True):   # alternate the two workspaces
        script.append(f"0 {int(f0)} " + " ".join(repr(float(v)) for v in p0))
        script.append(f"1 {int(f1)} " + " ".join(repr(float(v)) for v in p1))
    proc = subprocess.run([str(exe)], input="\n".join(script) + "\n", capture_output=True, text=True, check=True)
    rows = [np.array(line.split(), float) for line in proc.stdout.splitlines()]
    assert len(rows) == 2 * STEPS
    d_steer = [np.abs(r[2:] - plan).max() for r, (_, _, plan) in zip(rows[0::2], steer_runs, strict=True)]
    d_track = [np.abs(r[2:] - plan).max() for r, (_, _, plan) in zip(rows[1::2], track_runs, strict=True)]
    assert all(r[0] == 1 for r in rows)                                      # every solve OSQP_SOLVED
    print(f"one program: steering float32 |C - Python| <= {max(d_steer) / steer.eps:.3g} eps; tracking float64 "
          f"<= {max(d_track):.3g} (median {np.median(d_track):.3g})")
    assert max(d_steer) <= 50 * steer.eps                # the tolerances of tests/test_codegen_mpc_models.py
    assert max(d_track) <= 50 * track.eps and np.median(d_track) <= 1e-8


def test_every_global_name_of_an_mpc_library_has_its_prefix(tmp_path):
    """The compiled objects define no global symbol outside ``<prefix>_`` (what would collide between libraries)."""
    cc = need_compiler()
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("no nm on PATH")
    lib = export_c(EventTriggeredMPC(rate_max=0.2), tmp_path / "src", prefix="heading")
    objs = compile_objects(lib, tmp_path / "obj", cc=cc)
    out = subprocess.run([nm, "-g", "--defined-only", *map(str, objs)], capture_output=True, text=True, check=True)
    names = [ln.split()[-1] for ln in out.stdout.splitlines() if len(ln.split()) == 3]
    assert len(names) > 100                               # OSQP's solver and workspace are there
    assert [n for n in names if not n.startswith("heading_")] == []
    assert {"heading_solve", "heading_solve_free", "heading_osqp_osqp_solve", "heading_solver"} <= set(names)
