"""The baselines a planning scheduler can build, and the best of several schedules as the exact evaluator
measures it.

A scheduler that searches (periodic-riccati) or plans for something else (threshold-policy's nominal
plan) should never return a schedule worse, on the objective it plans for, than a baseline it could have
built: constant speed, and knockdown (planned on the diagonal part of a drift that couples points, which
knockdown itself refuses). :func:`baselines` plans the schedulers the caller gives (the core names no
plugin); :func:`best_of`
scores every candidate by the exact evaluator (:func:`~sensorsched.evaluate.periodic.steady_state`: the
worst case over every sampling phase of the steady state of what is flown, padded to a whole number of
sampling periods as the evaluator pads it) and keeps the lowest, the first one on a tie within 1e-12
(relative), so that a scheduler's own candidate listed first is kept unless a baseline is strictly better.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ...errors import EvaluationError, PlanningError
from ...flying import fly_schedule
from ...interfaces import Objective, Scheduler
from ...problem import Problem
from ...schedule import Schedule
from .steady import PeriodicResult, steady_state

__all__ = ["Scored", "baselines", "best_of"]

_TIE = 1e-12


@dataclass(frozen=True, eq=False)
class Scored:
    """One candidate: its ``name``, the ``schedule``, its exact worst-case ``value`` on the objective (inf
    when the exact evaluator cannot evaluate it), and the evaluator's ``result`` (None then)."""

    name: str
    schedule: Schedule
    value: float
    result: PeriodicResult | None


def baselines(problem: Problem, objective: Objective, schedulers: Mapping[str, Scheduler], *,
              known: Mapping[str, Schedule] | None = None) -> dict[str, Schedule]:
    """The baseline ``schedulers`` (the caller's, by its names for them, e.g. constant speed and knockdown)
    planned on ``problem`` for ``objective``. One that refuses a drift coupling the points is planned on
    the drift's diagonal part (each point on its own dynamics; knockdown's bound needs that); one that
    refuses that too is left out. Those in ``known`` (by name) are taken as given, not planned again. Each
    is flown as a run flies it (:func:`sensorsched.flying.fly_schedule`: a plan without a trajectory on a
    vehicle with limits flies the fastest trajectory within them), so that it is scored on what is flown."""
    out: dict[str, Schedule] = {}
    for name, scheduler in schedulers.items():
        if known and name in known:
            out[name] = known[name]
            continue
        try:
            out[name] = fly_schedule(scheduler.plan(problem, objective), problem)
            continue
        except PlanningError:
            if problem.drift_diagonal:
                continue
        try:
            out[name] = fly_schedule(scheduler.plan(problem.replace(A=problem.A_diag), objective), problem)
        except PlanningError:
            continue
    return out


def score(problem: Problem, name: str, schedule: Schedule, objective: Objective) -> Scored:
    """``schedule`` scored by the exact evaluator on ``objective`` (inf when it cannot be evaluated)."""
    try:
        res = steady_state(problem, schedule, [objective])
    except EvaluationError:
        return Scored(name, schedule, np.inf, None)
    return Scored(name, schedule, float(res.values[0]), res)


def best_of(problem: Problem, objective: Objective, candidates: Sequence[Scored | tuple[str, Schedule]]
            ) -> tuple[Scored, list[Scored]]:
    """The candidate with the lowest exact value (the first within 1e-12 relative of the lowest), and
    every candidate scored. Candidates given as (name, schedule) are scored here."""
    scored = [c if isinstance(c, Scored) else score(problem, c[0], c[1], objective) for c in candidates]
    if not scored:
        raise ValueError("best_of needs at least one candidate")
    low = min(c.value for c in scored)
    for c in scored:
        if c.value <= low or (np.isfinite(low) and c.value <= low + _TIE * abs(low)):
            return c, scored
    return scored[0], scored  # every value is inf
