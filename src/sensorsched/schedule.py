"""A scheduler's plan: the inverse-speed profile and what the scheduler guarantees about it."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .profile import VelocityProfile
from .trajectory import Motion, Trajectory

if TYPE_CHECKING:
    from .interfaces import Objective
    from .policy import Policy

__all__ = ["Schedule", "VehiclePlan"]


@dataclass(frozen=True, eq=False)
class VehiclePlan:
    """What one vehicle of a team flies: its planned ``profile``, its ``trajectory`` where it differs
    (an acceleration limit), and ``start``, its arc position (m) on its own path when the plan begins: the
    plan's spacing of a team is in time (vehicle v is t_v(start_v) into its cycle when the lead is
    t_0(start_0) into its). Where a run from theta0 puts each vehicle: :func:`sensorsched.team.start_positions`."""

    profile: VelocityProfile
    start: float = 0.0
    trajectory: Trajectory | None = None

    @property
    def flown(self) -> Motion:
        return self.trajectory if self.trajectory is not None else self.profile


@dataclass(frozen=True, eq=False)
class Schedule:
    """A scheduler's plan: the inverse-speed profile and what the scheduler knows about it.

    Attributes
    ----------
    profile : VelocityProfile
        The planned J inverse speeds (s/m).
    trajectory : Trajectory or None
        What the vehicle flies, when it differs from the plan (an acceleration limit): knots with
        constant acceleration between them. Every evaluator flies it; ``cycle_time`` is its period.
    dwell : (N,) int array or None
        Observations per cycle d_i the scheduler planned for, where it has them.
    bounds : mapping of objective name to float
        Guaranteed bounds on the steady-state objectives of what is flown, for any sampling phase
        (e.g. ``{"spectral-radius": 21.7}``); only for the objectives the scheduler can bound.
    bounds_planned : mapping of objective name to float
        The same bounds for the plan as if flown without acceleration limits, where they differ (a
        trajectory is flown).
    vehicles : tuple of VehiclePlan or None
        A team's plan, one entry per vehicle (the first one's profile and trajectory are ``profile``
        and ``trajectory``); None for a single vehicle starting at the initial position.
    policy : Policy or None
        A closed-loop speed law (:mod:`sensorsched.policy`) that the time domain flies instead of the
        profile, which is then the policy's nominal plan; None for a fixed schedule.
    point_bounds : (N,) array or None
        Guaranteed bounds on each point's steady-state variance (valid for diagonal W). For a diagonal
        W they bound every monotone objective missing from ``bounds`` too (:meth:`bound_on`).
    diagnostics : mapping
        Free-form JSON-serialisable facts (LP path, solver, iterations, ...).
    """

    profile: VelocityProfile
    dwell: np.ndarray | None = None
    bounds: Mapping[str, float] = field(default_factory=dict)
    point_bounds: np.ndarray | None = None
    diagnostics: Mapping[str, Any] = field(default_factory=dict)
    trajectory: Trajectory | None = None
    bounds_planned: Mapping[str, float] = field(default_factory=dict)
    vehicles: tuple[VehiclePlan, ...] | None = None
    policy: Policy | None = None

    def __post_init__(self) -> None:
        for name in ("bounds", "bounds_planned"):
            given = dict(getattr(self, name))
            object.__setattr__(self, name, {str(k): float(v) for k, v in given.items() if v is not None})
        if self.vehicles is not None:
            plans = tuple(self.vehicles)
            if not plans or plans[0].profile is not self.profile or plans[0].trajectory is not self.trajectory:
                raise ValueError("a team schedule's first vehicle must fly the schedule's own profile and trajectory")
            object.__setattr__(self, "vehicles", plans)

    @classmethod
    def team(cls, plans: Sequence[VehiclePlan], **kw: Any) -> Schedule:
        """A team's schedule from one plan per vehicle (the first gives ``profile`` and ``trajectory``)."""
        plans = tuple(plans)
        return cls(profile=plans[0].profile, trajectory=plans[0].trajectory, vehicles=plans, **kw)

    def plans(self) -> tuple[VehiclePlan, ...]:
        """One plan per vehicle (a single vehicle: its profile, started at the initial position)."""
        if self.vehicles is not None:
            return self.vehicles
        return (VehiclePlan(self.profile, 0.0, self.trajectory),)

    @property
    def flown(self) -> Motion:
        """What the vehicle flies: the trajectory when there is one, else the planned profile."""
        return self.trajectory if self.trajectory is not None else self.profile

    @property
    def alpha(self) -> np.ndarray:
        return self.profile.alpha

    @property
    def cycle_time(self) -> float:
        """T in s of what is flown."""
        return self.flown.cycle_time

    def bound_on(self, objective: Objective, diagonal: bool) -> float | None:
        """The guaranteed bound on ``objective``: from ``bounds``, else (diagonal W, monotone objective)
        the objective of ``point_bounds``; None when the schedule guarantees nothing about it."""
        if objective.name in self.bounds:
            return self.bounds[objective.name]
        if self.point_bounds is not None and diagonal and objective.monotone:
            return float(objective.of_diagonal(np.asarray(self.point_bounds, dtype=float)))
        return None

    @classmethod
    def from_alpha(cls, alpha: Sequence[float] | np.ndarray, length: float, **kw: Any) -> Schedule:
        return cls(profile=VelocityProfile(np.asarray(alpha, dtype=float), length), **kw)


def finite_or_none(x: float | None) -> float | None:
    """``x`` as a float, None when it is None or not finite (the records' convention)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None
