"""The plugin guide's "Going further" files work: a scheduler scoring candidates with the exact evaluator
and reusing a built-in, and a process model whose file parameter resolves against the spec file."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import sensorsched
from sensorsched._internal.registry import Registry
from sensorsched.evaluate import steady_state
from sensorsched.testing import check_process, check_scheduler, tiny_problem

ROOT = Path(__file__).resolve().parents[1]
FURTHER = ROOT / "docs" / "examples" / "going-further"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"going_further_{name}", FURTHER / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_the_scored_scheduler_keeps_the_best_candidate_by_the_exact_steady_state():
    ScoredSlowdown = _load("scored").ScoredSlowdown
    check_scheduler(ScoredSlowdown(segments=50))
    problem = tiny_problem()
    obj = sensorsched.objective("spectral-radius")
    s = ScoredSlowdown(segments=50)
    chosen = float(steady_state(problem, s.plan(problem, obj).profile, [obj]).values[0])
    constant = sensorsched.component("scheduler", "constant", segments=50).plan(problem, obj)
    assert chosen <= float(steady_state(problem, constant.profile, [obj]).values[0])


def test_a_file_parameter_resolves_against_the_spec_file(tmp_path, monkeypatch):
    Surveyed = _load("surveyed").Surveyed
    (tmp_path / "survey").mkdir()
    (tmp_path / "survey" / "variances.txt").write_text("0.9\n0.2\n0.5\n")
    check_process(Surveyed(table=tmp_path / "survey" / "variances.txt"), n=3)
    reg = Registry()
    reg.load_entry_points()
    reg._add("process", Surveyed, "tests", ())
    import sensorsched._internal.registry as registry_module

    monkeypatch.setattr(registry_module, "_DEFAULT", reg)
    spec_file = tmp_path / "surveyed.yaml"
    raw = yaml.safe_load((ROOT / "specs/examples/constant.yaml").read_text())
    raw["scenario"]["points"] = {"count": 3}
    raw["scenario"]["process"] = {"type": "surveyed", "table": "survey/variances.txt"}
    raw["trials"] = 1
    spec_file.write_text(yaml.safe_dump(raw))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # the working directory is not the spec's
    spec = sensorsched.load_spec(spec_file)
    assert spec.scenario.process["table"] == str(tmp_path / "survey" / "variances.txt")
    point = sensorsched.resolve(spec).points[0]
    assert np.allclose(point.problem(0).W, [0.9, 0.2, 0.5])
    bad = tmp_path / "bad.yaml"
    raw["scenario"]["process"]["table"] = "survey/missing.txt"
    bad.write_text(yaml.safe_dump(raw))
    with pytest.raises(sensorsched.SpecError, match=r"scenario.process.table: cannot read .*missing.txt"):
        sensorsched.resolve(sensorsched.load_spec(bad))


def test_the_burst_fault_loses_its_long_run_share_in_bursts_of_the_stated_length():
    BurstLoss = _load("burst").BurstLoss
    model = BurstLoss(p_bad=0.05, p_good=0.25)
    lost = model.realise(np.arange(200_000.0), 1, np.random.default_rng(3)).lost[0]
    assert lost.mean() == pytest.approx(model.severity(), rel=0.05)  # p_bad / (p_bad + p_good) = 1/6
    starts = np.flatnonzero(np.diff(lost.astype(int)) == 1)
    ends = np.flatnonzero(np.diff(lost.astype(int)) == -1)
    lengths = ends[ends > starts[0]][: starts.size - 1] - starts[: starts.size - 1]
    assert lengths.mean() == pytest.approx(1 / 0.25, rel=0.05)
    with pytest.raises(sensorsched.ParameterError, match="p_good"):
        BurstLoss(p_good=0.0)


def test_the_hover_policy_flies_within_the_limits_and_beats_constant_speed():
    from sensorsched.evaluate import simulate, simulate_policy

    HoverUntilScheduler = _load("hover").HoverUntilScheduler
    problem = tiny_problem()
    obj = sensorsched.objective("spectral-radius")
    schedule = HoverUntilScheduler(segments=50, level=0.5).plan(problem, obj)
    res, runs = simulate_policy(problem, schedule, initial_positions=[0.0, 50.0], duration=600.0, window=150.0,
                                objectives=[obj])
    for run in runs:
        v = run.motion[0].v
        assert v.min() >= problem.v_min - 1e-12 and v.max() <= problem.v_max + 1e-12
    constant = sensorsched.component("scheduler", "constant", segments=50).plan(problem, obj)
    flat = simulate(problem, constant, initial_positions=[0.0, 50.0], duration=600.0, window=150.0, objectives=[obj])
    assert np.all(res.values < flat.values)
