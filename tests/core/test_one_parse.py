"""One parse and one resolve per command: counters patched into parse_spec and resolve (every module that
holds them), for `run` with a sweep and --report, and for `report`, `verify` and `export` of its folder."""

from __future__ import annotations

import sys
from collections import Counter
from pathlib import Path

import pytest

from sensorsched._internal import resolve as resolve_module
from sensorsched._internal import spec as spec_module
from sensorsched._internal.cli import main

ROOT = Path(__file__).resolve().parents[2]
SWEEP = ["--set", "sweep={vehicle.v_max: [20, 25, 30, 35]}", "--set", "evaluation.duration=300",
         "--set", "evaluation.window=100"]


@pytest.fixture
def counts(monkeypatch):
    """Calls of parse_spec and resolve, and components built by kind, from now on."""
    got: Counter = Counter()
    originals = {"parse": spec_module.parse_spec, "resolve": resolve_module.resolve}
    instantiate = resolve_module._instantiate

    def counted(name):
        def call(*a, **kw):
            got[name] += 1
            return originals[name](*a, **kw)
        return call

    wrappers = {f: counted(name) for name, f in originals.items()}
    for mod in [m for n, m in list(sys.modules.items()) if n.startswith("sensorsched") and m is not None]:
        for attr, value in list(vars(mod).items()):
            if callable(value) and value in wrappers:  # `from .spec import parse_spec` bindings too
                monkeypatch.setattr(mod, attr, wrappers[value])

    def built(cls, params, **kw):
        got[f"build:{cls.kind}"] += 1
        return instantiate(cls, params, **kw)

    monkeypatch.setattr(resolve_module, "_instantiate", built)
    return got


NOMINAL = ROOT / "specs/examples/nominal.yaml"


@pytest.mark.slow
def test_run_with_a_sweep_and_report_parses_and_resolves_once(tmp_path, counts):
    out = tmp_path / "out"
    code = main(["run", str(NOMINAL), "--out", str(out), "--trials", "2", "--executor", "serial",
                 "--no-progress", "--report", "-q", *SWEEP])
    assert code == 0 and (out / "report" / "index.html").exists() and (out / "report" / "scenario.png").exists()
    assert counts["parse"] == 1 and counts["resolve"] == 1, counts
    # a sweep over the vehicle's limit changes no component: each is built once for the 4 sweep points
    schedulers = len(spec_module.load_spec(NOMINAL).schedulers)
    assert {k: v for k, v in counts.items() if k.startswith("build:")} == {
        "build:path": 1, "build:footprint": 1, "build:process": 1, "build:scheduler": schedulers,
        "build:evaluator": 1}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("one-parse")
    out = tmp / "out"
    assert main(["run", str(NOMINAL), "--out", str(out), "--trials", "2", "--executor", "serial",
                 "--no-progress", "-q", *SWEEP]) == 0
    return out


@pytest.mark.parametrize(("command", "resolves"), [pytest.param("report", 1, marks=pytest.mark.slow), ("verify", 0),
                                                   ("export", 1)])
def test_report_verify_and_export_parse_the_resolved_spec_once(finished, counts, command, resolves):
    assert main([command, str(finished), "-q"]) == 0
    # report and export build the components (to draw and to export the path) once; verify builds none
    assert counts["parse"] == 1 and counts["resolve"] == resolves, counts
    assert counts["build:path"] == resolves, counts


def test_workers_receive_sweep_points_without_the_spec():
    """What a worker unpickles: the sweep points' typed settings and built components; no Spec (nor any
    other model of spec.py but the scenario and evaluation sections), so no worker reads the spec."""
    import pickle

    from sensorsched._internal.resolve import PointSettings, resolve
    from sensorsched._internal.spec import EvaluationSpec, ScenarioSpec, load_spec
    from sensorsched._internal.trial import experiment_payload

    spec = load_spec(ROOT / "specs/examples/constant.yaml", overrides=SWEEP[1::2])
    experiment = resolve(spec)
    seen: set[tuple[str, str]] = set()

    class Recording(pickle.Unpickler):
        def find_class(self, module, name):
            seen.add((module, name))
            return super().find_class(module, name)

    import io

    points = Recording(io.BytesIO(experiment_payload(experiment)[1])).load()
    assert [p.label for p in points] == [p.label for p in experiment.points]
    assert all(isinstance(p.settings, PointSettings) for p in points)
    assert [p.settings.scenario.vehicle.v_max for p in points] == [20, 25, 30, 35]
    from_spec = {name for module, name in seen if module == "sensorsched._internal.spec"}
    assert "Spec" not in from_spec and from_spec <= {"ScenarioSpec", "EvaluationSpec", "PointsSpec", "SensorSpec",
                                                     "VehicleSpec", "TeamSpec", "TeamVehicleSpec", "PointSpec",
                                                     "ScaledW"}
    assert {ScenarioSpec.__name__, EvaluationSpec.__name__} <= from_spec
    assert [s.scenario.vehicle.v_max for s in experiment.point_specs] == [20, 25, 30, 35]
