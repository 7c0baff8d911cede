"""The package's layering, its light start-up, the legacy module paths and the installed console script."""
from __future__ import annotations

import importlib
import json
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_layers_contract_holds():
    """`lint-imports` with the contracts of pyproject.toml: no upward import, no cycle between layers."""
    from importlinter.cli import lint_imports

    assert lint_imports(config_filename=str(ROOT / "pyproject.toml"), no_cache=True, no_logo=True) == 0


def test_every_package_is_in_a_layer():
    """The layers contract is exhaustive: it names every subpackage and top-level module of fishocp."""
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    contract = next(c for c in config["tool"]["importlinter"]["contracts"] if c["type"] == "layers")
    named = {m.strip() for layer in contract["layers"] for m in layer.replace(":", "|").split("|")}
    present = {p.stem if p.is_file() else p.name for p in (ROOT / "fishocp").iterdir()
               if (p.is_dir() and (p / "__init__.py").exists()) or (p.suffix == ".py" and p.stem != "__init__")}
    assert contract["exhaustive"] is True
    assert present == named


@pytest.mark.cli
def test_import_is_light():
    """`import fishocp` loads neither python-control, scipy.optimize, matplotlib, rich nor typer."""
    code = ("import sys, json, fishocp; heavy = ('control', 'scipy.optimize', 'matplotlib', 'rich', 'typer'); "
            "print(json.dumps(sorted({m.split('.')[0] if not m.startswith('scipy') else 'scipy.optimize' "
            "for m in sys.modules if m.startswith(heavy) and (not m.startswith('scipy') or m.startswith('scipy.optimize'))})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert json.loads(out.stdout) == []


def test_public_names_resolve():
    """Every name of ``fishocp.__all__`` resolves (lazily) to an object."""
    import fishocp

    missing = [name for name in fishocp.__all__ if getattr(fishocp, name, None) is None]
    assert missing == []


@pytest.mark.parametrize("old, new", [
    ("fishocp.depth", "fishocp.applications.bcd"),
    ("fishocp.solvers.nlp", "fishocp.methods.nlp"),
    ("fishocp.synthesis.lti", "fishocp.methods.lti.model"),
    ("fishocp.problems.bcd_depth", "fishocp.applications.bcd.depth_change"),
    ("fishocp.control.loop", "fishocp.applications.steering.loop"),
])
def test_legacy_module_paths_alias_the_new_modules(old, new):
    """Old module paths still import, warn, and give the very module of the new layout (with its own spec)."""
    sys.modules.pop(old, None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        module = importlib.import_module(old)
    assert module is importlib.import_module(new)
    assert module.__spec__.name == new
    assert any(issubclass(w.category, DeprecationWarning) and new in str(w.message) for w in caught)


@pytest.mark.cli
def test_installed_console_script_smoke():
    """The console script installed by ``pip install -e .`` starts and lists its commands."""
    exe = shutil.which("fishocp") or str(Path(sys.executable).parent / "fishocp")
    if not Path(exe).exists():
        pytest.skip("the fishocp console script is not installed in this environment")
    out = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0
    for command in ("solve", "gains", "simulate"):
        assert command in out.stdout
