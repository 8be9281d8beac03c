"""The ``hover-until`` closed-loop scheduler: hover over a point until its variance is down to a level."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

import sensorsched
from sensorsched import Controller, Objective, ParameterError, Policy, Problem, Schedule, Scheduler
from sensorsched.intervals import observation_mask


@dataclass(frozen=True)
class HoverUntil(Policy):
    """Fly v_max; over a point whose variance is above ``level`` times its observation noise, hover at
    v_min and keep sampling."""

    level: float

    def controller(self, problem: Problem, runs: int) -> Controller:
        return _Hover(problem, self.level)

    def describe(self) -> dict:
        return {"level": self.level}


class _Hover(Controller):
    def __init__(self, problem: Problem, level: float) -> None:
        self.problem, self.threshold = problem, level * problem.V  # (N,) variances

    def speed(self, k: int, theta: np.ndarray, cov: np.ndarray, v: np.ndarray) -> np.ndarray:
        var = cov if cov.ndim == 2 else np.diagonal(cov, axis1=1, axis2=2)  # (B, N)
        inside = observation_mask(self.problem.intervals, self.problem.length, theta)  # (B, N)
        needy = (inside & (var > self.threshold)).any(axis=1)
        return np.where(needy, self.problem.v_min, self.problem.v_max)


@dataclass(frozen=True, kw_only=True)
class HoverUntilScheduler(Scheduler):
    """A policy rather than a profile; its nominal plan (recorded for reference) is constant speed."""

    name: ClassVar[str] = "hover-until"
    level: float = 0.5

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (np.isfinite(self.level) and self.level > 0):
            raise ParameterError("level", f"must be a positive number, got {self.level!r}")

    def plan(self, problem: Problem, objective: Objective) -> Schedule:
        nominal = sensorsched.component("scheduler", "constant", segments=self.segments).plan(problem, objective)
        return Schedule(nominal.profile, policy=HoverUntil(self.level))
