"""The ``scored-slowdown`` scheduler: try a few dwell speeds, keep the one the exact evaluator scores best."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

import sensorsched
from sensorsched import Objective, Problem, Schedule, Scheduler
from sensorsched.evaluate import steady_state


@dataclass(frozen=True, kw_only=True)
class ScoredSlowdown(Scheduler):
    """Slow to each of ``speeds`` (m/s) over the regions; keep the best by the exact steady state."""

    name: ClassVar[str] = "scored-slowdown"
    speeds: tuple[float, ...] = (2.0, 4.0, 8.0)

    def plan(self, problem: Problem, objective: Objective) -> Schedule:
        touched = np.asarray(problem.segment_overlaps(self.segments).sum(axis=0)).ravel() > 0
        # reuse a built-in component by its registered name, never by importing its plugin
        best = sensorsched.component("scheduler", "constant", segments=self.segments).plan(problem, objective)
        best_value = float(steady_state(problem, best.profile, [objective]).values[0])
        for speed in self.speeds:
            v = min(max(speed, problem.v_min), problem.v_max)
            candidate = Schedule.from_alpha(np.where(touched, 1.0 / v, 1.0 / problem.v_max), problem.length)
            value = float(steady_state(problem, candidate.profile, [objective]).values[0])
            if value < best_value:
                best, best_value = candidate, value
        return best
