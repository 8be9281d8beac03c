"""Contract checks that built-in and third-party components run in their own tests.

>>> from sensorsched.testing import check_scheduler, tiny_problem
>>> check_scheduler(MyScheduler())                      # doctest: +SKIP

Each ``check_*`` raises ``AssertionError`` with a message saying which rule of the interface failed.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ._internal.registry import get_registry
from .errors import PlanningError
from .evaluate.simulate import simulate
from .interfaces import Footprint, Objective, Path, ProcessModel, Scheduler
from .intervals import SensingInterval
from .problem import Point, PointSet, Problem
from .schedule import Schedule

__all__ = ["tiny_problem", "tiny_scenario", "seeded_rng", "check_scheduler", "check_path", "check_footprint",
           "check_objective", "check_process"]


def seeded_rng(seed: int = 12345) -> np.random.Generator:
    """A reproducible generator for tests."""
    return np.random.default_rng(np.random.SeedSequence(seed))


def tiny_problem(
    positions: Sequence[float] = (40.0, 130.0, 260.0, 410.0),
    W: Sequence[float] | np.ndarray = (0.9, 0.2, 0.5, 0.05),
    V: float = 10.0,
    *,
    rate: float = 1.0,
    v_min: float = 0.1,
    v_max: float = 30.0,
    perimeter: float = 500.0,
    along: float = 30.0,
    across: float = 17.32,
) -> Problem:
    """A small paper-like problem: points on a circle of ``perimeter`` m seen by an along x across m
    rectangle centred under the vehicle and turning with it. Needs no plugin.

    Its sensing intervals are in closed form: a point at arc s is inside while the vehicle is within
    R phi of it, phi = min(asin(along / 2R), acos(1 - across / 2R)), R the circle's radius.
    """
    L = float(perimeter)
    R = L / (2.0 * np.pi)
    phi = min(np.arcsin(min(along / (2.0 * R), 1.0)), np.arccos(max(1.0 - across / (2.0 * R), -1.0)))
    half = R * phi
    pos = np.mod(np.asarray(positions, dtype=float), L)
    xy = np.stack([R * np.cos(pos / R), R * np.sin(pos / R)], -1)
    pts = tuple(Point((float(a), float(b)), float(p), (SensingInterval(float(np.mod(p - half, L)),
                                                                       float(np.mod(p + half, L))),), float(V))
                for (a, b), p in zip(xy, pos, strict=True))
    return Problem.of(pts, np.asarray(W, dtype=float), rate=rate, length=L, v_min=v_min, v_max=v_max)


#: The earlier name of :func:`tiny_problem`.
tiny_scenario = tiny_problem


def _objectives() -> list[Objective]:
    reg = get_registry()
    return [reg.get("objective", n)() for n in reg.names("objective")]  # type: ignore[misc]


def check_scheduler(scheduler: Scheduler, problems: Sequence[Problem] | None = None,
                    *, initial_positions: Sequence[float] = (0.0, 3.3, 7.1, 11.9, 17.5)) -> None:
    """The Scheduler contract, on ``problems`` (default: two tiny problems) and every objective.

    - ``plan`` returns a Schedule of ``segments`` positive inverse speeds within [1/v_max, 1/v_min],
      for a path of the problem's length;
    - planning is deterministic (the same problem and objective give the same profile);
    - ``dwell`` (if given) has one non-negative whole number per point;
    - a ``bound`` / ``point_bounds`` (if given, diagonal W) is not exceeded by the simulated steady state
      from several initial positions (to 1e-9 relative).
    """
    assert isinstance(scheduler, Scheduler), "a scheduler must subclass sensorsched.Scheduler"
    assert isinstance(scheduler.name, str) and scheduler.name, "a scheduler needs a class attribute 'name'"
    if problems is None:
        problems = [tiny_scenario(), tiny_scenario(positions=(10.0, 200.0), W=(1.0, 0.3), V=5.0)]
    for sc in problems:
        for obj in _objectives():
            try:
                s1 = scheduler.plan(sc, obj)
            except PlanningError:
                continue  # refusing with a clear PlanningError is allowed
            s2 = scheduler.plan(sc, obj)
            assert isinstance(s1, Schedule), f"{scheduler.name}.plan must return a Schedule"
            a = s1.alpha
            assert a.shape == (scheduler.segments,), f"{scheduler.name}: alpha has shape {a.shape}"
            assert np.all(a >= (1 / sc.v_max) * (1 - 1e-9)), f"{scheduler.name}: faster than v_max"
            assert np.all(a <= (1 / sc.v_min) * (1 + 1e-9)), f"{scheduler.name}: slower than v_min"
            assert abs(s1.profile.length - sc.length) <= 1e-9 * sc.length, f"{scheduler.name}: wrong path length"
            assert np.array_equal(a, s2.alpha), f"{scheduler.name}: planning is not deterministic"
            if s1.dwell is not None:
                d = np.asarray(s1.dwell)
                assert d.shape == (sc.N,), f"{scheduler.name}: dwell must have one entry per point"
                assert np.all(d >= 0) and np.all(d == np.round(d)), f"{scheduler.name}: dwell counts must be whole"
            if sc.diagonal and (s1.bound is not None or s1.point_bounds is not None):
                dur = 40 * s1.cycle_time + 200
                res = simulate(sc, s1.profile, initial_positions=initial_positions, duration=dur,
                               window=10 * s1.cycle_time + 10, objectives=[obj])
                if s1.point_bounds is not None:
                    pb = np.asarray(s1.point_bounds)
                    assert np.all(res.point_peaks <= pb * (1 + 1e-9) + 1e-12), (
                        f"{scheduler.name}: simulated peaks {res.point_peaks.max(0)} exceed point bounds {pb}")
                if s1.bound is not None:
                    peak = res.point_peaks.max()
                    assert peak <= s1.bound * (1 + 1e-9) + 1e-12, (
                        f"{scheduler.name}: simulated peak {peak} exceeds its bound {s1.bound}")


def check_path(path: Path) -> None:
    """The Path contract: positive length, closed, arc-length parameterised, finite heading."""
    L = path.length
    assert L > 0 and np.isfinite(L), "length must be positive and finite"
    th = np.linspace(0, L, 4001)
    p = path.position(th)
    assert p.shape == (th.size, 2), "position(theta) must return shape theta.shape + (2,)"
    gap = float(np.linalg.norm(p[0] - p[-1]))
    assert np.allclose(p[0], p[-1], atol=1e-9 * max(1, L)), (
        f"the path must be closed: |position(L) - position(0)| = {gap:.3g} m, tolerance {1e-9 * max(1, L):.3g} m")
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    d = L / 4000
    k = int(np.argmax(steps))
    assert np.all(steps <= d * (1 + 1e-6)), (
        f"position must be parameterised by arc length: a step of {d:.6g} in theta moved {steps[k]:.6g} m at "
        f"theta = {th[k]:.6g} m ({steps[k] / d - 1:+.3g} relative; tolerance 1e-6: chords never exceed arcs)")
    assert abs(steps.sum() - L) <= 1e-3 * L, (
        f"the length must match the curve: length = {L:.6g} m, the chords of 4000 steps sum to {steps.sum():.6g} m "
        f"({steps.sum() / L - 1:+.3g} relative; tolerance 1e-3)")
    h = path.heading(th[:-1])
    assert h.shape == th[:-1].shape and np.all(np.isfinite(h)), "heading must be finite, one per theta"
    assert path.resolution > 0, "resolution must be positive"


def check_footprint(footprint: Footprint) -> None:
    """The Footprint contract: the vehicle's own position is inside; nothing beyond ``reach`` is."""
    r = footprint.reach
    assert r > 0 and footprint.resolution > 0, "reach and resolution must be positive"
    rng = seeded_rng()
    ang = rng.uniform(0, 2 * np.pi, 2000)
    far = np.stack([np.cos(ang), np.sin(ang)], -1) * (r * (1 + 1e-6) + rng.uniform(0, r, 2000))[:, None]
    hd = rng.uniform(0, 2 * np.pi, 2000)
    assert not footprint.contains(far, hd).any(), "contains() is true beyond reach"
    inside = footprint.contains(np.zeros((5, 2)), np.linspace(0, 6, 5))
    assert inside.shape == (5,) and inside.all(), "the point under the vehicle must be inside"


def check_objective(objective: Objective) -> None:
    """The Objective contract: batched shapes, and of_diagonal agrees with of_matrix on diagonal input."""
    rng = seeded_rng()
    var = rng.uniform(0.1, 5, size=(3, 4))
    d = objective.of_diagonal(var)
    m = objective.of_matrix(np.stack([np.diag(v) for v in var]))
    assert d.shape == (3,) and m.shape == (3,), "objectives must reduce the last axis (axes) only"
    assert np.allclose(d, m, rtol=1e-12), "of_diagonal must equal of_matrix of the diagonal matrix"
    if objective.monotone:
        assert np.all(objective.of_diagonal(var + 0.5) >= d), "a monotone objective must not decrease"


def check_process(process: ProcessModel, n: int = 5) -> None:
    """The ProcessModel contract: W is (N,) non-negative or (N, N) symmetric PSD, and seeded."""
    pts = PointSet(np.stack([np.arange(n) * 30.0, np.zeros(n)], -1), np.arange(n) * 30.0, 500.0)
    W1 = process.covariance(pts, seeded_rng(1))
    W2 = process.covariance(pts, seeded_rng(1))
    assert np.array_equal(W1, W2), "covariance must depend only on the generator's state"
    assert W1.shape in ((n,), (n, n)), "W must be (N,) or (N, N)"
    if W1.ndim == 1:
        assert np.all(W1 >= 0), "variances must be >= 0"
    else:
        assert np.allclose(W1, W1.T), "W must be symmetric"
        assert np.linalg.eigvalsh(W1)[0] >= -1e-10 * max(1, np.abs(W1).max()), "W must be PSD"
