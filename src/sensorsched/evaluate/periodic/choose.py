"""The baselines a planning scheduler can build, and the best of several schedules as the exact evaluator
measures it.

A scheduler that searches (periodic-riccati) or plans for something else (threshold-policy's nominal
plan) should never return a schedule worse, on the objective it plans for, than a baseline it could have
built: constant speed, and knockdown (planned on the diagonal part of a drift that couples points, which
knockdown itself refuses). :func:`baselines` plans them with the registered schedulers; :func:`best_of`
scores every candidate by the exact evaluator (:func:`~sensorsched.evaluate.periodic.steady_state`: the
worst case over every sampling phase of the steady state of what is flown, padded to a whole number of
sampling periods as the evaluator pads it) and keeps the lowest, the first one on a tie within 1e-12
(relative), so that a scheduler's own candidate listed first is kept unless a baseline is strictly better.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ...errors import EvaluationError, PlanningError, PluginError
from ...interfaces import Objective
from ...problem import Problem
from ...schedule import Schedule
from .steady import PeriodicResult, steady_state

__all__ = ["Scored", "baselines", "best_of", "BASELINES"]

#: The baselines, by registered scheduler name, in the order they are tried.
BASELINES = ("constant", "knockdown")
_TIE = 1e-12


@dataclass(frozen=True, eq=False)
class Scored:
    """One candidate: its ``name``, the ``schedule``, its exact worst-case ``value`` on the objective (inf
    when the exact evaluator cannot evaluate it), and the evaluator's ``result`` (None then)."""

    name: str
    schedule: Schedule
    value: float
    result: PeriodicResult | None


def baselines(problem: Problem, objective: Objective, segments: int, *, lp: str = "auto",
              solver: str = "highs", known: Mapping[str, Schedule] | None = None) -> dict[str, Schedule]:
    """Constant speed and knockdown planned on ``problem`` for ``objective`` by the registered schedulers,
    J = ``segments``; knockdown on the diagonal part of a drift that couples points (the dwell counts its
    bound gives each point on its own dynamics). A baseline whose scheduler is not registered or refuses
    the problem is left out; those in ``known`` (by name) are taken as given, not planned again."""
    from ..._internal.registry import get_registry

    reg = get_registry()
    out: dict[str, Schedule] = {}
    for name in BASELINES:
        if known and name in known:
            out[name] = known[name]
            continue
        try:
            cls = reg.get("scheduler", name)
        except PluginError:
            continue
        params: dict[str, object] = {"segments": segments}
        on = problem
        if name == "knockdown":
            params.update(lp=lp, solver=solver)
            if not problem.drift_diagonal:
                on = problem.replace(A=problem.A_diag)
        try:
            out[name] = cls(**params).plan(on, objective)  # type: ignore[call-arg, attr-defined]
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
