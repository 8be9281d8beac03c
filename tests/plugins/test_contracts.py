"""Every built-in component passes every conformance check, built through the registry as a spec would.

One test case per (component, check), with ids like ``knockdown(lp='pulp')-scheduler:bound-holds``. A
built-in that fails a check is listed in EXPECTED_FAILURES with the reason (and reported), not changed
here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sensorsched import get_registry
from sensorsched.testing import parametrize_with_checks, tiny_problem
from sensorsched.testing._core import describe

# A 100 m x 80 m block with a spur to E (a dead end) and a diagonal shortcut A-C.
NODES = {"A": (0.0, 0.0), "B": (100.0, 0.0), "C": (100.0, 80.0), "D": (0.0, 80.0), "E": (150.0, 0.0)}
EDGES = (("A", "B"), ("B", "C"), ("C", "D"), ("D", "A"), ("B", "E"), ("A", "C"))
PENTAGON = ((0.0, 0.0), (100.0, 0.0), (120.0, 60.0), (50.0, 90.0), (-20.0, 50.0))
FIELD = str(Path(__file__).resolve().parents[2] / "specs/examples/data/field.geojson")
FULL_W = [[1.0, 0.2, 0.0, 0.1, 0.0], [0.2, 0.8, 0.1, 0.0, 0.0], [0.0, 0.1, 0.5, 0.0, 0.0],
          [0.1, 0.0, 0.0, 0.4, 0.05], [0.0, 0.0, 0.0, 0.05, 0.3]]

#: (kind, registered name, parameters) of every built-in component configuration checked.
BUILT_INS: list[tuple[str, str, dict[str, Any]]] = [
    ("path", "circle", {}),
    ("path", "circle", {"perimeter": 120.0, "center": (5.0, -3.0)}),
    ("path", "polygon", {"waypoints": PENTAGON}),
    ("path", "polygon", {"waypoints": ((0.0, 0.0), (1000.0, 0.0), (1000.0, 1000.0), (0.0, 1000.0))}),
    ("path", "spline", {"waypoints": PENTAGON}),
    ("path", "spline", {"waypoints": ((0.0, 0.0), (300.0, 0.0), (300.0, 20.0), (0.0, 20.0))}),
    ("path", "graph-tour", {"nodes": NODES, "edges": EDGES}),
    ("path", "graph-tour", {"nodes": NODES, "edges": EDGES, "visit": ("A", "C", "E"), "reverse": True}),
    ("path", "geojson", {"file": FIELD, "feature": "headland-route"}),
    ("path", "geojson", {"file": FIELD, "feature": "field", "reverse": True}),
    ("path", "polygon", {"waypoints": PENTAGON, "turn_radius": 12.0}),
    ("path", "graph-tour", {"nodes": NODES, "edges": EDGES, "visit": ("A", "B", "C", "D"), "turn_radius": 5.0}),
    ("path", "geojson", {"file": FIELD, "feature": "headland-route", "turn_radius": 8.0}),
    ("footprint", "camera-rectangle", {"along": 30.0, "across": 17.32}),
    ("footprint", "camera-rectangle", {"altitude": 15.0, "half_fov_along_deg": 45.0, "half_fov_across_deg": 30.0,
                                       "yaw_deg": -120.0}),
    ("footprint", "camera-rectangle", {"along": 30.0, "across": 10.0, "orientation": "axes", "yaw_deg": 20.0}),
    ("footprint", "disk", {}),
    ("footprint", "range-bearing", {}),
    ("footprint", "range-bearing", {"range": 40.0, "half_bearing_deg": 10.0, "bearing_offset_deg": 90.0}),
    ("footprint", "range-bearing", {"range": 25.0, "half_bearing_deg": 180.0}),
    ("process", "wiener", {}),
    ("process", "wiener", {"variance": 0.5}),
    ("process", "wiener", {"variance": [0.9, 0.0, 0.5, 0.05, 0.3]}),
    ("process", "wiener", {"variance": FULL_W, "nugget": 0.01}),
    ("process", "wiener", {"correlation_length": 60.0, "nugget": 0.01}),
    ("process", "wiener", {"correlation_length": 60.0, "distance": "euclidean", "low": 0.2, "high": 0.9}),
    ("process", "ornstein-uhlenbeck", {}),
    ("process", "ornstein-uhlenbeck", {"tau": 60.0, "variance": [0.5, 1.0, 0.0, 2.0, 0.1]}),
    ("process", "ornstein-uhlenbeck", {"tau_low": 10.0, "tau_high": 600.0, "W": 0.4}),
    ("process", "ornstein-uhlenbeck", {"tau": 120.0, "diffusion": 0.02, "diffusion_length": 100.0}),
    ("process", "gaussian-field", {}),
    ("process", "gaussian-field", {"time_constant": 30.0, "length_scale": 15.0, "distance": "euclidean"}),
    ("objective", "spectral-radius", {}),
    ("objective", "trace", {}),
    ("objective", "log-det", {}),
    ("scheduler", "constant", {}),
    ("scheduler", "constant", {"segments": 7}),
    ("scheduler", "first-order", {}),
    ("scheduler", "first-order", {"form": "published", "noise": "V", "method": "pulp", "solver": "highs"}),
    ("scheduler", "knockdown", {}),
    ("scheduler", "knockdown", {"lp": "pulp", "solver": "cbc", "segments": 120}),
    ("scheduler", "knockdown", {"gap": "published-2019", "max_depth": 6}),
    ("scheduler", "periodic-riccati", {}),
    ("scheduler", "coordinated", {}),
    ("scheduler", "coordinated", {"max_evaluations": 20, "start_steps": 2}),
    ("scheduler", "knockdown", {"accelerate": False}),
    ("scheduler", "threshold-policy", {}),
    ("scheduler", "threshold-policy", {"max_extra": 0, "slack": 0.1}),
]

#: Known failures of built-ins: {(describe(component), check id): reason}. Empty: every built-in passes.
EXPECTED_FAILURES: dict[tuple[str, str], str] = {}


def build(kind: str, name: str, params: dict[str, Any]) -> Any:
    return get_registry().get(kind, name)(**params)


COMPONENTS = [build(kind, name, params) for kind, name, params in BUILT_INS]
SCHEDULERS = [c for c, (kind, _, _) in zip(COMPONENTS, BUILT_INS, strict=True) if kind == "scheduler"]


def expected(component) -> dict[str, str]:
    return {cid: why for (label, cid), why in EXPECTED_FAILURES.items() if label == describe(component)}


@parametrize_with_checks(COMPONENTS, expected_failed_checks=expected)
def test_built_in_components_pass_every_check(component, check):
    check()


def _correlated() -> object:
    """A tiny problem with a full, correlated W (squared-exponential over arc distance, with a nugget)."""
    p = tiny_problem(positions=(40.0, 150.0, 260.0, 410.0), W=(0.9, 0.1, 0.5, 0.3))
    d = np.abs(p.positions[:, None] - p.positions[None, :])
    d = np.minimum(d, p.length - d)
    s = np.sqrt(p.W_diag)
    W = s[:, None] * s[None, :] * np.exp(-(d**2) / (2 * 80.0**2)) + 0.01 * np.eye(p.N)
    return p.replace(W=W)


@parametrize_with_checks(SCHEDULERS, expected_failed_checks=expected,
                         problems=[tiny_problem(v_max=50.0), _correlated()])
def test_built_in_schedulers_pass_every_check_with_correlated_noise(component, check):
    check()


def test_every_registered_built_in_is_checked():
    """A new built-in component cannot skip the contract: every registered name is in BUILT_INS."""
    reg = get_registry()
    registered = {(k, n) for k in ("path", "footprint", "process", "objective", "scheduler") for n in reg.names(k)}
    checked = {(k, n) for k, n, _ in BUILT_INS}
    assert registered == checked, (f"not checked: {sorted(registered - checked)}; "
                                   f"unknown: {sorted(checked - registered)}")


@pytest.mark.parametrize("kind", ["path", "footprint", "process", "objective", "scheduler"])
def test_every_kind_has_checked_built_ins(kind):
    assert sum(k == kind for k, _, _ in BUILT_INS) >= 3
