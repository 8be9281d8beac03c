"""The ``proportional`` scheduler: dwell time shared between the points in proportion to W_i.

A cycle spends ``budget`` seconds in the sensing regions, shared out in proportion to the points'
process noise: point i is owed share_i = budget W_i / sum_k W_k. Its region must be occupied for

    required_i = max(|F_i| / v_max, min_samples / rate, share_i)    seconds per cycle,

(the first term is what flying through at v_max gives anyway; the second guarantees ``min_samples``
observations of a single-interval region for every sampling phase), and the profile is the fastest
one that meets every requirement: the min-time LP ``sensorsched.lp.min_time_profile`` (the paper's
corrected Eq. 19), solved in closed form when no segment touches two regions.

A heuristic: it ignores the objective it is asked to plan for and gives no bound. With a full W it
shares by the diagonal W_i.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np
from sensorsched import Objective, ParameterError, Problem, Schedule, Scheduler
from sensorsched.lp import min_time_profile

__all__ = ["Proportional", "required_times"]


def required_times(problem: Problem, budget: float, min_samples: int) -> np.ndarray:
    """Seconds per cycle each point's sensing region must be occupied, shape (N,)."""
    W = problem.W_diag
    total = float(W.sum())
    share = budget * W / total if total > 0 else np.zeros(problem.N)
    through = problem.region_lengths / problem.v_max
    return np.maximum.reduce([through, np.full(problem.N, min_samples / problem.rate), share])


@dataclass(frozen=True, kw_only=True)
class Proportional(Scheduler):
    """Share ``budget`` s of dwell per cycle between the points in proportion to W_i; fastest such profile."""

    name: ClassVar[str] = "proportional"
    budget: float = 20.0
    min_samples: int = 1
    lp: Literal["auto", "closed-form", "pulp"] = "auto"

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (math.isfinite(self.budget) and self.budget >= 0):
            raise ParameterError("budget", f"must be a time >= 0 in s, got {self.budget}")
        if not (isinstance(self.min_samples, int) and self.min_samples >= 0):
            raise ParameterError("min_samples", f"must be a whole number >= 0, got {self.min_samples!r}")

    def plan(self, problem: Problem, objective: Objective) -> Schedule:
        required = required_times(problem, self.budget, self.min_samples)
        # PlanningError (with the first point that cannot be served even at v_min) when infeasible
        alpha, info = min_time_profile(problem, required, self.segments, method=self.lp)
        diagnostics = {"required_time": required.tolist(), "budget": self.budget, **info}
        return Schedule.from_alpha(alpha, problem.length, diagnostics=diagnostics)
