"""What a vehicle flies for a plan: the one function every scheduler and the core fly a plan with.

A plan is a piecewise-constant speed (a :class:`~sensorsched.profile.VelocityProfile`, at most
``v_max``). A vehicle flies it as the time-optimal motion below the plan, the speed caps of its turns
(``a_lat``: :attr:`~sensorsched.problem.Vehicle.speed_caps`) and within its acceleration limit ``a_max``
(one limiter, :func:`sensorsched.trajectory.limit_caps`); without ``a_max`` the speed may jump, and the
caps still hold (:func:`sensorsched.trajectory.hold_caps`); with a jerk limit ``j_max`` every speed change
of that trajectory becomes an S-curve (:func:`sensorsched.scurve.jerk_limit`), never faster anywhere. The
motion only ever slows the vehicle below the plan, so no stretch of the path (no sensing region) is
crossed faster than planned. A vehicle without any of these limits flies the plan itself.

:func:`fly` is that function; :func:`flies_as_planned` says when it returns the plan unchanged;
:func:`vehicle_caps` gives a vehicle's turn caps as arrays; :func:`turn_envelope` the fastest it can fly
its path at all; :func:`flown_limits_broken` checks any motion against all of a vehicle's limits.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .problem import Problem, Vehicle
from .profile import VelocityProfile
from .schedule import Schedule, VehiclePlan
from .scurve import jerk_limit
from .trajectory import Motion, Trajectory, caps_arrays, hold_caps, limit, limit_caps, min_caps, plan_caps

__all__ = ["fly", "flown_trajectory", "fly_schedule", "flies_as_planned", "vehicle_caps", "caps_arrays",
           "turn_envelope", "flown_limits_broken"]


def vehicle_caps(vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray] | None:
    """The vehicle's turn caps as (breakpoints, caps) arrays (:func:`caps_arrays`), None when it has none."""
    if not vehicle.speed_caps:
        return None
    return caps_arrays(vehicle.speed_caps, vehicle.length)


def flies_as_planned(vehicle: Vehicle) -> bool:
    """True when the vehicle flies a plan as it is: no acceleration limit, no turn caps, no jerk limit."""
    return vehicle.a_max is None and not vehicle.speed_caps and vehicle.j_max is None


def fly(plan: VelocityProfile, vehicle: Vehicle) -> VelocityProfile | Trajectory:
    """What ``vehicle`` flies for ``plan``: the plan itself (:func:`flies_as_planned`), else the fastest
    motion below the plan and the vehicle's turn caps within its limits (module docstring).

    Parameters
    ----------
    plan : VelocityProfile
        J inverse speeds (s/m) on the vehicle's path, each at least 1 / v_max.
    vehicle : Vehicle
        Its limits: ``a_max`` (m/s^2), ``speed_caps`` (from ``a_lat``) and ``j_max`` (m/s^3).

    Returns
    -------
    VelocityProfile or Trajectory
        ``plan`` itself, or a :class:`~sensorsched.trajectory.Trajectory` (knots) below it: an
        :class:`~sensorsched.scurve.SCurve` under ``j_max``.
    """
    if flies_as_planned(vehicle):
        return plan
    caps = vehicle_caps(vehicle)
    if caps is None and vehicle.j_max is None:
        assert vehicle.a_max is not None
        return limit(plan, vehicle.a_max)  # the plan's own limiter: the same numbers as before turn caps
    b, c = plan_caps(plan) if caps is None else min_caps(plan_caps(plan), caps)
    if vehicle.j_max is not None:
        if vehicle.a_max is None:
            raise ValueError("a jerk limit needs an acceleration limit (vehicle.a_max)")
        return jerk_limit(b, c, vehicle.a_max, vehicle.j_max, plan.length)
    if vehicle.a_max is None:
        return hold_caps(b, c, plan.length)
    return limit_caps(b, c, vehicle.a_max, plan.length)


def flown_trajectory(plan: VelocityProfile, vehicle: Vehicle) -> Trajectory | None:
    """:func:`fly` as a schedule keeps it: None when the vehicle flies the plan as it is
    (:func:`flies_as_planned`), else the trajectory it flies."""
    if flies_as_planned(vehicle):
        return None
    flown = fly(plan, vehicle)
    assert isinstance(flown, Trajectory)
    return flown


def fly_schedule(schedule: Schedule, problem: Problem) -> Schedule:
    """``schedule`` as a run flies it: every vehicle that has limits (a_max, turn caps, j_max) but no
    trajectory flies :func:`flown_trajectory` of its plan. Its bounds were for the plan: they become
    ``bounds_planned`` and the flown schedule claims none. ``schedule`` itself when no vehicle changes."""
    plans, changed = [], False
    for plan, vehicle in zip(schedule.plans(), problem.vehicles, strict=True):
        traj = plan.trajectory
        if traj is None:
            traj = flown_trajectory(plan.profile, vehicle)
            changed = changed or traj is not None
        plans.append(VehiclePlan(plan.profile, plan.start, traj))
    if not changed:
        return schedule
    common: dict[str, Any] = {"dwell": schedule.dwell, "bounds": {}, "point_bounds": None,
                              "diagnostics": schedule.diagnostics, "bounds_planned": schedule.bounds}
    if schedule.vehicles is None:
        return Schedule(profile=plans[0].profile, trajectory=plans[0].trajectory, **common)
    return Schedule.team(plans, **common)


def turn_envelope(vehicle: Vehicle) -> Trajectory:
    """The fastest the vehicle can fly its path at all: below ``v_max`` and its turn caps, within ``a_max``
    (speed jumps without it), as knots; a plan only slows it further. (A jerk limit slows it more near
    every speed change: :func:`fly` flies that.)"""
    L = vehicle.length
    caps = vehicle_caps(vehicle)
    b, c = (np.array([0.0, L]), np.array([vehicle.v_max])) if caps is None else min_caps(
        (np.array([0.0, L]), np.array([vehicle.v_max])), caps)
    if vehicle.a_max is None:
        return hold_caps(b, c, L)
    return limit_caps(b, c, vehicle.a_max, L)


def flown_limits_broken(motion: Motion, vehicle: Vehicle, *, rtol: float = 1e-9) -> str | None:
    """Why ``motion`` (a trajectory a scheduler returned, or one read from a record) breaks the vehicle's
    limits: speed within [v_min, v_max], acceleration, jerk and the turn caps; None when it keeps them."""
    if not isinstance(motion, Trajectory):
        return None
    return motion.within(vehicle.v_min, vehicle.v_max, vehicle.a_max, rtol=rtol, caps=vehicle_caps(vehicle),
                         j_max=vehicle.j_max)
