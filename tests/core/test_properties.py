"""Property tests: the spec loader never crashes, covariances stay PSD, observations never hurt."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sensorsched import ScenarioError, SpecError
from sensorsched._internal.resolve import resolve
from sensorsched._internal.spec import parse_spec
from sensorsched.kalman import update_diagonal, update_matrix

ROOT = Path(__file__).resolve().parents[2]
BASE = yaml.safe_load((ROOT / "specs/examples/constant.yaml").read_text())

valid_specs = st.fixed_dictionaries({
    "seed": st.integers(0, 2**32),
    "trials": st.integers(1, 50),
    "count": st.integers(1, 6),
    "rate": st.floats(0.1, 20),
    "V": st.floats(1e-6, 1e6),
    "v_min": st.floats(0.01, 1),
    "v_max": st.floats(2, 80),
    "perimeter": st.floats(300, 5000),
    "segments": st.integers(1, 500),
    "objective": st.sampled_from(["spectral-radius", "trace", "log-det"]),
})


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(valid_specs)
def test_random_valid_specs_load_and_build(v):
    raw = copy.deepcopy(BASE)
    raw.update(seed=v["seed"], trials=v["trials"], objectives=[v["objective"]])
    sc = raw["scenario"]
    sc["points"]["count"] = v["count"]
    sc["sensor"].update(rate=v["rate"], V=v["V"])
    sc["vehicle"].update(v_min=v["v_min"], v_max=v["v_max"])
    sc["path"]["perimeter"] = v["perimeter"]
    raw["schedulers"][0]["segments"] = v["segments"]
    spec = parse_spec(raw, source="random.yaml")
    s = resolve(spec).points[0].problem(0)
    assert s.N == v["count"] and np.all(s.V == v["V"])


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, val in node.items():
            yield from _paths(val, prefix + (k,))
    elif isinstance(node, list):
        for i, val in enumerate(node):
            yield from _paths(val, prefix + (i,))


ALL_PATHS = [p for p in _paths(BASE) if p]
# magnitudes stay modest: a spec asking for a million points is valid, merely slow
junk = st.one_of(st.none(), st.booleans(), st.integers(-1000, 1000), st.floats(-1e4, 1e4),
                 st.just(float("nan")),
                 st.text(max_size=8), st.lists(st.integers(-3, 3), max_size=3),
                 st.dictionaries(st.text(max_size=4), st.integers(), max_size=2))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(ALL_PATHS), junk, st.booleans())
def test_mutated_specs_give_clean_errors(path, value, delete):
    raw = copy.deepcopy(BASE)
    node = raw
    for k in path[:-1]:
        node = node[k]
    if delete:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    try:
        spec = parse_spec(raw, source="mutated.yaml")
        resolve(spec).points[0].problem(0)
    except SpecError as e:
        msg = str(e)
        assert msg.startswith("mutated.yaml") and "\n" not in msg, msg
    except ScenarioError as e:
        assert "\n" not in str(e)


cov_cases = st.integers(0, 10_000)


@settings(max_examples=60, deadline=None)
@given(cov_cases, st.integers(1, 8), st.floats(-8, 8))
def test_updates_keep_covariance_psd_and_never_raise_variance(seed, n, log_ratio):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    S = A @ A.T * 10.0 ** log_ratio + np.eye(n) * 1e-3
    V = 10.0 ** rng.uniform(-4, 4, n)
    obs = rng.random(n) < 0.5
    after = update_matrix(S[None].copy(), V[None], obs[None])[0]
    scale = np.abs(S).max()
    assert np.allclose(after, after.T)
    assert np.linalg.eigvalsh(after)[0] >= -1e-9 * scale
    # no variance increases; an observed point's variance drops below its noise V_i
    assert np.all(np.diag(after) <= np.diag(S) * (1 + 1e-12) + 1e-15 * scale)
    assert np.all(np.diag(after)[obs] <= V[obs] * (1 + 1e-9))
    d = np.diag(S)
    dp = update_diagonal(d, V, obs)
    assert np.all(dp <= d) and np.all(dp[obs] < V[obs] * (1 + 1e-12)) and np.all(np.isfinite(dp))


def test_extreme_noise_ratios_stay_finite(registry):
    from sensorsched.evaluate.simulate import run_kernel

    objs = [registry.get("objective", n)() for n in ("spectral-radius", "trace", "log-det")]
    K, N = 400, 3
    observed = np.zeros((1, K, N), dtype=bool)
    observed[0, ::17, 0] = observed[0, 5::17, 1] = observed[0, 9::17, 2] = True
    for W, V in [((1e-12, 1e-9, 0.0), (1e6, 1e6, 1e6)), ((1e9, 1e12, 1.0), (1e-9, 1e-6, 1e-12))]:
        res = run_kernel(np.array([W]), np.array([V]), np.array([V]), observed, 1.0, 200, objs)
        assert np.all(np.isfinite(res.values[:, :2])) and not np.any(np.isnan(res.values))
