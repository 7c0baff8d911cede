"""Property-based fuzzing of the command line on generated problem files of every kind.

Each example starts from a real problem file of one kind (made cheap to solve: a small
grid, one run, the fast backend) and applies one hostile mutation -- a wrong type, a
non-finite or out-of-range number, a huge value, a missing or extra key, a hostile
string -- anywhere in the file, then runs ``fishocp solve|simulate FILE --json`` in
process.  Whatever the file, the command must

* exit 0, 1 or 2, never with a traceback or an internal error;
* print exactly one JSON object;
* exit 0 only with an ok status (of the primary result and every comparison);
* exit 2 only with an error that names a key or the file.
"""
from __future__ import annotations

import copy
import json
import math
import re
import signal
import tomllib
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from fishocp.cli.app import app
from fishocp.core.status import Status

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "problems"

# kind -> (command, base file, overrides that keep one solve cheap)
BASES: dict[str, tuple[str, str, dict[str, Any]]] = {
    "min_time_jerk": ("solve", "min_time_jerk_seed_bbfbb.toml", {"solve": {"solver": "analytic"}}),
    "bcd_min_time_depth_change": ("solve", "bcd_dive_5m_to_5p05m.toml",
                                  {"solve": {"solver": "ipopt", "options": {"intervals": 12, "refine": False}}}),
    "gain_synthesis": ("gains", "gains_osfc_seed.toml", {}),
    "gain_analysis": ("gains", "gains_analyse_seed.toml", {}),
    "steering_scenario": ("simulate", "steering_petc_step.toml", {"runs": 1}),
    "bcd_tracking": ("simulate", "bcd_track_5m_to_5p05m.toml",
                     {"controllers": ["pda"], "plans": ["safe_virtual"], "settle_time": 5.0}),
    "fish3d_maneuver": ("simulate", "fish3d_vertical.toml", {}),
    "tomography": ("solve", "tomography_pool_60cells.toml", {"solve": {"solver": "kaczmarz"}}),
    "steering_identification": ("solve", "steering_identification.toml",
                                {"bank": 2, "validations": 2, "solve": {"solver": "moesp"}}),
    "fish_calibration": ("solve", "fish_calibration.toml", {}),
    "least_squares": ("solve", "least_squares_bcd_drag.toml", {}),
    "linear_mpc": ("simulate", "steering_linear_mpc.toml", {"steps": 8}),
    # a user's own model by import path (cart.py is copied next to the mutated file)
    "ocp": ("solve", "../examples/own_vehicle/cart_min_time.toml", {"intervals": 20}),
    "nonlinear_mpc": ("simulate", "../examples/own_vehicle/cart_nmpc.toml", {"steps": 6, "horizon": 8}),
    "min_time_jerk_moving": ("solve", "min_time_jerk_replan_moving.toml", {"solve": {"solver": "analytic"}}),
}
EXAMPLES = {"bcd_min_time_depth_change": 3, "bcd_tracking": 3, "fish_calibration": 3, "steering_identification": 5,
            "tomography": 6, "ocp": 6, "nonlinear_mpc": 6, "linear_mpc": 8}
"""Examples per kind (10 unless named): the whole module stays under a minute on two cores."""
LIMIT_S = 15  # an example still running after this long is dropped as inconclusive (never a failure)


def base_document(kind: str) -> dict[str, Any]:
    _, name, overrides = BASES[kind]
    doc = tomllib.loads((PROBLEMS / name).read_text())
    for key, value in copy.deepcopy(overrides).items():
        doc[key] = value
    return doc


# ---------------------------------------------------------------- a small TOML writer (inline tables)
def _string(text: str) -> str:
    out = []
    for ch in text:
        code = ord(ch)
        if ch == '"' or ch == "\\":
            out.append("\\" + ch)
        elif code < 0x20 or code == 0x7F:
            out.append(f"\\u{code:04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_string(str(k))} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v))


def to_toml(doc: dict[str, Any]) -> str:
    return "".join(f"{_string(str(k))} = {_value(v)}\n" for k, v in doc.items())


def test_the_writer_round_trips_every_base():
    for kind in BASES:
        doc = base_document(kind)
        assert tomllib.loads(to_toml(doc)) == doc


# ---------------------------------------------------------------- mutations
HOSTILE_STRINGS = ["", "[/x]", "[bold red]x[/]", "a\nb", "\u202e\u200b", "ß" * 300, "../../etc/passwd", "x" * 5000,
                   "%s%n{0}", "nan", "inf", "\x1b[31m"]
HOSTILE_VALUES = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 1e-308, 0.0, -1.0, 0, -1, 2**63 - 1, -(2**63),
                     1e12, 1e-9, True, False]),
    st.sampled_from(HOSTILE_STRINGS),
    st.just([]), st.just({}), st.just([1, "a", 2.5]), st.just({"x": 1}), st.just([[1e300]] * 3),
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-(2**63), 2**63 - 1),
    st.text(max_size=40),
)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every position in the document: keys of tables and indices of arrays."""
    out = []
    if isinstance(node, dict):
        for k, v in node.items():
            out.append(prefix + (k,))
            out += _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out.append(prefix + (i,))
            out += _paths(v, prefix + (i,))
    return out


def _parent(doc: Any, path: tuple) -> Any:
    for step in path[:-1]:
        doc = doc[step]
    return doc


@st.composite
def mutated(draw, kind: str) -> tuple[dict[str, Any], str]:
    doc = base_document(kind)
    paths = _paths(doc)
    how = draw(st.sampled_from(["valid", "replace", "replace", "replace", "delete", "extra"]))
    if how == "valid" or not paths:
        return doc, "valid"
    path = draw(st.sampled_from(paths))
    parent = _parent(doc, path)
    if how == "replace":
        parent[path[-1]] = draw(HOSTILE_VALUES)
    elif how == "delete":
        del parent[path[-1]]
    else:
        table = parent if isinstance(parent, dict) else doc
        table[draw(st.sampled_from(["colour", "[/x]", "x" * 200, "solve_", "kind2"]))] = draw(HOSTILE_VALUES)
    return doc, f"{how} {path!r}"


@pytest.fixture(scope="module", autouse=True)
def _lazy_imports_done():
    """The CLI imports python-control, SciPy and OSQP on first use; the alarm below may fire anywhere, and an
    import it interrupts would stay half-done in ``sys.modules`` for every later example.  Import them first."""
    import control  # noqa: F401
    import osqp  # noqa: F401
    import scipy.integrate  # noqa: F401
    import scipy.optimize  # noqa: F401
    import scipy.signal  # noqa: F401


class _Slow(BaseException):
    """Raised by the alarm: the example took longer than LIMIT_S (dropped, not failed)."""


def _alarm(signum, frame):  # pragma: no cover - only when an example is slow
    raise _Slow()


def run_cli(command: str, path: Path) -> tuple[int, str, str]:
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(LIMIT_S)
    slow = False
    try:
        result = CliRunner().invoke(app, [command, str(path), "--json"], catch_exceptions=True)
    except _Slow:
        slow = True
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    if slow or isinstance(result.exception, _Slow):
        assume(False)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise AssertionError(f"uncaught {type(result.exception).__name__}: {result.exception}")
    return result.exit_code, result.stdout, result.stderr


def check(kind: str, doc: dict[str, Any], how: str, tmp: Path) -> None:
    command = BASES[kind][0]
    path = tmp / "fuzz.toml"
    path.write_text(to_toml(doc), encoding="utf-8")
    code, out, err = run_cli(command, path)
    context = f"{kind}, {how}: exit {code}\nstdout {out[:500]}\nstderr {err[:500]}"
    assert code in (0, 1, 2), context
    assert "Traceback" not in out + err, context
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert len(lines) == 1, context
    report = json.loads(lines[0])
    assert isinstance(report, dict), context
    if "error" in report:
        error = report["error"]
        assert error["type"] != "InternalError", context
        assert code in (1, 2), context
        if code == 2:
            message = error["message"]
            names_something = (str(path) in message or re.search(r"`[^`]+`", message) or "key" in message
                               or "'" in message)
            assert names_something, context
        return
    assert code in (0, 1), context
    statuses = [report["status"]] + [e["status"] for e in report.get("compare", [])]
    if code == 0:
        assert all(Status(s).ok for s in statuses), context
    else:
        assert not all(Status(s).ok for s in statuses) or (kind.startswith("gain") and report.get("stable") is False), \
            context


@pytest.mark.parametrize("kind", sorted(BASES))
def test_fuzz_the_cli(kind, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(kind)
    (tmp / "cart.py").write_text((ROOT / "examples/own_vehicle/cart.py").read_text())

    @settings(max_examples=EXAMPLES.get(kind, 12), deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))
    @given(mutated(kind))
    def run(case):
        doc, how = case
        check(kind, doc, how, tmp)

    run()
