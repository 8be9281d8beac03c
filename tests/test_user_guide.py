"""docs/user-guide.md documents every field of the spec schema."""

from __future__ import annotations

import re
from pathlib import Path

from sensorsched._internal import spec as S

ROOT = Path(__file__).resolve().parents[1]


def _code_words() -> set[str]:
    text = (ROOT / "docs/user-guide.md").read_text()
    return {w for span in re.findall(r"`([^`]+)`", text) for w in re.findall(r"[A-Za-z_][\w.-]*", span)}


def test_every_spec_field_is_documented():
    words = _code_words()
    models = [S.Spec, S.ScenarioSpec, S.PointsSpec, S.PointSpec, S.SensorSpec, S.VehicleSpec, S.EvaluationSpec]
    missing = [f"{m.__name__}.{f}" for m in models for f in m.model_fields if f not in words]
    assert not missing, missing


def test_every_registered_component_is_named(registry):
    words = _code_words()
    for kind in ("path", "footprint", "process"):
        for name in registry.names(kind):
            assert name in words, (kind, name)
