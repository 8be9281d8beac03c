"""Small teams for the coordinated scheduler's tests: one path shared by K vehicles (with their own limits),
and two different paths that share two points."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from sensorsched.flying import fly_schedule
from sensorsched.problem import Point, Problem, Vehicle
from sensorsched.schedule import Schedule
from sensorsched.team import independent, spread
from sensorsched.testing import tiny_problem


def one_path(seed: int, limits: Sequence[float | None], n: int = 5, W_low: float = 0.05) -> Problem:
    """``len(limits)`` vehicles on the tiny circle, vehicle v with acceleration limit ``limits[v]``."""
    r = np.random.default_rng(seed)
    pos = np.sort(r.choice(np.arange(20, 480, 40), n, replace=False)).astype(float)
    p = tiny_problem(positions=pos, W=r.uniform(W_low, 1.0, n), V=float(r.uniform(2, 15)))
    K = len(limits)
    vs = tuple(Vehicle(length=p.length, v_min=p.v_min, v_max=p.v_max, a_max=a) for a in limits)
    return p.replace(vehicles=vs, points=tuple(Point(q.xy, q.position, q.intervals, q.V, (q.intervals,) * K)
                                               for q in p.points))


def two_paths(seed: int, limits: Sequence[float | None] = (None, None)) -> Problem:
    """A 500 m circle and a 400 m circle, one vehicle each: four points seen from the first, four from the
    second, the first two of each set seen from both (six points)."""
    r = np.random.default_rng(seed)
    a = tiny_problem(positions=np.sort(r.choice(np.arange(20, 480, 40), 4, replace=False)).astype(float),
                     W=r.uniform(0.05, 1, 4))
    b = tiny_problem(positions=np.sort(r.choice(np.arange(20, 380, 40), 4, replace=False)).astype(float),
                     W=r.uniform(0.05, 1, 4), perimeter=400.0)
    pts = [Point(q.xy, q.position, q.intervals, q.V, (q.intervals, b.points[k].intervals if k < 2 else ()))
           for k, q in enumerate(a.points)]
    pts += [Point(q.xy, float("nan"), (), q.V, ((), q.intervals)) for q in b.points[2:]]
    vs = (Vehicle(length=500.0, v_min=0.1, v_max=30.0, a_max=limits[0]),
          Vehicle(length=400.0, v_min=0.1, v_max=30.0, a_max=limits[1]))
    return a.replace(points=tuple(pts), W=np.concatenate([a.W, b.W[2:]]), vehicles=vs)


def as_run(problem: Problem, make: Callable[[Problem], Schedule]) -> Schedule:
    """A single-vehicle scheduler's plan flown by the team as a run flies it: spread T / K apart over
    identical vehicles, else one plan per path, each vehicle within its limits (``fly_schedule``)."""
    if problem.identical_vehicles:
        s = spread(make(problem.for_vehicle(0)[0]), problem.team_size)
    else:
        subs = [problem.for_vehicle(v) for v in range(problem.team_size)]
        s = independent(problem, [make(sub) for sub, _ in subs], [idx for _, idx in subs])
    return fly_schedule(s, problem)
