"""Generated C of the OSFC, PID/AHC and both PETC sides, compiled and run against the Python controllers.

Each library is compiled once per precision (module fixtures) with ``-std=c99 -Wall
-Wextra -Werror`` and driven through ctypes for >= 1000 random samples.  Errors are
norm-wise relative over the run (``max |c - py| / max |py|``); for quantities formed
by cancellation (``u = -K z + H q`` of states much larger than ``u``) the scale is that
of the summands, which is what the rounding of the real type bounds.
"""
from __future__ import annotations

import ctypes

import numpy as np
import pytest
from codegen_support import RTOL, arr, compile_library, real, scaled_error

from fishocp.control import AHC, OSFC, PETC, PID
from fishocp.io.problem_files import read_problem_file

PRECISIONS = ("float64", "float32")
STEPS = 1500


# float32 observer/predictor states: the generated float32 code runs them in the orthogonal
# Schur basis of A (fishocp.io.codegen.coordinates); in the original coordinates of Eq. 4.1,
# a companion-like realization, rounding its first row to float32 alone moved the observer
# state by 5.3e-5 of its size.  States are read back with the generated *_get_state.


def _get_state(so, name, R, n, st):
    out = (R * n)()
    getattr(so, name)(ctypes.byref(st), out)
    return out[:]


# ------------------------------------------------------------------ OSFC from a gain solution (Eq. 4.2-4.7)
@pytest.fixture(scope="module", params=["gains_osfc_seed.toml", "gains_petc_seed.toml"])
def gain_solution(request, root):
    spec = read_problem_file(root / "problems" / request.param)
    return spec.problem.solve(spec.solver, **spec.options).raise_for_status()


@pytest.fixture(scope="module")
def osfc_libs(gain_solution, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("osfc")
    return {p: compile_library(gain_solution, tmp, p) for p in PRECISIONS}


def _osfc_struct(R, n, p, m):
    class State(ctypes.Structure):
        _fields_ = [("x_hat", R * n), ("q", R * p), ("u", R * m)]
    return State


@pytest.mark.parametrize("precision", PRECISIONS)
def test_osfc_matches_the_closed_loop_of_the_gain_solution(gain_solution, osfc_libs, precision):
    """C controller + Python plant reproduce ``GainSolution.closed_loop()`` on a random reference."""
    lib, so = osfc_libs[precision]
    prefix = lib.prefix
    R = real(precision)
    A, B, C, D = gain_solution.model.matrices()
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    cl = gain_solution.closed_loop()
    Acl, Bcl, Ccl, Dcl = (np.asarray(M) for M in (cl.A, cl.B, cl.C, cl.D))
    rng = np.random.default_rng(3)
    x = rng.normal(size=n)
    s = np.zeros(Acl.shape[0])
    s[:n] = x
    st = _osfc_struct(R, n, p, m)()
    getattr(so, f"{prefix}_init")(ctypes.byref(st))
    cu, pu, cx, px, scale = [], [], [], [], 0.0
    for _ in range(STEPS):
        r = rng.normal(size=p) * 0.5
        u = (R * m)()
        x = s[:n]  # the plant state of the reference loop: the comparison is of the controller alone
        getattr(so, f"{prefix}_output")(ctypes.byref(st), arr(R, r), u)
        u_c = np.array(u[:])
        y = C @ x + D @ u_c
        getattr(so, f"{prefix}_update")(ctypes.byref(st), u, arr(R, y), arr(R, r))
        x = A @ x + B @ u_c
        out = Ccl @ s + Dcl @ r
        cu.append(u_c)
        pu.append(out[p:])
        s = Acl @ s + Bcl @ r
        cx.append(_get_state(so, f"{prefix}_get_state", R, n, st))
        px.append(s[n:2 * n])
        terms = np.abs(gain_solution.gain) @ np.abs(s[n:2 * n])
        if gain_solution.H is not None:
            terms = terms + np.abs(gain_solution.H) @ np.abs(s[2 * n:])
        if gain_solution.Kd is not None:
            terms = terms + np.abs(gain_solution.Kd) @ np.abs(r)
        scale = max(scale, float(terms.max()))
    assert scaled_error(cu, pu, scale) <= RTOL[precision]
    assert scaled_error(cx, px) <= RTOL[precision]


# (precision, state coordinates): the defaults, and float64 in the Schur basis (the transform's own check)
HELD = (("float64", "auto"), ("float32", "auto"), ("float64", "schur"))


@pytest.fixture(scope="module")
def osfc_held_libs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("osfc_held")
    return {(p, t): compile_library(OSFC(), tmp / t, p, transform=t) for p, t in HELD}


@pytest.mark.parametrize(("precision", "transform"), HELD)
def test_osfc_remote_side_matches_fishocp_osfc_over_a_lossy_channel(osfc_held_libs, precision, transform):
    """Eq. 4.21: the remote computes the bias every slot; the robot holds the last one that arrived."""
    lib, so = osfc_held_libs[precision, transform]
    R = real(precision)
    py = OSFC()
    st = _osfc_struct(R, 3, 1, 1)()
    so.osfc_init(ctypes.byref(st))
    rng = np.random.default_rng(5)
    y, held_c = 0.0, 0.0
    cu, pu, cx, px, scale = [], [], [], [], 0.0
    for k in range(STEPS):
        if k % 250 == 0:
            y0 = float(rng.normal())
            py.reset(k, y0)
            so.osfc_reset_straight(ctypes.byref(st), R(y0))
        y = 0.95 * y + 0.1 * float(rng.normal())
        packet = py.remote_packet(k, y)
        u = (R * 1)()
        so.osfc_output(ctypes.byref(st), arr(R, [0.0]), u)
        if rng.random() < 0.6:
            py.deliver(packet, k)
            held_c = u[0]
        up = min(max(py.mirror_input(), -0.5), 0.5)
        py.advance(up, up, y)
        # the observer is fed the input the Python loop applied, so that the states compare the
        # arithmetic of the two implementations, not two diverging loops (C's own held input is u)
        assert abs(min(max(held_c, -0.5), 0.5) - up) <= 1e-3
        so.osfc_update(ctypes.byref(st), arr(R, [up]), arr(R, [y]), arr(R, [0.0]))
        K = np.abs(np.asarray(py.gains.K))
        scale = max(scale, float(K @ np.abs(py.observer.xbar)) + abs(py.gains.H * py.observer.q3))
        cu.append(min(max(u[0], -0.5), 0.5))
        pu.append(min(max(packet.u, -0.5), 0.5))
        cx.append(_get_state(so, "osfc_get_state", R, 3, st))
        px.append(py.observer.xbar.copy())
    assert lib.info["transform"] == ("schur" if precision == "float32" or transform == "schur" else "original")
    assert scaled_error(cx, px) <= RTOL[precision]
    assert scaled_error(cu, pu, scale) <= RTOL[precision]


# ------------------------------------------------------------------ PID / AHC (Sec. 4.2.4, Eq. 6.18)
class _PIDState(ctypes.Structure):
    pass


def _pid_struct(R):
    class State(ctypes.Structure):
        _fields_ = [("integral", R), ("previous", R), ("has_previous", ctypes.c_int)]
    return State


@pytest.fixture(scope="module")
def pid_libs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("pid")
    out = {}
    for p in PRECISIONS:
        out[p, "free"] = compile_library(PID(), tmp / "free", p, prefix="pidfree", u_max=None)
        out[p, "clip"] = compile_library(PID(), tmp / "clip", p, prefix="pidclip", anti_windup="none")
        out[p, "clamp"] = compile_library(PID(), tmp / "clamp", p, prefix="pidaw")
        out[p, "ahc"] = compile_library(AHC(), tmp / "ahc", p, prefix="ahc", anti_windup="none")
    return out


def _reference_clamp(kp, ki, kd, sign, umax, ys):
    integral, prev, out = 0.0, None, []
    for y in ys:
        e = sign * y
        de = 0.0 if prev is None else e - prev
        v = kp * e + ki * (integral + e) + kd * de
        u = min(max(v, -umax), umax)
        if not (u != v and ki * e * (v - u) > 0):
            integral += e
        prev = e
        out.append(u)
    return out


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("variant", ["free", "clip", "clamp", "ahc"])
def test_pid_matches_python(pid_libs, precision, variant):
    """Unbounded: the Python PID; bounded without anti-windup: its clipped output; clamp: conditional integration."""
    lib, so = pid_libs[precision, variant]
    R = real(precision)
    step = getattr(so, f"{lib.prefix}_step")
    step.restype = R
    py = AHC() if variant == "ahc" else PID()
    st = _pid_struct(R)()
    getattr(so, f"{lib.prefix}_init")(ctypes.byref(st))
    rng = np.random.default_rng(11)
    ys = np.cumsum(rng.normal(size=STEPS)) * 0.05
    cu, pu = [], []
    for k, y in enumerate(ys):
        if k % 400 == 0:
            py.reset(k, float(y))
            getattr(so, f"{lib.prefix}_reset")(ctypes.byref(st))
        pu.append(py.remote_packet(k, float(y)).u)
        py.advance(0.0, 0.0, float(y))
        cu.append(step(ctypes.byref(st), R(float(y))))
    pu = np.array(pu)
    if variant in ("clip", "ahc"):
        pu = np.clip(pu, -0.5, 0.5)
    if variant == "clamp":
        pu = np.concatenate([_reference_clamp(py.kp, py.ki, py.kd, py.sign, 0.5, ys[s:s + 400])
                             for s in range(0, STEPS, 400)])
        assert np.any(np.abs(pu) == 0.5)  # the bound is active in this run
    assert scaled_error(cu, pu) <= RTOL[precision]


# ------------------------------------------------------------------ PETC (Eq. 4.14-4.19)
def _petc_structs(R, n=3, hist=64):
    class Packet(ctypes.Structure):
        _fields_ = [("k", ctypes.c_long), ("x_bar", R * n), ("q3", R), ("y", R)]

    class Robot(ctypes.Structure):
        _fields_ = [("z", R * n), ("q", R), ("pending_y", R), ("pending", ctypes.c_int), ("history", R * hist),
                    ("k", ctypes.c_long)]

    class Remote(ctypes.Structure):
        _fields_ = [("x_bar", R * n), ("q3", R), ("mirror", Robot), ("error", R), ("bound", R)]
    return Packet, Robot, Remote


@pytest.fixture(scope="module")
def petc_libs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("petc")
    return {p: compile_library(PETC(), tmp, p) for p in PRECISIONS}


@pytest.mark.parametrize("precision", PRECISIONS)
def test_petc_robot_and_remote_match_python(petc_libs, precision):
    """Trigger decisions, delayed and lost packets, robot inputs, predictor and observer states match PETC."""
    lib, so = petc_libs[precision]
    R = real(precision)
    Packet, Robot, Remote = _petc_structs(R)
    so.petc_robot_step.restype = R
    robot, remote = Robot(), Remote()
    so.petc_robot_init(ctypes.byref(robot))
    so.petc_remote_init(ctypes.byref(remote))
    py = PETC()
    rng = np.random.default_rng(1)
    inbox_py, inbox_c = {}, {}
    y, sent_py, sent_c, arrived = 0.0, 0, 0, 0
    cu, pu, cz, pz, cx, px = [], [], [], [], [], []
    scale_u = 0.0
    for k in range(2 * STEPS):
        if k % 300 == 0:
            y0 = float(rng.normal())
            py.reset(k, y0)
            so.petc_robot_reset_straight(ctypes.byref(robot), ctypes.c_long(k), R(y0))
            so.petc_remote_reset(ctypes.byref(remote), ctypes.c_long(k), R(y0))
            inbox_py.clear()
            inbox_c.clear()
        y = 0.9 * y + 0.1 * float(rng.normal())
        packet = py.remote_packet(k, y)
        cp = Packet()
        fired = so.petc_remote_packet(ctypes.byref(remote), ctypes.c_long(k), R(y), ctypes.byref(cp))
        err, bound = py.event
        decisive = abs(err - bound) > 1e-4 * max(bound, 1e-9)  # float32 may flip a tie
        if precision == "float64" or decisive:
            assert bool(fired) == (packet is not None), k
        sent_py += packet is not None
        sent_c += bool(fired)
        if packet is not None and fired and rng.random() < 0.5:
            delay = int(rng.integers(0, 4))
            inbox_py.setdefault(k + delay, []).append(packet)
            inbox_c.setdefault(k + delay, []).append(cp)
        for p in inbox_py.pop(k, []):
            py.deliver(p, k)
            arrived += 1
        for p in inbox_c.pop(k, []):
            assert so.petc_robot_receive(ctypes.byref(robot), ctypes.byref(p), ctypes.c_long(k)) == 0
            assert so.petc_remote_deliver(ctypes.byref(remote), ctypes.byref(p), ctypes.c_long(k)) == 0
        u = min(max(py.robot_input(), -0.5), 0.5)
        um = min(max(py.mirror_input(), -0.5), 0.5)
        cu.append(so.petc_robot_step(ctypes.byref(robot)))
        so.petc_remote_advance(ctypes.byref(remote), R(y))
        py.advance(u, um, y)
        pu.append(u)
        K = np.abs(np.asarray(py.gains.K))
        scale_u = max(scale_u, float(K @ np.abs(py.robot.z)) + abs(py.gains.H * py.robot.q))
        cz.append([*_get_state(so, "petc_robot_get_state", R, 3, robot), robot.q])
        pz.append([*py.robot.z, py.robot.q])
        cx.append([*_get_state(so, "petc_remote_get_state", R, 3, remote), remote.q3])
        px.append([*py.observer.xbar, py.observer.q3])
    assert arrived > 200 and sent_py > 300
    if precision == "float64":
        assert sent_c == sent_py
    assert scaled_error(cu, pu, scale_u) <= RTOL[precision]
    assert scaled_error(cz, pz) <= RTOL[precision]
    assert scaled_error(cx, px) <= RTOL[precision]


def test_petc_robot_refuses_packets_from_the_future_or_too_old(petc_libs):
    lib, so = petc_libs["float64"]
    R = real("float64")
    Packet, Robot, _ = _petc_structs(R)
    robot = Robot()
    so.petc_robot_init(ctypes.byref(robot))
    assert so.petc_robot_receive(ctypes.byref(robot), ctypes.byref(Packet(k=5)), ctypes.c_long(4)) == -1
    assert so.petc_robot_receive(ctypes.byref(robot), ctypes.byref(Packet(k=0)), ctypes.c_long(65)) == -1
    assert so.petc_robot_receive(ctypes.byref(robot), ctypes.byref(Packet(k=0)), ctypes.c_long(64)) == 0


@pytest.mark.parametrize("precision", PRECISIONS)
def test_reset_takes_and_get_state_returns_the_original_coordinates(petc_libs, osfc_held_libs, precision):
    """``reset(x0)`` then ``get_state`` gives ``x0`` back whatever coordinates the library computes in."""
    R = real(precision)
    x0 = np.array([0.3, -1.2, 2.5])
    tol = 4 * np.finfo(np.float32 if precision == "float32" else np.float64).eps * np.abs(x0).max()
    _, so = petc_libs[precision]
    _, Robot, _ = _petc_structs(R)
    robot = Robot()
    so.petc_robot_init(ctypes.byref(robot))
    so.petc_robot_reset(ctypes.byref(robot), ctypes.c_long(7), arr(R, x0), R(0.25))
    assert np.abs(np.array(_get_state(so, "petc_robot_get_state", R, 3, robot)) - x0).max() <= tol
    assert robot.q == 0.25 and robot.k == 7
    _, so = osfc_held_libs[precision, "auto"]
    st = _osfc_struct(R, 3, 1, 1)()
    so.osfc_init(ctypes.byref(st))
    so.osfc_reset(ctypes.byref(st), arr(R, x0))
    assert np.abs(np.array(_get_state(so, "osfc_get_state", R, 3, st)) - x0).max() <= tol


def test_the_float32_header_documents_the_orthogonal_transform(petc_libs):
    """``P_T`` / ``P_T_INV`` in the header; ``T`` orthogonal; the transformed model has the same eigenvalues."""
    from fishocp.control.petc import siso_matrices

    lib, _ = petc_libs["float32"]
    types = (lib.directory / "petc_types.h").read_text()
    assert "#define PETC_HAS_TRANSFORM 1" in types and "petc_T[9]" in types and "petc_T_INV[9]" in types
    T = np.array(lib.info["T"])
    assert np.abs(T @ T.T - np.eye(3)).max() < 1e-14
    A, _, _ = siso_matrices(PETC().model)
    S = T @ A @ T.T
    assert np.abs(np.tril(S, -2)).max() < 1e-12        # quasi-upper-triangular: the real Schur form
    assert np.allclose(np.sort_complex(np.linalg.eigvals(S)), np.sort_complex(np.linalg.eigvals(A)), atol=1e-12)
    assert "#define PETC_HAS_TRANSFORM 0" in (petc_libs["float64"][0].directory / "petc_types.h").read_text()
