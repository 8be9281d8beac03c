"""The ``constant`` scheduler: every segment at v_max."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from sensorsched import Objective, Problem, Schedule, Scheduler, hookimpl

__all__ = ["Constant"]


@dataclass(frozen=True, kw_only=True)
class Constant(Scheduler):
    """Fly the whole path at v_max: alpha_j = 1 / v_max on every one of the J segments. No bound."""

    name: ClassVar[str] = "constant"

    def plan(self, problem: Problem, objective: Objective) -> Schedule:
        alpha = np.full(self.segments, 1.0 / problem.v_max)
        return Schedule.from_alpha(alpha, problem.length, diagnostics={"speed": problem.v_max})


@hookimpl
def sensorsched_register(registry):
    registry.add_scheduler(Constant)
