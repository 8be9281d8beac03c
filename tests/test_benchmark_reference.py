"""The benchmark's reference implementation (benchmarks/reference.py) gives the framework's numbers.

A few trials only; the harness (benchmarks/run.py) asserts the same on the whole paper set.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

reference = pytest.importorskip("reference")


@pytest.mark.parametrize("name,trials", [("fig4c-speed", 1), ("robustness", 1), ("fig4c-points", 1)])
def test_reference_equals_framework_on_paper_trials(name, trials, tmp_path):
    import sensorsched

    spec = sensorsched.load_spec(ROOT / f"specs/paper/{name}.yaml", trials=trials)
    ref = reference.run_reference(spec)
    res = sensorsched.run(spec, executor="serial", progress=False, out=tmp_path / "run")
    n, worst = reference.compare(ref, res.rows)
    assert n == len(ref) and n > 0
    assert worst <= 1e-9


def test_reference_plans_equal_the_framework(registry):
    import sensorsched
    from sensorsched._internal.resolve import resolve

    obj = registry.get("objective", "spectral-radius")()
    spec = sensorsched.load_spec(ROOT / "specs/paper/fig4c-speed.yaml", overrides=["vehicle.v_max=50.0"], trials=2)
    world = resolve(spec).points[0]
    for t in range(2):
        sc = world.problem(t)
        for kind in ("knockdown", "first-order"):
            fw = registry.get("scheduler", kind)(segments=200).plan(sc, obj).alpha
            ref = reference.plan(sc, kind, 200)
            assert np.max(np.abs(ref - fw)) <= 1e-9 * np.max(fw), kind
        assert np.any(fw > 1 / 50 * (1 + 1e-9)), "first-order should slow down at 50 m/s"


def test_reference_peak_is_lemma_3():
    from sensorsched_knockdown.bound import peak_from_samples

    rng = np.random.default_rng(4)
    for _ in range(50):
        W, V = float(rng.uniform(0, 1)), float(rng.uniform(1, 20))
        d = int(rng.integers(1, 200))
        c = d + int(rng.integers(0, 400))
        assert reference.peak(W, V, d, c, 1.0) == pytest.approx(float(peak_from_samples(W, V, d, c, 1.0)), rel=1e-12)
