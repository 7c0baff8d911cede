"""C for observer-based state feedback (OSFC): Eq. 4.2 / 4.14 observer, Eq. 4.3 / 4.7 law.

The generated controller runs, once per sample ``k`` (sample time ``dt``):

* ``u(k) = sat(-K x_hat(k) + H q(k) + K_d r(k))`` (Eq. 4.3 with the integral action of
  Eq. 4.7; ``K`` in the ``u = -K x`` convention, ``sat`` the optional input bound);
* ``x_hat(k+1) = A x_hat + B u + L (y - C x_hat - D u)`` (Eq. 4.2 / 4.14);
* ``q(k+1) = q(k) + y(k) - r(k)`` (Eq. 4.5 in error form).

It is the closed loop of :meth:`fishocp.GainSolution.closed_loop` and, with ``r = 0``
in the error coordinates of Eq. 4.4, the remote side of :class:`fishocp.OSFC` (Eq. 4.21).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fishocp.core.errors import NoSolution, ProblemError

from .coordinates import StateTransform, convert_function, state_transform, transform_lines
from .cwriter import CTypes, Precision, banner, c_array, c_identifier, guard_name, name_list, names_block
from .library import LibraryFiles

__all__ = ["ObserverFeedback", "generate_osfc", "straight_vector"]

GENERATOR = "fishocp.io.codegen.osfc"


def straight_vector(A: np.ndarray, c: np.ndarray) -> np.ndarray | None:
    """The straight-swimming direction of a SISO model, scaled so that ``c v = 1``, or None.

    :func:`fishocp.control.petc.straight_state` is ``y`` times this vector (the eigenvector
    of ``A`` for the eigenvalue nearest 1, Sec. 4.2.2).
    """
    w, v = np.linalg.eig(A)
    i = int(np.argmin(np.abs(w - 1.0)))
    vec = np.real(v[:, i])
    cv = float(c @ vec)
    if not np.isfinite(cv) or abs(cv) < 1e-12:
        return None
    return vec / cv


@dataclass(frozen=True)
class ObserverFeedback:
    """The data of an OSFC library.

    Attributes
    ----------
    A, B, C, D
        Discrete model (n x n, n x m, p x n, p x m).
    K
        Feedback gain in the ``u = -K x`` convention (m x n).
    L
        Observer gain (n x p).
    H
        Integral gain (m x p) or None (no integrator).
    Kd
        Reference gain (m x p) or None.
    u_max
        Symmetric input bound (m,) or None (the servo bound, rad, for the steering fish).
    dt
        Sample time, s.
    state_names, input_names, output_names
        C-safe names of the components.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    K: np.ndarray
    L: np.ndarray
    H: np.ndarray | None
    Kd: np.ndarray | None
    u_max: np.ndarray | None
    dt: float
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]

    @property
    def n(self) -> int:
        """States."""
        return self.A.shape[0]

    @property
    def m(self) -> int:
        """Inputs."""
        return self.B.shape[1]

    @property
    def p(self) -> int:
        """Outputs."""
        return self.C.shape[0]

    @classmethod
    def from_solution(cls, solution: Any, *, u_max: Any = None, names: Sequence[Sequence[str]] = ()) -> ObserverFeedback:
        """From a :class:`fishocp.GainSolution` (its convention is turned into ``u = -K x``).

        Raises
        ------
        NoSolution
            The design failed (no gains).
        ProblemError
            No observer gain ``L`` (an OSFC needs one).
        """
        if solution.K is None or not solution.status.has_solution:
            raise NoSolution(f"gain set {solution.name or '(unnamed)'} has no gains to generate "
                             f"({solution.status.value}: {solution.message})")
        if solution.L is None:
            raise ProblemError(f"gain set {solution.name or '(unnamed)'} has no observer gain L: the OSFC "
                               "library needs one (add an [observer] design)")
        if solution.model.continuous:
            raise ProblemError(f"gain set {solution.name or '(unnamed)'} is a continuous-time design: the OSFC "
                               "library runs the discrete observer of Eq. 4.2; design on a sampled model "
                               "(control.c2d) or export the sampled design with `fishocp gains --format c-header`")
        A, B, C, D = solution.model.matrices()
        return cls._build(A, B, C, D, solution.gain, solution.L, solution.H, solution.Kd, u_max,
                          solution.model.dt, solution.model, names)

    @classmethod
    def from_osfc(cls, controller: Any, *, u_max: Any = 0.5, names: Sequence[Sequence[str]] = ()) -> ObserverFeedback:
        """From a :class:`fishocp.OSFC` (Eq. 4.21, error coordinates, ``r = 0``; no reference gain)."""
        A, B, C, D = controller.model.matrices()
        g = controller.gains
        return cls._build(A, B, C, D, np.atleast_2d(g.K), np.asarray(g.L, float)[:, None],
                          np.array([[g.H]]), None, u_max, controller.model.dt, controller.model, names)

    @classmethod
    def _build(cls, A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, K: Any, L: Any, H: Any, Kd: Any,
               u_max: Any, dt: float, model: Any, names: Sequence[Sequence[str]]) -> ObserverFeedback:
        n, m, p = A.shape[0], B.shape[1], C.shape[0]
        K = np.asarray(K, float).reshape(m, n)
        L = np.asarray(L, float).reshape(n, p)
        H = None if H is None else np.asarray(H, float).reshape(m, p)
        Kd = None if Kd is None else np.asarray(Kd, float).reshape(m, p)
        bound = None
        if u_max is not None:
            bound = np.broadcast_to(np.asarray(u_max, float), (m,)).copy()
            if not np.all(bound > 0):
                raise ProblemError(f"`u_max` must be > 0 (got {u_max!r})")
            if np.all(np.isinf(bound)):
                bound = None
            elif np.any(np.isinf(bound)):
                raise ProblemError("`u_max` must be finite for every input or None")
        sx, su, sy = default_names(model, n, m, p, names)
        return cls(A, B, C, D, K, L, H, Kd, bound, float(dt), sx, su, sy)


def default_names(model: Any, n: int, m: int, p: int, names: Sequence[Sequence[str]] = ()) -> tuple[tuple[str, ...], ...]:
    """State, input and output names: given, the steering model's (Eq. 4.1), or ``x1.., u1.., y1..``."""
    if names:
        sx, su, sy = (tuple(g) for g in names)
    elif getattr(model, "name", "") == "steering_seed" and (n, m, p) == (3, 1, 1):
        sx, su, sy = ("x1", "x2", "x3"), ("delta",), ("psi",)
    else:
        sx, su, sy = (), (), ()
    return name_list(sx, "x", n), name_list(su, "u", m), name_list(sy, "y", p)


def _sat_lines(ct: CTypes, prefix: str, var: str, idx: str) -> list[str]:
    return [f"        if ({var}[{idx}] > {prefix}_u_max[{idx}]) {{ {var}[{idx}] = {prefix}_u_max[{idx}]; }}",
            f"        else if ({var}[{idx}] < -{prefix}_u_max[{idx}]) {{ {var}[{idx}] = -{prefix}_u_max[{idx}]; }}"]


def generate_osfc(spec: ObserverFeedback, precision: Precision | str = Precision.FLOAT64,
                  prefix: str = "osfc", transform: StateTransform | str = StateTransform.AUTO) -> LibraryFiles:
    """The OSFC library ``<prefix>.h`` / ``<prefix>.c`` for ``spec``.

    ``transform`` picks the coordinates the observer runs in (:mod:`.coordinates`; ``auto``:
    the orthogonal Schur basis of ``A`` for float32, the original ones for float64).

    Raises
    ------
    ProblemError
        Bad prefix or precision, or constants that do not fit the precision.
    """
    prec = Precision.parse(precision)
    prefix = c_identifier(prefix)
    ct = CTypes(prec)
    n, m, p = spec.n, spec.m, spec.p
    R, P = f"{prefix}_real", prefix.upper()
    straight = straight_vector(spec.A, spec.C[0]) if (m, p) == (1, 1) else None
    co = state_transform(spec.A, prec, transform)
    A, B, C, K, L = co.similar(spec.A), co.state(spec.B), co.read(spec.C), co.read(spec.K), co.state(spec.L)
    if straight is not None:
        straight = co.state(straight)
    tr_h, tr_c = transform_lines(prefix, R, co, prec)
    has_h, has_kd, has_sat = spec.H is not None, spec.Kd is not None, spec.u_max is not None
    names_h, names_c = names_block(prefix, [("STATE", spec.state_names), ("INPUT", spec.input_names),
                                            ("OUTPUT", spec.output_names)])
    law = "u = -K x_hat" + (" + H q" if has_h else "") + (" + Kd r" if has_kd else "")
    guard = guard_name(prefix)
    h = [banner(f"Observer-based state feedback (OSFC): {law}, observer Eq. 4.2 / 4.14.", GENERATOR,
                ["", f"Call {prefix}_step once per sample, every {spec.dt:g} s, with the measured output y(k)",
                 "and the reference r(k); it returns u(k) and advances the observer and integrator."]),
         f"#ifndef {guard}", f"#define {guard}", "",
         f"typedef {ct.real} {R};", "",
         f"#define {P}_DT {ct.lit(spec.dt)}  /* sample time, s */",
         f"#define {P}_HAS_INTEGRATOR {int(has_h)}", f"#define {P}_HAS_REFERENCE_GAIN {int(has_kd)}",
         f"#define {P}_HAS_INPUT_BOUND {int(has_sat)}", *names_h, "", *tr_h, "",
         "/* controller state: observer estimate (x~ = T x_hat, see above), integrator of y - r, last applied input */",
         "typedef struct {",
         f"    {R} x_hat[{n}];",
         f"    {R} q[{p}];",
         f"    {R} u[{m}];",
         f"}} {prefix}_state;", "",
         "/* zero estimate, integrator and input */",
         f"void {prefix}_init({prefix}_state *s);",
         "/* task divider: restart the observer at x_hat0 (n entries, original coordinates) and the integrator at 0 */",
         f"void {prefix}_reset({prefix}_state *s, const {R} x_hat0[{n}]);",
         "/* the observer estimate in the original coordinates: x_hat = T^T x~ */",
         f"void {prefix}_get_state(const {prefix}_state *s, {R} x_hat[{n}]);"]
    if straight is not None:
        h += ["/* restart at the straight-swimming state for output error y (Sec. 4.2.2) */",
              f"void {prefix}_reset_straight({prefix}_state *s, {R} y);"]
    h += [f"/* {law}" + (", bounded by |u| <= u_max" if has_sat else "") + "; the state is not changed */",
          f"void {prefix}_output(const {prefix}_state *s, const {R} r[{p}], {R} u[{m}]);",
          "/* advance observer and integrator with the input u that was applied and the output y */",
          f"void {prefix}_update({prefix}_state *s, const {R} u[{m}], const {R} y[{p}], const {R} r[{p}]);",
          f"/* one sample: {prefix}_output, then {prefix}_update with that input */",
          f"void {prefix}_step({prefix}_state *s, const {R} y[{p}], const {R} r[{p}], {R} u[{m}]);",
          "", f"#endif /* {guard} */"]
    c = [banner(f"Observer-based state feedback (OSFC), implementation; see {prefix}.h.", GENERATOR),
         "", f'#include "{prefix}.h"', "", *names_c, "",
         *tr_c, "", *convert_function(prefix, R, co, f"{prefix}_to_internal", True), "",
         *convert_function(prefix, R, co, f"{prefix}_to_original", False), "",
         "/* model x~(k+1) = A x~ + B u, y = C x~ + D u in the coordinates above (T A T^T, T B, C T^T; row-major) */",
         c_array(R, f"{prefix}_A", A, prec), c_array(R, f"{prefix}_B", B, prec),
         c_array(R, f"{prefix}_C", C, prec), c_array(R, f"{prefix}_D", spec.D, prec),
         "/* feedback gain, u = -K x convention (Eq. 4.3 / 4.7), K T^T */", c_array(R, f"{prefix}_K", K, prec),
         "/* observer gain (Eq. 4.2 / 4.14), T L */", c_array(R, f"{prefix}_L", L, prec)]
    if has_h:
        c += ["/* integral gain (Eq. 4.7) */", c_array(R, f"{prefix}_H", spec.H, prec)]
    if has_kd:
        c += ["/* reference gain (Eq. 4.3) */", c_array(R, f"{prefix}_Kd", spec.Kd, prec)]
    if has_sat:
        c += ["/* input bound |u| <= u_max */", c_array(R, f"{prefix}_u_max", spec.u_max, prec)]
    if straight is not None:
        c += ["/* straight-swimming direction, C v = 1 (Sec. 4.2.2), T v */",
              c_array(R, f"{prefix}_straight", straight, prec)]
    c += ["", f"void {prefix}_init({prefix}_state *s)", "{", "    int i;",
          f"    for (i = 0; i < {n}; ++i) {{ s->x_hat[i] = 0; }}",
          f"    for (i = 0; i < {p}; ++i) {{ s->q[i] = 0; }}",
          f"    for (i = 0; i < {m}; ++i) {{ s->u[i] = 0; }}", "}", "",
          f"void {prefix}_reset({prefix}_state *s, const {R} x_hat0[{n}])", "{", "    int i;",
          f"    {prefix}_to_internal(x_hat0, s->x_hat);",
          f"    for (i = 0; i < {p}; ++i) {{ s->q[i] = 0; }}", "}", "",
          f"void {prefix}_get_state(const {prefix}_state *s, {R} x_hat[{n}])", "{",
          f"    {prefix}_to_original(s->x_hat, x_hat);", "}", ""]
    if straight is not None:
        c += [f"void {prefix}_reset_straight({prefix}_state *s, {R} y)", "{", "    int i;",
              f"    for (i = 0; i < {n}; ++i) {{ s->x_hat[i] = {prefix}_straight[i] * y; }}",
              f"    for (i = 0; i < {p}; ++i) {{ s->q[i] = 0; }}", "}", ""]
    c += [f"void {prefix}_output(const {prefix}_state *s, const {R} r[{p}], {R} u[{m}])", "{", "    int i, j;",
          f"    {R} acc;"]
    if not has_kd:
        c.append("    (void)r;")
    c += [f"    for (i = 0; i < {m}; ++i) {{", "        acc = 0;",
          f"        for (j = 0; j < {n}; ++j) {{ acc -= {prefix}_K[i * {n} + j] * s->x_hat[j]; }}"]
    if has_h:
        c.append(f"        for (j = 0; j < {p}; ++j) {{ acc += {prefix}_H[i * {p} + j] * s->q[j]; }}")
    if has_kd:
        c.append(f"        for (j = 0; j < {p}; ++j) {{ acc += {prefix}_Kd[i * {p} + j] * r[j]; }}")
    c.append("        u[i] = acc;")
    if has_sat:
        c += _sat_lines(ct, prefix, "u", "i")
    c += ["    }", "}", "",
          f"void {prefix}_update({prefix}_state *s, const {R} u[{m}], const {R} y[{p}], const {R} r[{p}])", "{",
          "    int i, j;", f"    {R} innov[{p}];", f"    {R} next[{n}];", f"    {R} acc;",
          "    /* innovation y - C x_hat - D u */",
          f"    for (i = 0; i < {p}; ++i) {{", "        acc = y[i];",
          f"        for (j = 0; j < {n}; ++j) {{ acc -= {prefix}_C[i * {n} + j] * s->x_hat[j]; }}",
          f"        for (j = 0; j < {m}; ++j) {{ acc -= {prefix}_D[i * {m} + j] * u[j]; }}",
          "        innov[i] = acc;", "    }",
          "    /* x_hat(k+1) = A x_hat + B u + L innov (Eq. 4.2 / 4.14) */",
          f"    for (i = 0; i < {n}; ++i) {{", "        acc = 0;",
          f"        for (j = 0; j < {n}; ++j) {{ acc += {prefix}_A[i * {n} + j] * s->x_hat[j]; }}",
          f"        for (j = 0; j < {m}; ++j) {{ acc += {prefix}_B[i * {m} + j] * u[j]; }}",
          f"        for (j = 0; j < {p}; ++j) {{ acc += {prefix}_L[i * {p} + j] * innov[j]; }}",
          "        next[i] = acc;", "    }",
          f"    for (i = 0; i < {n}; ++i) {{ s->x_hat[i] = next[i]; }}",
          "    /* q(k+1) = q + y - r (Eq. 4.5) */",
          f"    for (i = 0; i < {p}; ++i) {{ s->q[i] += y[i] - r[i]; }}",
          f"    for (i = 0; i < {m}; ++i) {{ s->u[i] = u[i]; }}", "}", "",
          f"void {prefix}_step({prefix}_state *s, const {R} y[{p}], const {R} r[{p}], {R} u[{m}])", "{",
          f"    {prefix}_output(s, r, u);", f"    {prefix}_update(s, u, y, r);", "}"]
    info = {"n": n, "m": m, "p": p, "dt": spec.dt, "states": list(spec.state_names),
            "inputs": list(spec.input_names), "outputs": list(spec.output_names), "integrator": has_h,
            "reference_gain": has_kd, "transform": co.kind.value, "T": co.T.tolist(), "u_max": None if spec.u_max is None else spec.u_max.tolist(),
            "state_struct": f"{prefix}_state", "step": f"{prefix}_step"}
    return LibraryFiles(kind="osfc", prefix=prefix, precision=prec,
                        files={f"{prefix}.h": "\n".join(h), f"{prefix}.c": "\n".join(c)},
                        sources=(f"{prefix}.c",), headers=(f"{prefix}.h",), info=info)
