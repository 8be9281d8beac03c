"""The example specs of the baselines run end to end (reduced to one or two trials)."""

from __future__ import annotations

from pathlib import Path

from sensorsched._internal.experiment import run
from sensorsched._internal.spec import load_spec

ROOT = Path(__file__).resolve().parents[2]


def _exact(rows, objective="spectral-radius"):
    return {(int(r["trial"]), r["scheduler"], r["plan_objective"]): float(r["value"]) for r in rows
            if r["evaluator"] == "exact" and r["objective"] == objective}


def test_baselines_spec(tmp_path):
    spec = load_spec(ROOT / "specs/examples/baselines.yaml", trials=1, overrides=["executor=serial"])
    res = run(spec, out=tmp_path / "b", progress=False)
    labels = {r["scheduler"] for r in res.rows}
    assert labels == {"constant", "first-order", "knockdown", "periodic-riccati"}
    assert {r["evaluator"] for r in res.rows} == {"simulate", "exact"}
    assert {r["objective"] for r in res.rows} == {"spectral-radius", "trace", "log-det"}
    ex = _exact(res.rows)
    # first-order is constant speed here (every region holds a sample at 30 m/s)
    assert ex[0, "first-order", "spectral-radius"] == ex[0, "constant", "spectral-radius"]
    assert ex[0, "periodic-riccati", "spectral-radius"] <= ex[0, "knockdown", "spectral-radius"] * (1 + 1e-12)
    for name in ("trace", "log-det"):
        e = _exact(res.rows, name)
        kd = e[0, "knockdown", name]
        assert e[0, "periodic-riccati", name] <= kd + 1e-12 * abs(kd)


def test_correlated_spec(tmp_path):
    spec = load_spec(ROOT / "specs/examples/correlated.yaml", trials=2, overrides=["executor=serial"])
    res = run(spec, out=tmp_path / "c", progress=False)
    ex = _exact(res.rows)
    for t in range(2):
        kd = ex[t, "knockdown", "spectral-radius"]
        assert ex[t, "periodic-riccati", "spectral-radius"] <= kd * (1 + 1e-12)
    rec = res.records[0]
    W = rec.W
    assert len(W) == 6 and len(W[0]) == 6  # a full, correlated W
