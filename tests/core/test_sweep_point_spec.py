"""A sweep value is set on the typed spec (spec.with_values): the same spec, and the same error, as the
spec dumped, patched and parsed again (the reference below), without parsing the spec again."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest

from sensorsched._internal.spec import apply_override, load_spec, parse_spec, sweep_overrides, with_values
from sensorsched.errors import SpecError

ROOT = Path(__file__).resolve().parents[2]
SPECS = sorted((ROOT / "specs").rglob("*.yaml"))


def _reparsed(spec, settings, label, source):
    """The reference: dump the spec, set the values in the raw mapping, parse it again."""
    raw = spec.model_dump(mode="json")
    raw["sweep"] = {}
    for k, v in settings:
        apply_override(raw, k, copy.deepcopy(v), source=f"{source}: sweep")
    return parse_spec(raw, source=f"{source} (sweep {label})")


def _outcome(make):
    try:
        s = make()
    except SpecError as e:
        return "error", str(e)
    return "spec", repr(s), s.model_dump(), s.source


def _same(spec, settings, label="L", source="s.yaml"):
    typed = _outcome(lambda: with_values(spec, settings, source=source, label=label))
    assert typed == _outcome(lambda: _reparsed(spec, settings, label, source)), settings
    return typed[0]


@pytest.mark.parametrize("path", [p for p in SPECS if "sweep" in p.read_text()], ids=lambda p: p.stem)
def test_every_sweep_point_of_every_spec(path):
    spec = load_spec(path)
    for label, settings in sweep_overrides(spec):
        if settings:
            assert _same(spec, settings, label, str(path)) == "spec"


CASES = [
    [("vehicle.v_max", 50)], [("vehicle.v_max", -1)], [("vehicle.v_max", 0.05)], [("vehicle.v_max", 1e300)],
    [("vehicle.v_max", "fast")], [("vehicle", {"v_max": 10})], [("vehicle", {"v_maks": 10})], [("points.count", 7)],
    [("points.count", 0)], [("schedulers[0].segments", 33)], [("schedulers[9].segments", 33)],
    [("objectives", ["trace"])], [("objectives", [])], [("evaluation.duration", 100)], [("evaluation.window", 1000)],
    [("sensor.V", [1, 2])], [("sensor.V", 0)], [("path.perimeter", 300)], [("scenario.path.perimeter", 300.0)],
    [("vehicles[0].v_max", 3)], [("team.count", 2)], [("team", {"count": 3})], [("seed", 5)],
    [("evaluation.initial_covariance", {"W": 3})], [("evaluation.initial_covariance", "X")],
    [("points.explicit[0].position", 3)], [("vehicle.a_max", None)], [("vehicle.a_max", 2)],
    [("vehicle.nothing", 2)], [("nothing", 2)], [("evaluation.method", ["simulate", "exact"])],
    [("sensor.rate", float("nan"))], [("sensor.rate", float("inf"))], [("points", {"explicit": [{"position": 1.0}]})],
    [("vehicle.v_max", 5), ("vehicle.v_min", 1)], [("evaluation.faults", [{"type": "dropout", "p": 0.1}])],
    [("evaluation.initial_positions[0]", 3)], [("overlap", "sometimes")], [("schedulers[0]", {"type": "constant"})],
    [("evaluation.objectives[0]", "trace")], [("points.explicit", [{"xy": [1, 2]}, {"position": 3}])],
]


@pytest.mark.parametrize("settings", CASES, ids=lambda c: ",".join(k for k, _ in c))
def test_values_and_errors_of_one_vehicle(settings):
    _same(load_spec(ROOT / "specs/examples/nominal.yaml"), settings)


@pytest.mark.parametrize("settings", [[("vehicles[0].v_max", 3)], [("vehicles[1].path.perimeter", 3)],
                                      [("vehicles[5].v_max", 3)], [("vehicles[0].v_min", 100)],
                                      [("vehicles", [{}, {}])], [("team.count", 2)]])
def test_values_and_errors_of_a_team(settings):
    _same(load_spec(ROOT / "specs/examples/field-team.yaml"), settings)


def test_errors_name_the_sweep_point_and_the_field():
    spec = load_spec(ROOT / "specs/examples/nominal.yaml")
    with pytest.raises(SpecError, match=r"^s\.yaml \(sweep v=-1\): scenario\.vehicle\.v_max: Input should be greater"):
        with_values(spec, [("vehicle.v_max", -1)], source="s.yaml", label="v=-1")
    with pytest.raises(SpecError, match=r"^s\.yaml: sweep: schedulers\[7\]: index out of range$"):
        with_values(spec, [("schedulers[7].segments", 3)], source="s.yaml", label="x")
