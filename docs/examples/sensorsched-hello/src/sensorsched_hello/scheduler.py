"""The ``slow-in-regions`` scheduler: slow down wherever a point can be seen."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from sensorsched import Objective, ParameterError, PlanningError, Problem, Schedule, Scheduler


@dataclass(frozen=True, kw_only=True)
class SlowInRegions(Scheduler):
    """Fly at v_max, and at ``speed`` (m/s) over every segment that touches a sensing region."""

    name: ClassVar[str] = "slow-in-regions"
    speed: float = 3.0

    def __post_init__(self) -> None:
        super().__post_init__()  # checks ``segments``
        if not self.speed > 0:
            raise ParameterError("speed", f"must be a positive speed in m/s, got {self.speed}")

    def plan(self, problem: Problem, objective: Objective) -> Schedule:
        # This simple method ignores the objective; a real one would aim to minimise it.
        if not problem.v_min <= self.speed <= problem.v_max:
            raise PlanningError(f"slow-in-regions: speed {self.speed} m/s is outside "
                                f"[v_min, v_max] = [{problem.v_min}, {problem.v_max}] m/s")
        overlap = problem.segment_overlaps(self.segments)  # sparse (N, J), metres
        touched = np.asarray(overlap.sum(axis=0)).ravel() > 0
        alpha = np.where(touched, 1.0 / self.speed, 1.0 / problem.v_max)  # inverse speeds, s/m
        return Schedule.from_alpha(alpha, problem.length, diagnostics={"slow_segments": int(touched.sum())})
