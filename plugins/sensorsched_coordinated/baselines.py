"""The plans a coordinated team could fall back on, flown exactly as the framework flies them.

- ``constant``: every vehicle at v_max (the ``constant`` scheduler's plan), spread T / K apart over
  identical vehicles, else one per vehicle from its own theta = 0 (:mod:`sensorsched.team`), flown
  within each vehicle's acceleration limit (:func:`sensorsched.trajectory.limit`), as a run flies a
  single-vehicle scheduler's plan for a team;
- ``knockdown``: the single-vehicle knockdown plan of each vehicle's own points, flown the same way;
- ``team-knockdown``: knockdown's own plan for an identical team (dwell counts for the pass period T / K).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from sensorsched import Objective, PlanningError, Problem, Schedule, Scheduler, VehiclePlan
from sensorsched.flying import flies_as_planned, flown_trajectory
from sensorsched.team import independent, spread

__all__ = ["baselines", "flown_as_run"]


def flown_as_run(problem: Problem, schedule: Schedule) -> Schedule:
    """``schedule`` with every vehicle that has limits (a_max, turn caps, j_max) but no trajectory flying
    the fastest trajectory within them below its plan (:func:`sensorsched.flying.fly`: what a run does to
    such a plan)."""
    plans = []
    changed = False
    for plan, vehicle in zip(schedule.plans(), problem.vehicles, strict=True):
        traj = plan.trajectory
        if traj is None and not flies_as_planned(vehicle):
            traj = flown_trajectory(plan.profile, vehicle)
            changed = True
        plans.append(VehiclePlan(plan.profile, plan.start, traj))
    if not changed:
        return schedule
    return Schedule.team(plans, dwell=schedule.dwell, diagnostics=schedule.diagnostics)


def _single(problem: Problem, make: Callable[[Problem], Schedule]) -> Schedule:
    """A single-vehicle scheduler's plan (``make`` of a one-vehicle problem) flown by the team."""
    if problem.identical_vehicles:
        return flown_as_run(problem, spread(make(problem.for_vehicle(0)[0]), problem.team_size))
    subs = [problem.for_vehicle(v) for v in range(problem.team_size)]
    return flown_as_run(problem, independent(problem, [make(sub) for sub, _ in subs], [idx for _, idx in subs]))


def constant_plan(problem: Problem, segments: int) -> Schedule:
    """The constant scheduler's plan (every segment at v_max) of a one-vehicle problem."""
    return Schedule.from_alpha(np.full(segments, 1.0 / problem.v_max), problem.length,
                               diagnostics={"speed": problem.v_max})


def baselines(problem: Problem, objective: Objective, segments: int,
              knockdown: Scheduler | None) -> list[tuple[str, Schedule]]:
    """The fallbacks of the module docstring that can be built for ``problem`` (knockdown's on diag(W));
    a knockdown plan that refuses the problem is left out."""
    out = [("constant", _single(problem, lambda p: constant_plan(p, segments)))]
    if knockdown is None:
        return out
    diag = problem.replace(W=problem.W_diag)
    try:
        out.append(("knockdown", _single(diag, lambda p: knockdown.plan(p, objective))))
    except PlanningError:
        pass
    if problem.identical_vehicles:
        try:
            team = knockdown.plan(diag, objective)
        except PlanningError:
            team = None
        if team is not None:
            out.append(("team-knockdown", team))
    return out
