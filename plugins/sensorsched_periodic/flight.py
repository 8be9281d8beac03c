"""What a dwell vector flies: the robust LP's plan, flown within the vehicle's limits, a whole number of
sampling periods a cycle.

The exact figure the search optimises (and the bound the scheduler records) is the periodic steady state,
which needs a cycle of a whole number K of sampling periods; the schedule is flown so, and its bound is
then the bound of what is flown.

- Without an acceleration limit the plan is flown as planned, padded to ceil(T rate) / rate on the
  segments outside every region (:func:`sensorsched.evaluate.periodic.pad_profile`).
- With a_max the vehicle flies the time-optimal trajectory below a plan
  (:func:`sensorsched.trajectory.limit`: the fastest motion within a_max that never exceeds the planned
  speed). When limit(LP plan) already has a whole cycle, that is flown. Otherwise the plan is padded on
  the segments outside every region by a speed cap c, chosen so that the time-optimal trajectory below
  the capped plan has the next whole cycle (:func:`sensorsched.trajectory.pad_trajectory` finds c on
  those segments; the trajectory it returns is limit of the capped plan, which is what is flown and
  recorded: ``profile`` the capped plan, ``trajectory`` its time-optimal motion). The cycle is then
  longer than limit(LP plan) by less than one sampling period (``padding`` in the diagnostics), as
  without a limit; the braking into and out of the cap lies on the capped segments and on their
  neighbours within braking distance, which may be inside a region (a region is then crossed more
  slowly than planned, never faster, so every planned dwell holds).
- When the segments outside every region cannot hold the extra time (there are none, or they are too
  short at v_min), the trajectory is capped on the stretches outside every region instead (the exact
  evaluator's own padding) and the plan recorded is the LP's: ``how`` says ``capped``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sensorsched import Problem, VelocityProfile
from sensorsched.flying import flies_as_planned
from sensorsched.flying import fly as fly_plan
from sensorsched.profile import is_whole
from sensorsched.trajectory import Motion, Trajectory, pad_trajectory

__all__ = ["Flight", "fly", "free_segments"]


@dataclass(frozen=True, eq=False)
class Flight:
    """A dwell vector's schedule. ``plan`` is the profile whose motion is flown (the LP's, padded on the
    free segments where that was needed), ``flown`` what the vehicle flies (a whole number of sampling
    periods a cycle), ``how`` one of ``as planned`` (no acceleration limit), ``time-optimal`` (limit of
    the LP's plan), ``time-optimal below the padded plan`` or ``capped`` (see the module docstring), and
    ``optimal_cycle_time`` the cycle of the unpadded motion (limit of the LP's plan, or the LP's plan)."""

    plan: VelocityProfile
    flown: Motion
    padded: bool
    how: str
    optimal_cycle_time: float
    lp: dict = field(default_factory=dict)

    @property
    def padding(self) -> float:
        """Seconds the flown cycle is longer than the unpadded motion's."""
        return float(self.flown.cycle_time - self.optimal_cycle_time)


def free_segments(problem: Problem, segments: int) -> np.ndarray:
    """Which of the J segments touch no sensing region, (J,) bool."""
    ov = problem.segment_overlaps(segments)
    return np.bincount(ov.indices[ov.data > 0], minlength=segments) == 0


def _stretches(free: np.ndarray, length: float) -> list[tuple[float, float]]:
    """The runs of consecutive free segments as [start, end) stretches in m, sorted."""
    J = free.size
    seg = length / J
    edges = np.diff(np.concatenate([[0], free.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(float(a * seg), float(length if b == J else b * seg)) for a, b in zip(starts, ends, strict=True)]


def fly(problem: Problem, alpha: np.ndarray, info: dict[str, Any] | None = None,
        free: np.ndarray | None = None) -> Flight:
    """The :class:`Flight` of the LP's inverse speeds ``alpha`` (J,) on ``problem``.

    Raises
    ------
    EvaluationError
        When no padding holds the extra time (from :func:`~sensorsched.evaluate.periodic.pad_profile`).
    """
    from sensorsched.evaluate import pad_profile

    info = dict(info or {})
    plan = VelocityProfile(alpha, problem.length)
    a_max, vehicle = problem.a_max, problem.vehicle
    if flies_as_planned(vehicle):
        prof, padded = pad_profile(problem, plan)
        assert isinstance(prof, VelocityProfile)
        return Flight(prof, prof, padded, "as planned", plan.cycle_time, info)
    traj = fly_plan(plan, vehicle)
    assert isinstance(traj, Trajectory)
    T0 = traj.cycle_time
    if is_whole(T0, problem.rate):
        return Flight(plan, traj, False, "time-optimal", T0, info)
    if free is None:
        free = free_segments(problem, plan.segments)
    if free.any():
        try:
            capped, _ = pad_trajectory(traj, problem.rate, _stretches(free, problem.length), problem.v_min, a_max)
        except ValueError:
            capped = None
        if capped is not None:
            # the cap: the largest speed on the free segments (the capped motion reaches it where it binds)
            seg = problem.length / free.size
            j = np.minimum((capped.theta / seg).astype(np.int64), free.size - 1)
            on = free[j] | free[np.maximum(j - 1, 0)] & (np.abs(capped.theta - j * seg) <= 1e-9 * seg)
            cap = float(np.max(capped.v[on])) if on.any() else np.inf
            if np.isfinite(cap):
                padded_alpha = np.array(alpha, dtype=float)
                padded_alpha[free] = np.maximum(padded_alpha[free], 1.0 / cap)
                plan2 = VelocityProfile(padded_alpha, problem.length)
                flown = fly_plan(plan2, vehicle)
                if is_whole(flown.cycle_time, problem.rate):
                    return Flight(plan2, flown, True, "time-optimal below the padded plan", T0, info)
    prof, padded = pad_profile(problem, traj)
    return Flight(plan, prof, padded, "capped", T0, info)
