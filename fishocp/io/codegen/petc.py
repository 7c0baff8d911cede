"""C for both sides of the PETC (Sec. 4.2.1-4.2.2): the robot's predictor and the remote observer/trigger.

Three files per library:

* ``<prefix>_types.h``: the real type, dimensions, component names and the packet
  ``(k, x_bar, q_3, y)`` of Sec. 4.2.2;
* ``<prefix>_robot.h/.c`` (runs on the fish): Predictor-1 and Integrator-1, the
  receive/hold logic (Eq. 4.15-4.16, a packet delayed by ``d`` samples is propagated with
  the inputs applied since, kept in a ring of ``HISTORY`` samples) and the law Eq. 4.18
  ``u = sat(-K z_1 + H q_1)`` with the servo bound;
* ``<prefix>_remote.h/.c``: the observer Eq. 4.14 with Integrator-3 Eq. 4.17, the mirror
  Predictor-2/Integrator-2 fed with the acknowledged packets, and the trigger rule Eq. 4.19
  ``||z_2 - x_bar|| > sigma ||x_bar||``.

The calls per sample mirror :func:`fishocp.applications.steering.loop.run_loop` with
:class:`fishocp.PETC`: remote ``packet`` -> (channel) -> robot ``receive`` and remote
``deliver`` of what arrived -> robot ``step`` and remote ``advance``.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from fishocp.core.errors import ProblemError
from fishocp.core.validation import require_int

from .coordinates import StateTransform, convert_function, state_transform
from .cwriter import CTypes, Precision, banner, c_array, c_identifier, guard_name, names_block
from .library import LibraryFiles
from .osfc import default_names, straight_vector

__all__ = ["generate_petc"]

GENERATOR = "fishocp.io.codegen.petc"


def _predictor_functions(pre: str, T: str, R: str, n: int, hist: int, public: bool, has_sat: bool) -> list[str]:
    """Init/reset/receive/control/advance of a predictor side ``T`` named ``pre_*``."""
    st = "" if public else "static "
    c = [f"{st}void {pre}_init({T} *s)", "{", "    int i;",
         f"    for (i = 0; i < {n}; ++i) {{ s->z[i] = 0; }}",
         f"    for (i = 0; i < {hist}; ++i) {{ s->history[i] = 0; }}",
         "    s->q = 0;", "    s->pending_y = 0;", "    s->pending = 0;", "    s->k = 0;", "}", ""]
    if public:  # the mirror is reset only to the straight state and read through the remote's struct
        c += [f"void {pre}_reset({T} *s, long k, const {R} z0[{n}], {R} q0)", "{",
              "    to_internal(z0, s->z);",
              "    s->q = q0;", "    s->pending = 0;", "    s->pending_y = 0;", "    s->k = k;", "}", "",
              f"void {pre}_get_state(const {T} *s, {R} z[{n}])", "{", "    to_original(s->z, z);", "}", ""]
    c += [f"{st}void {pre}_reset_straight({T} *s, long k, {R} y)", "{", "    int i;",
         f"    for (i = 0; i < {n}; ++i) {{ s->z[i] = PETC_STRAIGHT[i] * y; }}",
         "    s->q = 0;", "    s->pending = 0;", "    s->pending_y = 0;", "    s->k = k;", "}", "",
         f"{st}int {pre}_receive({T} *s, const PETC_PACKET *pkt, long k)", "{",
         f"    {R} z[{n}], next[{n}], acc;", "    long j;", "    int i, l;",
         f"    if (pkt->k > k || k - pkt->k > {hist}) {{ return -1; }}",
         "    to_internal(pkt->x_bar, z);  /* packets carry the original coordinates */",
         "    s->q = pkt->q3;",
         "    /* propagate a delayed packet with the inputs applied since it was sent (Eq. 4.15-4.16) */",
         "    for (j = pkt->k; j < k; ++j) {",
         "        if (j == pkt->k) {", "            s->q += pkt->y;", "        } else {",
         "            acc = 0;", f"            for (i = 0; i < {n}; ++i) {{ acc += PETC_C[i] * z[i]; }}",
         "            s->q += acc;", "        }",
         f"        for (i = 0; i < {n}; ++i) {{",
         "            acc = 0;",
         f"            for (l = 0; l < {n}; ++l) {{ acc += PETC_A[i * {n} + l] * z[l]; }}",
         f"            next[i] = acc + PETC_B[i] * s->history[j % {hist}];", "        }",
         f"        for (i = 0; i < {n}; ++i) {{ z[i] = next[i]; }}", "    }",
         f"    for (i = 0; i < {n}; ++i) {{ s->z[i] = z[i]; }}",
         "    s->pending = (pkt->k == k);", "    s->pending_y = s->pending ? pkt->y : 0;", "    return 0;", "}", "",
         f"{st}{R} {pre}_control(const {T} *s)", "{", f"    {R} acc = 0;", "    int i;",
         f"    for (i = 0; i < {n}; ++i) {{ acc -= PETC_K[i] * s->z[i]; }}",
         "    return acc + PETC_H * s->q;", "}", "",
         f"{st}{R} {pre}_bounded(const {T} *s)", "{", f"    {R} u = {pre}_control(s);"]
    if has_sat:
        c += ["    if (u > PETC_U_MAX) { u = PETC_U_MAX; } else if (u < -PETC_U_MAX) { u = -PETC_U_MAX; }"]
    c += ["    return u;", "}", "",
          f"{st}void {pre}_advance({T} *s, {R} u)", "{", f"    {R} next[{n}], acc;", "    int i, l;",
          f"    s->history[s->k % {hist}] = u;",
          "    if (s->pending) {", "        s->q += s->pending_y;", "    } else {", "        acc = 0;",
          f"        for (i = 0; i < {n}; ++i) {{ acc += PETC_C[i] * s->z[i]; }}", "        s->q += acc;", "    }",
          f"    for (i = 0; i < {n}; ++i) {{", "        acc = 0;",
          f"        for (l = 0; l < {n}; ++l) {{ acc += PETC_A[i * {n} + l] * s->z[l]; }}",
          "        next[i] = acc + PETC_B[i] * u;", "    }",
          f"    for (i = 0; i < {n}; ++i) {{ s->z[i] = next[i]; }}",
          "    s->pending = 0;", "    s->pending_y = 0;", "    s->k += 1;", "}"]
    return c


def _constants(prefix: str, R: str, prec: Precision, A: np.ndarray, b: np.ndarray, c: np.ndarray, K: np.ndarray,
               H: float, straight: np.ndarray, u_max: float | None, L: np.ndarray | None) -> list[str]:
    ct = CTypes(prec)
    out = ["/* model x~(k+1) = A x~ + B u, y = C x~ (Eq. 4.1 in the coordinates x~ = T x: T A T^T, T B, C T^T;",
           "   row-major) */",
           c_array(R, "PETC_A", A, prec), c_array(R, "PETC_B", b, prec), c_array(R, "PETC_C", c, prec),
           "/* u = -K z + H q (Eq. 4.18, gains Eq. 4.20; K T^T) */", c_array(R, "PETC_K", K, prec),
           f"static const {R} PETC_H = {ct.lit(H)};",
           "/* straight-swimming direction, C v = 1: the task divider's reset state per unit error (Sec. 4.2.2);",
           "   T v */",
           c_array(R, "PETC_STRAIGHT", straight, prec)]
    if u_max is not None:
        out.append(f"static const {R} PETC_U_MAX = {ct.lit(u_max)};  /* servo bound, rad */")
    if L is not None:
        out += ["/* observer gain (Eq. 4.14; T L) */", c_array(R, "PETC_L", L, prec)]
    return out


def generate_petc(controller: Any, precision: Precision | str = Precision.FLOAT64, prefix: str = "petc", *,
                  u_max: float | None = 0.5, history: int = 64, names: Sequence[Sequence[str]] = (),
                  transform: StateTransform | str = StateTransform.AUTO) -> LibraryFiles:
    """Robot and remote sides of a :class:`fishocp.PETC` (any SISO model it runs, default Eq. 4.1).

    Parameters
    ----------
    controller
        The PETC (its gains ``K, L, H``, threshold ``sigma`` and model).
    precision, prefix
        Real type and name prefix.
    u_max
        Servo bound, rad (Sec. 2.5: 0.5), or None for none.
    history
        Samples of applied inputs the robot keeps to propagate delayed packets (>= 1);
        a packet older than that is refused by ``receive``.
    transform
        State coordinates of the predictors and the observer (:mod:`.coordinates`; ``auto``:
        the orthogonal Schur basis of ``A`` for float32, the original ones for float64).
        Packets and every state crossing the API stay in the original coordinates; the
        trigger rule Eq. 4.19 is unchanged because ``T`` is orthogonal.

    Raises
    ------
    ProblemError
        Bad prefix, precision, bound or history; a model without a straight-swimming direction.
    """
    from fishocp.control.petc import siso_matrices

    prec = Precision.parse(precision)
    prefix = c_identifier(prefix)
    hist = require_int("history", history, minimum=1, maximum=1 << 20)
    if u_max is not None and not (np.isfinite(u_max) and u_max > 0):
        raise ProblemError(f"`u_max` must be > 0 and finite, or None (got {u_max!r})")
    ct = CTypes(prec)
    A, b, c = siso_matrices(controller.model)
    n = A.shape[0]
    K = np.asarray(controller.gains.K, float)
    L = np.asarray(controller.gains.L, float)
    H = float(controller.gains.H)
    sigma = float(controller.sigma)
    straight = straight_vector(A, c)
    if straight is None:
        raise ProblemError("the model has no straight-swimming direction (C v = 0 for the eigenvalue nearest 1)")
    co = state_transform(A, prec, transform)
    A, b, c, K, L, straight = co.similar(A), co.state(b), co.read(c), co.read(K), co.state(L), co.state(straight)
    sx, su, sy = default_names(controller.model, n, 1, 1, names)
    R, P = f"{prefix}_real", prefix.upper()
    has_sat = u_max is not None
    PK, TR, TM = f"{prefix}_packet", f"{prefix}_robot_state", f"{prefix}_remote_state"
    names_h, names_c = names_block(prefix, [("STATE", sx), ("INPUT", su), ("OUTPUT", sy)])
    dt = float(controller.model.dt)

    tg = guard_name(f"{prefix}_types")
    types = [banner("PETC (Sec. 4.2.2): types shared by the robot and the remote side.", GENERATOR),
             f"#ifndef {tg}", f"#define {tg}", "", f"typedef {ct.real} {R};", "",
             f"#define {P}_DT {ct.lit(dt)}  /* control sample time, s */",
             f"#define {P}_SIGMA {ct.lit(sigma)}  /* trigger threshold of Eq. 4.19 */",
             f"#define {P}_HISTORY {hist}  /* samples of applied inputs kept by a predictor */",
             f"#define {P}_HAS_INPUT_BOUND {int(has_sat)}", *names_h, "",
             f"/* State coordinates: {co.kind.value}.  The predictor and observer states in the structs below are",
             "   x~ = T x (T orthogonal, T^-1 = T^T"
             + (", here the identity" if co.identity else ", the real Schur basis of A: Z^T in A = Z S Z^T") + ");",
             "   every state passed to or returned by a function, and every packet, is in the model's original",
             "   coordinates x.  Norms are the same in both (Eq. 4.19). */",
             f"#define {P}_HAS_TRANSFORM {int(not co.identity)}",
             "/* x~ = T x, row-major */", c_array(R, f"{prefix}_T", co.T, prec),
             "/* x = T_INV x~ = T^T x~, row-major */", c_array(R, f"{prefix}_T_INV", co.T_inv, prec), "",
             "/* what the remote side sends (Sec. 4.2.2): sample k, observer state, Integrator-3, output error */",
             "typedef struct {", "    long k;", f"    {R} x_bar[{n}];  /* original coordinates */", f"    {R} q3;",
             f"    {R} y;", f"}} {PK};", "",
             "/* a predictor side (Eq. 4.15-4.16): Predictor-i z, Integrator-i q, the inputs it applied */",
             "typedef struct {", f"    {R} z[{n}];", f"    {R} q;", f"    {R} pending_y;", "    int pending;",
             f"    {R} history[{hist}];", "    long k;", f"}} {TR};", "",
             "/* the remote side: observer x_bar and q3 (Eq. 4.14, 4.17), the mirror predictor, last trigger test */",
             "typedef struct {", f"    {R} x_bar[{n}];", f"    {R} q3;", f"    {TR} mirror;",
             f"    {R} error;  /* ||z_2 - x_bar|| at the last {prefix}_remote_packet */",
             f"    {R} bound;  /* sigma ||x_bar|| at the last {prefix}_remote_packet */", f"}} {TM};", "",
             f"#endif /* {tg} */"]

    rg = guard_name(f"{prefix}_robot")
    robot_h = [banner("PETC, robot side: Predictor-1, Integrator-1, receive/hold and Eq. 4.18.", GENERATOR,
                      ["", f"Once per sample (every {dt:g} s): {prefix}_robot_receive for each packet that",
                       f"arrived, then u = {prefix}_robot_step(s) -- the servo command (rad)."]),
               f"#ifndef {rg}", f"#define {rg}", "", f'#include "{prefix}_types.h"', "",
               "/* zero predictor and integrator, sample 0 */", f"void {prefix}_robot_init({TR} *s);",
               "/* task divider: restart at sample k with z0 and q0 */",
               f"void {prefix}_robot_reset({TR} *s, long k, const {R} z0[{n}], {R} q0);",
               "/* task divider: restart at sample k at the straight-swimming state of output error y (Sec. 4.2.2) */",
               f"void {prefix}_robot_reset_straight({TR} *s, long k, {R} y);",
               "/* Predictor-1 in the original coordinates: z = T^T z~ */",
               f"void {prefix}_robot_get_state(const {TR} *s, {R} z[{n}]);",
               "/* a packet arrives at sample k: z, q := x_bar, q3 propagated to k (Eq. 4.15-4.16);",
               f"   returns 0, or -1 (ignored) for a packet from the future or older than {P}_HISTORY samples */",
               f"int {prefix}_robot_receive({TR} *s, const {PK} *pkt, long k);",
               "/* Eq. 4.18 before the servo bound: -K z + H q */",
               f"{R} {prefix}_robot_control(const {TR} *s);",
               "/* apply u for this sample: advance predictor and integrator (Eq. 4.15-4.16) */",
               f"void {prefix}_robot_advance({TR} *s, {R} u);",
               "/* one sample: u = sat(-K z + H q), advance with it, return it (rad) */",
               f"{R} {prefix}_robot_step({TR} *s);", "", f"#endif /* {rg} */"]
    consts = _constants(prefix, R, prec, A, b, c, K, H, straight, u_max, None)
    pred = _predictor_functions(f"{prefix}_robot", TR, R, n, hist, True, has_sat)
    conv = [*convert_function(prefix, R, co, "to_internal", True), "",
            *convert_function(prefix, R, co, "to_original", False), ""]
    robot_c = [banner(f"PETC, robot side, implementation; see {prefix}_robot.h.", GENERATOR), "",
               f'#include "{prefix}_robot.h"', "", "#define PETC_PACKET " + PK, "", *names_c, "", *consts, "", *conv,
               *[line.replace(f"{R} {prefix}_robot_bounded", f"static {R} {prefix}_robot_bounded") for line in pred],
               "", f"{R} {prefix}_robot_step({TR} *s)", "{", f"    {R} u = {prefix}_robot_bounded(s);",
               f"    {prefix}_robot_advance(s, u);", "    return u;", "}"]

    mg = guard_name(f"{prefix}_remote")
    remote_h = [banner("PETC, remote side: observer Eq. 4.14, Integrator-3 Eq. 4.17, mirror and trigger Eq. 4.19.",
                       GENERATOR,
                       ["", f"Once per sample (every {dt:g} s), with the measured output error y = psi - psi_d:",
                        f"{prefix}_remote_packet (send the packet when it returns 1), {prefix}_remote_deliver",
                        f"for each packet the channel acknowledged, then {prefix}_remote_advance."]),
                f"#ifndef {mg}", f"#define {mg}", "", f'#include "{prefix}_types.h"', "",
                f"void {prefix}_remote_init({TM} *s);",
                "/* task divider: observer and mirror restart at the straight-swimming state for y, q3 = 0 */",
                f"void {prefix}_remote_reset({TM} *s, long k, {R} y);",
                "/* the observer in the original coordinates: x_bar = T^T x~ */",
                f"void {prefix}_remote_get_state(const {TM} *s, {R} x_bar[{n}]);",
                "/* Eq. 4.19: returns 1 and fills pkt when ||z_2 - x_bar|| > sigma ||x_bar||, else 0 */",
                f"int {prefix}_remote_packet({TM} *s, long k, {R} y, {PK} *pkt);",
                "/* the channel acknowledged pkt at sample k: the mirror receives it as the robot did */",
                f"int {prefix}_remote_deliver({TM} *s, const {PK} *pkt, long k);",
                "/* the mirror's clone of the robot input, bounded (rad) */",
                f"{R} {prefix}_remote_mirror_input(const {TM} *s);",
                "/* end of the sample: mirror advances with its input, the observer with it and y (Eq. 4.14, 4.17) */",
                f"void {prefix}_remote_advance({TM} *s, {R} y);", "", f"#endif /* {mg} */"]
    consts_r = _constants(prefix, R, prec, A, b, c, K, H, straight, u_max, L)
    mpred = _predictor_functions("mirror", TR, R, n, hist, False, has_sat)
    remote_c = [banner(f"PETC, remote side, implementation; see {prefix}_remote.h.", GENERATOR), "",
                "#include <math.h>", f'#include "{prefix}_remote.h"', "", "#define PETC_PACKET " + PK, "",
                *consts_r, "", *conv, *mpred, "",
                f"void {prefix}_remote_init({TM} *s)", "{", "    int i;",
                f"    for (i = 0; i < {n}; ++i) {{ s->x_bar[i] = 0; }}", "    s->q3 = 0;",
                "    s->error = 0;", "    s->bound = 0;", "    mirror_init(&s->mirror);", "}", "",
                f"void {prefix}_remote_reset({TM} *s, long k, {R} y)", "{", "    int i;",
                f"    for (i = 0; i < {n}; ++i) {{ s->x_bar[i] = PETC_STRAIGHT[i] * y; }}", "    s->q3 = 0;",
                "    mirror_reset_straight(&s->mirror, k, y);", "}", "",
                f"int {prefix}_remote_packet({TM} *s, long k, {R} y, {PK} *pkt)", "{",
                f"    {R} e2 = 0, x2 = 0, d;", "    int i;",
                f"    for (i = 0; i < {n}; ++i) {{", "        d = s->mirror.z[i] - s->x_bar[i];", "        e2 += d * d;",
                "        x2 += s->x_bar[i] * s->x_bar[i];", "    }",
                f"    s->error = {ct.sqrt}(e2);", f"    s->bound = {ct.lit(sigma)} * {ct.sqrt}(x2);",
                "    if (!(s->error > s->bound)) { return 0; }",
                "    pkt->k = k;", "    to_original(s->x_bar, pkt->x_bar);",
                "    pkt->q3 = s->q3;", "    pkt->y = y;", "    return 1;", "}", "",
                f"void {prefix}_remote_get_state(const {TM} *s, {R} x_bar[{n}])", "{",
                "    to_original(s->x_bar, x_bar);", "}", "",
                f"int {prefix}_remote_deliver({TM} *s, const {PK} *pkt, long k)", "{",
                "    return mirror_receive(&s->mirror, pkt, k);", "}", "",
                f"{R} {prefix}_remote_mirror_input(const {TM} *s)", "{", "    return mirror_bounded(&s->mirror);", "}",
                "", f"void {prefix}_remote_advance({TM} *s, {R} y)", "{",
                f"    {R} u = mirror_bounded(&s->mirror), innov = y, next[{n}], acc;", "    int i, l;",
                "    mirror_advance(&s->mirror, u);",
                f"    for (i = 0; i < {n}; ++i) {{ innov -= PETC_C[i] * s->x_bar[i]; }}",
                "    /* x_bar(k+1) = A x_bar + B u + L (y - C x_bar) (Eq. 4.14) */",
                f"    for (i = 0; i < {n}; ++i) {{", "        acc = 0;",
                f"        for (l = 0; l < {n}; ++l) {{ acc += PETC_A[i * {n} + l] * s->x_bar[l]; }}",
                "        next[i] = acc + PETC_B[i] * u + PETC_L[i] * innov;", "    }",
                f"    for (i = 0; i < {n}; ++i) {{ s->x_bar[i] = next[i]; }}",
                "    s->q3 += y;  /* Eq. 4.17 */", "}"]
    info = {"n": n, "m": 1, "p": 1, "dt": dt, "sigma": sigma, "history": hist, "u_max": u_max,
            "states": list(sx), "inputs": list(su), "outputs": list(sy),
            "transform": co.kind.value, "T": co.T.tolist(),
            "robot": f"{prefix}_robot_step", "remote": f"{prefix}_remote_packet"}
    files = {f"{prefix}_types.h": "\n".join(types), f"{prefix}_robot.h": "\n".join(robot_h),
             f"{prefix}_robot.c": "\n".join(robot_c), f"{prefix}_remote.h": "\n".join(remote_h),
             f"{prefix}_remote.c": "\n".join(remote_c)}
    return LibraryFiles(kind="petc", prefix=prefix, precision=prec, files=files,
                        sources=(f"{prefix}_robot.c", f"{prefix}_remote.c"),
                        headers=(f"{prefix}_types.h", f"{prefix}_robot.h", f"{prefix}_remote.h"), info=info)
