"""Overlapping and multi-interval sensing regions: stacked observations, both intervals observed,
``scenario.overlap: allow`` and the refusal helper for schedulers that assume the paper's geometry."""

from __future__ import annotations

import numpy as np
import pytest

from sensorsched import PlanningError, ScenarioError
from sensorsched._internal.resolve import resolve
from sensorsched._internal.spec import parse_spec
from sensorsched.evaluate.simulate import sample_instants, simulate
from sensorsched.geometry import sensing_intervals
from sensorsched.intervals import find_overlaps
from sensorsched.kalman import riccati_update
from sensorsched.problem import Point, Problem
from sensorsched.profile import VelocityProfile


def _objectives(registry):
    return [registry.get("objective", n)() for n in ("spectral-radius", "trace", "log-det")]


def _scenario(registry, path, footprint, xy, W, V=4.0, v_max=30.0):
    xy = np.asarray(xy, dtype=float)
    ivs = sensing_intervals(path, footprint, xy)
    pts = tuple(Point((float(a), float(b)), float("nan"), tuple(iv), V)
                for (a, b), iv in zip(xy, ivs, strict=True))
    return Problem.of(pts, np.asarray(W, dtype=float), rate=1.0, length=path.length, v_min=0.1, v_max=v_max)


def _dense_reference(sc: Problem, profile: VelocityProfile, theta0: float, duration: float, P0: np.ndarray):
    """Textbook Kalman covariance: growth W dt, then one update with H stacking every observed row."""
    times = sample_instants(duration, sc.rate)
    theta = profile.positions(np.array([theta0]), times)[0]
    cov = np.diag(P0) if P0.ndim == 1 else P0.copy()
    W = sc.W_matrix
    pre, post, stacked = [], [], 0
    for k, th in enumerate(theta):
        if k:
            cov = cov + W / sc.rate
        pre.append(cov.copy())
        seen = [i for i, p in enumerate(sc.points) if any(iv.contains(th, sc.length) for iv in p.intervals)]
        stacked = max(stacked, len(seen))
        H = np.eye(sc.N)[seen]
        cov = riccati_update(cov, H, np.diag(sc.V[seen]))
        post.append(cov.copy())
    return np.array(pre), np.array(post), stacked


@pytest.mark.parametrize("correlated", [False, True])
def test_two_points_seen_at_once_match_the_stacked_textbook_update(registry, correlated):
    path = registry.get("path", "circle")(perimeter=500.0)
    fp = registry.get("footprint", "disk")(radius=20.0)
    xy = path.position(np.array([100.0, 112.0, 300.0]))
    Wd = np.array([0.8, 0.5, 0.3])
    if correlated:
        C = np.array([[1.0, 0.6, 0.1], [0.6, 1.0, 0.2], [0.1, 0.2, 1.0]])
        W = np.sqrt(Wd)[:, None] * C * np.sqrt(Wd)[None, :]
    else:
        W = Wd
    sc = _scenario(registry, path, fp, xy, W)
    assert find_overlaps(sc.intervals, sc.length) == [(0, 1)]
    alpha = np.where(np.arange(50) < 25, 1 / 30, 1 / 7)  # slow over the overlap at theta ~ 100 m
    profile = VelocityProfile(alpha, sc.length)
    objs = _objectives(registry)
    duration = 300.0
    for theta0 in (0.0, 37.5):
        P0 = np.diag(sc.V) if correlated else None
        res = simulate(sc, profile, initial_positions=[theta0], duration=duration, window=100.0,
                       objectives=objs, series=True, initial_covariance=P0)
        pre, post, stacked = _dense_reference(sc, profile, theta0, duration, sc.V)
        assert stacked == 2, "the profile must put both points in the footprint at some sample"
        for m, o in enumerate(objs):
            assert np.allclose(res.series[0, :, m], o.of_matrix(pre), rtol=1e-10, atol=1e-12)
            assert np.allclose(res.series_post[0, :, m], o.of_matrix(post), rtol=1e-10, atol=1e-12)
        k0 = int(np.searchsorted(res.times, duration - 100.0 - 1e-9))
        peaks = np.diagonal(pre[k0:], axis1=1, axis2=2).max(axis=0)
        assert np.allclose(res.point_peaks[0], peaks, rtol=1e-10)


def _hairpin(registry):
    # out along y = 0 and back along y = 10: a point between the lanes is seen on both passes
    return registry.get("path", "polygon")(waypoints=((0.0, 0.0), (200.0, 0.0), (200.0, 10.0), (0.0, 10.0)))


def test_a_point_with_two_intervals_is_observed_in_both(registry):
    path = _hairpin(registry)
    fp = registry.get("footprint", "disk")(radius=8.0)
    sc = _scenario(registry, path, fp, [(100.0, 5.0)], [0.5], v_max=5.0)
    (ivs,) = sc.intervals
    assert len(ivs) == 2
    # analytic: half-width sqrt(8^2 - 5^2) about x = 100 on the way out (theta = x) and back (theta = 410 - x)
    half = np.sqrt(64 - 25)
    ends = [x for iv in ivs for x in (iv.start, iv.end)]
    assert ends == pytest.approx([100 - half, 100 + half, 310 - half, 310 + half])
    assert sc.region_lengths[0] == pytest.approx(4 * half)
    profile = VelocityProfile(np.full(41, 1 / 5.0), sc.length)
    trace = registry.get("objective", "trace")()
    res = simulate(sc, profile, initial_positions=[0.0], duration=400.0, window=200.0, objectives=[trace],
                   series=True)
    theta = profile.positions(np.array([0.0]), res.times)[0]
    drop = res.series_post[0, :, 0] < res.series[0, :, 0]
    for iv in ivs:
        inside = iv.contains(theta, sc.length)
        assert inside.sum() >= 2 * 2, "several samples fall in each interval"
        assert np.all(drop[inside]), "every sample inside an interval observes the point"
    assert not np.any(drop[~(ivs[0].contains(theta, sc.length) | ivs[1].contains(theta, sc.length))])


def test_two_intervals_halve_the_gap(registry):
    """With two passes per cycle the peak variance is lower than with the return lane out of reach."""
    path = _hairpin(registry)
    fp = registry.get("footprint", "disk")(radius=8.0)
    both = _scenario(registry, path, fp, [(100.0, 5.0)], [0.5], v_max=5.0)
    one = both.replace(points=(Point((100.0, 5.0), float("nan"), both.points[0].intervals[:1], 4.0),))
    profile = VelocityProfile(np.full(41, 1 / 5.0), both.length)
    trace = registry.get("objective", "trace")()
    kw = dict(initial_positions=[0.0, 50.0], duration=800.0, window=300.0, objectives=[trace])
    assert np.all(simulate(both, profile, **kw).values < 0.75 * simulate(one, profile, **kw).values)


def _spec(overlap: str) -> dict:
    return {
        "scenario": {
            "path": {"type": "circle", "perimeter": 500.0},
            "footprint": {"type": "disk", "radius": 20.0},
            "points": {"explicit": [{"position": 100.0}, {"position": 110.0}, {"position": 300.0}]},
            "process": {"type": "wiener", "variance": [0.5, 0.4, 0.3]},
            "overlap": overlap,
        },
        "schedulers": [{"type": "constant", "segments": 20}],
        "objectives": ["trace"],
        "evaluation": {"duration": 200.0, "window": 60.0},
        "executor": "serial",
    }


def test_overlap_error_refuses_and_allow_builds_a_stacked_scenario(registry):
    for mode in ("error", "allow"):
        spec = parse_spec(_spec(mode))
        world = resolve(spec, registry).points[0]
        if mode == "error":
            with pytest.raises(ScenarioError, match="points 0 and 1 overlap.*overlap: allow"):
                world.problem(0)
        else:
            sc = world.problem(0)
            assert find_overlaps(sc.intervals, sc.length) == [(0, 1)]


def test_require_disjoint_single_intervals(registry, tiny):
    tiny.require_disjoint_single_intervals("knockdown")  # the paper's geometry passes
    spec = parse_spec(_spec("allow"))
    sc = resolve(spec, registry).points[0].problem(0)
    with pytest.raises(PlanningError, match=r"^knockdown: .*points 0 and 1 overlap"):
        sc.require_disjoint_single_intervals("knockdown")
    path = _hairpin(registry)
    two = _scenario(registry, path, registry.get("footprint", "disk")(radius=8.0), [(100.0, 5.0)], [0.5])
    with pytest.raises(PlanningError, match=r"^first-order: .*point 0 has 2"):
        two.require_disjoint_single_intervals("first-order")
