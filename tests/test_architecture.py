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
    for command in ("solve", "gains", "simulate", "sweep"):
        assert command in out.stdout


# Public names of the packages of the earlier layout (their __all__ on 2026-12-14).  The five application
# problems that fishocp.problems re-exported live in fishocp.applications now (and stay fishocp.<Name>).
LEGACY_NAMES = {
    'fishocp.models': ['AHCGains', 'BCD', 'BCDParams', 'DSC', 'DSCDesign', 'Damping', 'Fish2D', 'Fish2DParams', 'Fish3D', 'Fish3DParams', 'FlowFish', 'FlowFishParams', 'Model', 'NomotoModel', 'TravellingWave', 'TripleIntegrator', 'compare_with_eq_3_31', 'design_dsc', 'distortion_table', 'relative_angle', 'rk4_step'],
    'fishocp.sim': ['Method', 'PositionSensor', 'Simulation', 'as_generator', 'channels', 'heading_from_positions', 'simulate', 'simulate_batch', 'step_function'],
    'fishocp.control': ['AHC', 'CostRiseTrigger', 'EventTriggeredMPC', 'EventTriggeredMPCLoop', 'MPCController', 'MPCPlan', 'OSFC', 'PETC', 'PETCGains', 'PID', 'PIDGains', 'PeriodicTrigger', 'StateErrorTrigger', 'StepResult', 'TriggerKind'],
    'fishocp.depth': ['BCDTracking', 'DepthNMPC', 'NMPCStep', 'PDAGains', 'PDATracker', 'PlanKind', 'TrackingController'],
    'fishocp.sysid': ['IdentificationResiduals', 'MoespFit', 'MoespOptions', 'SteeringIdentification', 'SteeringIdentificationSolution', 'moesp', 'moesp_fit', 'simulate_mse'],
    'fishocp.tomography': ['Fan', 'FishVehicle', 'FlowField', 'FlowSpec', 'Grid', 'GriddedField', 'KaczmarzOptions', 'OsqpOptions', 'ParticleVehicle', 'RadialField', 'Scenario', 'Tomography', 'TomographyGrid', 'TomographyResiduals', 'TomographySolution', 'Trajectory', 'Traversal', 'UniformField', 'VehicleKind', 'VortexField', 'integration_error'],
    'fishocp.problems': ['ContinuousPoles', 'ContinuousSpec', 'GainAnalysis', 'GainSet', 'GainSynthesis', 'Kalman', 'LQR', 'MinTimeBatch', 'MinTimeJerk', 'MinTimeOCP', 'NoiseEntry', 'Poles', 'Problem', 'analyse_gains'],
    'fishocp.solvers': ['Backend', 'Profile', 'backends_for', 'register_backend', 'resolve'],
    'fishocp.io': ['CompareSpec', 'ProblemFile', 'from_mapping', 'load', 'problem_kinds', 'read_problem_file', 'read_toml', 'register_kind'],
}


@pytest.mark.parametrize("module", sorted(LEGACY_NAMES))
def test_names_of_the_earlier_packages_still_resolve(module):
    """Every name the earlier packages exported is still an attribute of the same import path."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        imported = importlib.import_module(module)
    assert [n for n in LEGACY_NAMES[module] if not hasattr(imported, n)] == []
