"""The Python API a notebook user meets: names anywhere, scenarios from plain data, results that fit pandas."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import sensorsched
from sensorsched import ScenarioError, SpecError

SQUARE = {"type": "polygon", "waypoints": [[0, 0], [200, 0], [200, 200], [0, 200]]}


def _square_scenario(**kw):
    return sensorsched.Scenario.from_points(SQUARE, {"type": "disk", "radius": 12.0},
                                            points=[[50, 3], [200, 120], [100, 195], [0, 60]],
                                            W=[0.9, 0.2, 0.5, 0.05], **kw)


def test_a_scenario_from_plain_data_has_the_geometry_of_its_points():
    sc = _square_scenario()
    p = sc.problem
    assert p.N == 4 and p.length == pytest.approx(800.0)
    # a point 3 m off the bottom edge at x = 50 is seen while the vehicle is within sqrt(12^2 - 3^2) m of x = 50
    (iv,) = p.points[0].intervals
    half = np.sqrt(12.0**2 - 3.0**2)
    assert iv.start == pytest.approx(50 - half, abs=1e-6) and iv.end == pytest.approx(50 + half, abs=1e-6)
    assert np.allclose(p.W, [0.9, 0.2, 0.5, 0.05]) and np.allclose(p.V, 10.0)


def test_from_points_refuses_a_point_never_seen_naming_it():
    with pytest.raises(ScenarioError, match=r"points\[1\]: no position on the path"):
        sensorsched.Scenario.from_points(SQUARE, {"type": "disk", "radius": 12.0}, points=[[50, 3], [100, 100]])


def test_any_scheduler_runs_on_it_with_objectives_by_name():
    sc = _square_scenario()
    kd = sc.plan("knockdown", "trace")
    assert kd.bounds["trace"] > 0
    res = sensorsched.simulate(sc, kd, objectives=["trace", "logdet"], initial_positions=[0.0, 10.0])
    assert res.values.shape == (2, 2)
    assert np.all(res.values[:, 0] <= kd.bounds["trace"] * (1 + 1e-9))  # the bound holds in the time domain
    exact = sensorsched.steady_state(sc, kd, "trace")
    assert float(np.ravel(exact.values)[0]) <= kd.bounds["trace"] * (1 + 1e-9)
    # a Scenario plans a Scheduler object too, by the objective's name: what its own plan gives on the problem
    const = sensorsched.component("scheduler", "constant", segments=40)
    a = sc.plan(const, "trace")
    b = const.plan(sc.problem, sensorsched.objective("trace"))
    assert np.array_equal(a.alpha, b.alpha)


def test_an_alias_listed_beside_its_objective_is_refused():
    raw = sensorsched.load_spec("specs/examples/constant.yaml").model_dump(mode="json")
    raw["objectives"] = ["log-det", "logdet"]
    with pytest.raises(SpecError, match=r"objectives\[1\]: 'logdet' is 'log-det', already listed as objectives\[0\]"):
        sensorsched.resolve(sensorsched.load_spec(raw))


def test_an_initial_position_off_the_path_is_refused():
    spec = sensorsched.load_spec("specs/examples/constant.yaml", overrides=["evaluation.initial_positions=[0, 4000]"])
    with pytest.raises(SpecError, match=r"evaluation.initial_positions\[1\]: 4000 m is not on the path.*500 m long"):
        sensorsched.resolve(spec)


def test_to_pandas_has_a_numeric_column_per_swept_key(tmp_path):
    spec = sensorsched.load_spec("specs/examples/constant.yaml", trials=2,
                                 overrides=["sweep.vehicle.v_max=[10, 20]", "evaluation.initial_positions=[0]"])
    res = sensorsched.run(spec, out=tmp_path / "o", executor="serial", progress=False)
    df = res.to_pandas()
    assert list(df.columns[:3]) == ["sweep", "vehicle.v_max", "trial"]
    assert df["vehicle.v_max"].dtype.kind in "if" and sorted(df["vehicle.v_max"].unique()) == [10, 20]
    assert df["value"].dtype.kind == "f"
    # the table a user wrote by hand: median per swept value
    med = df.groupby("vehicle.v_max")["value"].median()
    assert isinstance(med, pd.Series) and med.index.tolist() == [10, 20]
    loaded = sensorsched.load_results(tmp_path / "o")
    assert loaded.to_pandas().equals(df)
    html = loaded._repr_html_()
    assert "<table" in html and html.count("<tr>") == len(loaded.summary_rows()) + 1
