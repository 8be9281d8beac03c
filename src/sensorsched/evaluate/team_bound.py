"""The bounds of a team that flies plans made for one vehicle each: the team's own, from the exact evaluator.

A plan made for one vehicle bounds what that vehicle achieves alone. Flown by a team
(:func:`sensorsched.team.spread`, :func:`sensorsched.team.independent`) that figure is still true (more
observations never raise a covariance) but it is not the team's: periodic-riccati's was 2.14 times the
team's exact value on team.yaml. :func:`bound_team` records the team's own instead: the exact periodic
steady state of the team as flown, worst case over its common sampling phase (:func:`.steady_state`),
which every run of the team (placed in formation, :func:`sensorsched.team.start_positions`) stays within
at steady state; or none, with the reason, where the exact evaluator cannot give it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..errors import EvaluationError
from ..interfaces import Objective
from ..problem import Problem
from ..profile import is_whole
from ..schedule import Schedule
from .periodic import steady_state

__all__ = ["bound_team", "team_bounds"]


def team_bounds(problem: Problem, team: Schedule, objectives: Sequence[Objective]
                ) -> tuple[dict[str, float], np.ndarray | None, str | None]:
    """The exact bounds of a team's schedule as flown: each objective's periodic steady state, worst case
    over the team's common sampling phase, and each point's peak (the point bounds); or none, with why.

    None when some vehicle's cycle is not a whole number of sampling periods (the exact evaluator would pad
    it, and a run of the unpadded team is not periodic) or when the exact evaluator refuses the team (its
    cycles have no common multiple within :data:`sensorsched.team.MAX_TEAM_SAMPLES`, ...). An infinite
    value (some phase never observes a point with W_i > 0) is no bound either.

    Returns
    -------
    bounds : dict, objective name -> value
    point_bounds : (N,) array or None
    why : None, or why there is no bound (one line)
    """
    plans = team.plans()
    late = [v for v, plan in enumerate(plans) if not is_whole(plan.flown.cycle_time, problem.rate)]
    if late:
        return {}, None, (f"none: vehicle {late[0]}'s cycle of {plans[late[0]].flown.cycle_time:.9g} s is not a whole "
                          "number of sampling periods (the team's runs are not periodic)")
    try:
        res = steady_state(problem, team, list(objectives))
    except (EvaluationError, ValueError, ArithmeticError) as e:  # a malformed plan is refused when it is checked
        text = str(e).strip()
        return {}, None, f"none: {text.splitlines()[0] if text else type(e).__name__}"
    bounds = {o.name: float(v) for o, v in zip(objectives, res.values, strict=True) if math.isfinite(float(v))}
    peaks = np.asarray(res.point_peaks, dtype=float)
    return bounds, (peaks if np.all(np.isfinite(peaks)) else None), None


def bound_team(problem: Problem, team: Schedule, plans: Sequence[Schedule], objectives: Sequence[Objective],
               plain: Schedule | None = None) -> Schedule:
    """``team`` (one-vehicle ``plans`` flown together) with the team's own bounds, for what the plans claim.

    Parameters
    ----------
    problem : Problem
        The team's problem.
    team : Schedule
        What the team flies: :func:`sensorsched.team.spread` or :func:`sensorsched.team.independent` of
        ``plans`` (their one-vehicle bounds left out).
    plans : sequence of Schedule
        The one-vehicle plans (one for ``spread``, one per vehicle for ``independent``).
    objectives : sequence of Objective
        Candidates: the team is bounded on each one that every plan bounds (its ``bounds``, or its point
        bounds for a monotone objective of a diagonal W), and gets point bounds when every plan has them.
    plain : Schedule, optional
        The team flying the plans without their acceleration limits (no trajectories), when the plans
        have ``bounds_planned``: its bounds become the team's ``bounds_planned``.

    Returns
    -------
    Schedule
        ``team`` with ``bounds``, ``point_bounds`` and ``bounds_planned`` the team's (empty or None where
        there is none) and the diagnostics' ``team_bound``: ``exact``, or why there is none.
    """
    if not plans or not all(p.bounds or p.point_bounds is not None for p in plans):
        return team
    diagonal = problem.diagonal
    claimed = [o for o in objectives if all(p.bound_on(o, diagonal) is not None for p in plans)]
    bounds, point_bounds, why = team_bounds(problem, team, claimed)
    if not all(p.point_bounds is not None for p in plans):
        point_bounds = None
    planned: dict[str, float] = {}
    if plain is not None and why is None and all(p.bounds_planned for p in plans):
        names = set.intersection(*(set(p.bounds_planned) for p in plans))
        planned = team_bounds(problem, plain, [o for o in claimed if o.name in names])[0]
    diagnostics = {**team.diagnostics, "team_bound": why or "exact"}
    return Schedule.team(team.plans(), dwell=team.dwell, bounds=bounds, point_bounds=point_bounds,
                         diagnostics=diagnostics, bounds_planned=planned, policy=team.policy)
