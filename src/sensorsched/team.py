"""Teams of vehicles: one sampling clock, one shared estimate, every vehicle's own path and limits.

A team is a :class:`~sensorsched.problem.Problem` with several vehicles: every point has sensing
intervals on every vehicle's path (possibly none), every vehicle samples at t_k = k / rate, and the one
filter takes the observations of all of them (a point seen by two vehicles at the same instant gets
both rows). A team's schedule holds one :class:`~sensorsched.schedule.VehiclePlan` per vehicle: its
profile (and trajectory) and ``start``, the arc offset at which it starts relative to the run's initial
position.

Schedulers written for one vehicle serve a team through this module:

- :func:`spread`: vehicles that fly the same path with the same limits all fly the one profile, started
  at equal travel times apart (T / K): vehicle v starts where the profile is v T / K after theta = 0;
- :func:`independent`: vehicles on different paths (or with different limits) each fly the plan made
  for the points their own path sees, all starting at their theta = 0.

Adding observations never raises a covariance, so a bound that holds for one vehicle's plan flown
alone still holds with the others flying too: :func:`spread` keeps the plan's bounds and
:func:`independent` keeps, per point, the best of the vehicles' point bounds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .problem import Problem
from .profile import ceil_samples, is_whole
from .schedule import Schedule, VehiclePlan

__all__ = ["spread", "independent", "team_samples", "MAX_TEAM_SAMPLES"]

#: The exact evaluator's largest common cycle of a team, in sampling periods.
MAX_TEAM_SAMPLES = 20_000


def spread(schedule: Schedule, team_size: int) -> Schedule:
    """``schedule`` flown by ``team_size`` vehicles on one path, starts spaced by T / K of travel time."""
    motion = schedule.flown
    T = motion.cycle_time
    starts = [0.0] + [float(motion.theta_at(v * T / team_size)) for v in range(1, team_size)]
    plans = [VehiclePlan(schedule.profile, s, schedule.trajectory) for s in starts]
    return Schedule.team(plans, dwell=schedule.dwell, bounds=schedule.bounds, point_bounds=schedule.point_bounds,
                         diagnostics={**schedule.diagnostics, "team": "spread"},
                         bounds_planned=schedule.bounds_planned)


def independent(problem: Problem, schedules: Sequence[Schedule], seen: Sequence[np.ndarray]) -> Schedule:
    """One plan per vehicle, made on the points its path sees (``seen[v]``, indices into the team's
    points), combined: every vehicle starts at its own theta = 0. The point bound of point i is the
    least of those of the vehicles that see it (None when some point has none)."""
    plans = [VehiclePlan(s.profile, 0.0, s.trajectory) for s in schedules]
    pb = np.full(problem.N, np.inf)
    have = all(s.point_bounds is not None for s in schedules)
    if have:
        for s, idx in zip(schedules, seen, strict=True):
            pb[idx] = np.minimum(pb[idx], np.asarray(s.point_bounds, dtype=float))
    point_bounds = pb if have and np.all(np.isfinite(pb)) else None
    return Schedule.team(plans, point_bounds=point_bounds,
                         diagnostics={"team": "independent",
                                      "vehicles": [dict(s.diagnostics) for s in schedules]})


def team_samples(cycle_times: Sequence[float], rate: float) -> int | None:
    """The team's common cycle in sampling periods: the least common multiple of every vehicle's cycle
    in whole sampling periods (each must be whole), None when that exceeds :data:`MAX_TEAM_SAMPLES`."""
    ks = []
    for T in cycle_times:
        if not is_whole(T, rate):
            raise ValueError(f"a cycle of {T:.12g} s is not a whole number of sampling periods")
        ks.append(int(ceil_samples(T, rate)))
    K = 1
    for k in ks:
        K = K * k // math.gcd(K, k)
        if K > MAX_TEAM_SAMPLES:
            return None
    return K
