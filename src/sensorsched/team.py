"""Teams of vehicles: one sampling clock, one shared estimate, every vehicle's own path and limits.

A team is a :class:`~sensorsched.problem.Problem` with several vehicles: every point has sensing
intervals on every vehicle's path (possibly none), every vehicle samples at t_k = k / rate, and the one
filter takes the observations of all of them (a point seen by two vehicles at the same instant gets
both rows). A team's schedule holds one :class:`~sensorsched.schedule.VehiclePlan` per vehicle: its
profile (and trajectory) and ``start``, where it is when the plan begins: at plan time 0 vehicle v is at
arc ``start_v`` of its own path, and the plan's spacing is in time (vehicle v is t_v(start_v) into its
own cycle when the lead, vehicle 0, is t_0(start_0) into its).

Where a run puts the team (:func:`start_positions`), by the evaluation's ``team_start`` convention:

- ``formation`` (the default): the run's initial position theta0 places the lead vehicle, and every other
  vehicle starts where the plan puts it when the lead's plan is at theta0, the same time offsets as the
  planned spacing: vehicle v starts at theta_v(t_v(start_v) + t_0(theta0) - t_0(start_0)). Every run is
  then the plan at some sampling phase, so every bound of the plan (the exact evaluator's worst case over
  the common phase) holds for every run at steady state;
- ``arc-offset`` (the convention before ``team_start`` existed, kept for a study of mis-timed starts):
  vehicle v starts at (theta0 + start_v) mod L_v. Where the speed varies this changes the vehicles'
  spacing in time, and the plan's bounds do not hold for such runs.

A single vehicle starts at theta0 under both.

Schedulers written for one vehicle serve a team through this module:

- :func:`spread`: vehicles that fly the same path with the same limits all fly the one profile, started
  at equal travel times apart (T / K): vehicle v starts where the profile is v T / K after theta = 0;
- :func:`independent`: vehicles on different paths (or with different limits) each fly the plan made
  for the points their own path sees, all starting at their theta = 0.

A plan made for one vehicle bounds what that vehicle achieves alone, which is true of the team but not its
bound: both leave it out (it stays in the diagnostics, ``one_vehicle_bounds``), and
:func:`sensorsched.evaluate.bound_team` gives the team its own (the exact worst case over the team's common
sampling phase) where the exact evaluator can find it. A plan made for the team (team knockdown's) keeps its
own bounds (``spread(..., keep_bounds=True)``).

"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .problem import Problem
from .profile import ceil_samples, is_whole
from .schedule import Schedule, VehiclePlan

__all__ = ["spread", "independent", "team_samples", "start_positions", "MAX_TEAM_SAMPLES", "TEAM_STARTS",
           "DEFAULT_TEAM_START", "LEGACY_TEAM_START", "NO_TEAM_BOUND"]

#: The exact evaluator's largest common cycle of a team, in sampling periods.
MAX_TEAM_SAMPLES = 20_000

#: How a run's initial position places a team's vehicles (:func:`start_positions`).
TEAM_STARTS = ("formation", "arc-offset")
#: The convention of the evaluation's ``team_start`` by default.
DEFAULT_TEAM_START = "formation"
#: The convention of every run recorded before ``team_start`` existed (a team record without the key).
LEGACY_TEAM_START = "arc-offset"
#: The diagnostics' ``team_bound`` of a team that flies one-vehicle plans and has no bound of its own (yet).
NO_TEAM_BOUND = "none: the plans' bounds are one vehicle's (sensorsched.evaluate.bound_team gives the team's)"


def start_positions(problem: Problem, schedule: Schedule, theta0: np.ndarray | Sequence[float] | float,
                    team_start: str = DEFAULT_TEAM_START) -> list[np.ndarray]:
    """Where each vehicle of ``schedule`` is at t = 0 in runs from the initial positions ``theta0`` (m).

    Parameters
    ----------
    problem : Problem
        Gives each vehicle's path length.
    schedule : Schedule
        One plan per vehicle (a single vehicle: one).
    theta0 : (B,) array
        The runs' initial positions, arc lengths in m.
    team_start : {"formation", "arc-offset"}
        The convention (module docstring).

    Returns
    -------
    list of (B,) arrays
        One per vehicle: its arc position (m, in [0, L_v)) at t = 0. The lead's is theta0 itself (taken
        modulo L_0) under ``formation`` and for a single vehicle.
    """
    if team_start not in TEAM_STARTS:
        raise ValueError(f"team_start must be one of {', '.join(TEAM_STARTS)}, got {team_start!r}")
    th = np.atleast_1d(np.asarray(theta0, dtype=float))
    plans = schedule.plans()
    lengths = [problem.vehicles[v].length for v in range(len(plans))]
    if len(plans) == 1:
        return [np.mod(th, lengths[0])]
    if team_start == "arc-offset":
        return [np.mod(th + plan.start, L) for plan, L in zip(plans, lengths, strict=True)]
    lead = plans[0].flown
    # plan time at which the lead is at theta0, counted from the plan's own start
    tau = np.asarray(lead.time_at(th), dtype=float) - float(lead.time_at(plans[0].start))
    out = [np.mod(th, lengths[0])]
    for plan in plans[1:]:
        motion = plan.flown
        out.append(np.asarray(motion.theta_at(float(motion.time_at(plan.start)) + tau), dtype=float))
    return out


def spread(schedule: Schedule, team_size: int, *, keep_bounds: bool = False) -> Schedule:
    """``schedule`` flown by ``team_size`` vehicles on one path, starts spaced by T / K of travel time.

    The bounds of a plan made for one vehicle are that vehicle's, not the team's: they are left out (kept in
    the diagnostics as ``one_vehicle_bounds``); :func:`sensorsched.evaluate.bound_team` gives the team its
    own. ``keep_bounds``: the plan's bounds already are the team's (a plan made for the team, such as team
    knockdown's with the pass period T / K), kept as they are.
    """
    motion = schedule.flown
    T = motion.cycle_time
    starts = [0.0] + [float(motion.theta_at(v * T / team_size)) for v in range(1, team_size)]
    plans = [VehiclePlan(schedule.profile, s, schedule.trajectory) for s in starts]
    diagnostics: dict[str, Any] = {**schedule.diagnostics, "team": "spread"}
    if keep_bounds:
        return Schedule.team(plans, dwell=schedule.dwell, bounds=schedule.bounds,
                             point_bounds=schedule.point_bounds, diagnostics=diagnostics,
                             bounds_planned=schedule.bounds_planned)
    if schedule.bounds or schedule.point_bounds is not None:
        diagnostics.update(one_vehicle_bounds=dict(schedule.bounds), team_bound=NO_TEAM_BOUND)
    return Schedule.team(plans, dwell=schedule.dwell, diagnostics=diagnostics)


def independent(problem: Problem, schedules: Sequence[Schedule], seen: Sequence[np.ndarray]) -> Schedule:
    """One plan per vehicle, made on the points its path sees (``seen[v]``, indices into the team's
    points), combined: every vehicle starts at its own theta = 0.

    The plans' bounds are each vehicle's alone: they are left out (kept in the diagnostics as
    ``one_vehicle_bounds``, one entry per vehicle); :func:`sensorsched.evaluate.bound_team` gives the team
    its own."""
    plans = [VehiclePlan(s.profile, 0.0, s.trajectory) for s in schedules]
    diagnostics: dict[str, Any] = {"team": "independent", "vehicles": [dict(s.diagnostics) for s in schedules]}
    if any(s.bounds or s.point_bounds is not None for s in schedules):
        diagnostics.update(one_vehicle_bounds=[dict(s.bounds) for s in schedules], team_bound=NO_TEAM_BOUND)
    return Schedule.team(plans, diagnostics=diagnostics)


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
