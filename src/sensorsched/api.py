"""Verbs over plain data: build components and scenarios, evaluate schedules, load results.

Everything here accepts objectives by registered name (``"trace"``) as well as :class:`Objective`
objects, a :class:`~sensorsched.scenario.Scenario` wherever a :class:`~sensorsched.problem.Problem` is
asked for, and a :class:`~sensorsched.schedule.Schedule` wherever a profile is. Import from
``sensorsched``: ``sensorsched.simulate(...)``, ``sensorsched.component(...)``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from .interfaces import Component, Objective
from .problem import Problem
from .profile import VelocityProfile
from .scenario import Scenario
from .schedule import Schedule

__all__ = ["objective", "objectives", "component", "simulate", "steady_state", "load_results", "as_problem",
           "as_profile"]


def objective(obj: Objective | str) -> Objective:
    """An :class:`Objective` from itself or its registered name (an alias works too: ``"logdet"``)."""
    if isinstance(obj, Objective):
        return obj
    from ._internal.registry import get_registry

    return get_registry().get("objective", str(obj))()  # type: ignore[return-value]


def objectives(objs: Sequence[Objective | str] | Objective | str) -> list[Objective]:
    """:func:`objective` of each (a single one becomes a list of one)."""
    if isinstance(objs, (str, Objective)):
        return [objective(objs)]
    return [objective(o) for o in objs]


def component(kind: str, name: str, **params: Any) -> Component:
    """The registered component ``name`` of ``kind`` (path, footprint, process, objective, scheduler,
    evaluator) built with ``params``, checked as a spec's would be: ``component("scheduler", "knockdown",
    segments=100)``. Errors are one-line :class:`~sensorsched.errors.SpecError`\\ s naming the parameter."""
    from ._internal.registry import get_registry
    from ._internal.resolve import build_component

    return build_component(kind, {"type": name, **params}, registry=get_registry(), field=kind)


def as_problem(x: Problem | Scenario) -> Problem:
    """The problem of a Scenario, or the Problem itself."""
    return x.problem if isinstance(x, Scenario) else x


def as_profile(x: Schedule | VelocityProfile) -> VelocityProfile:
    """The profile of a Schedule, or the VelocityProfile itself."""
    return x.profile if isinstance(x, Schedule) else x


def simulate(problem: Problem | Scenario, schedule: Schedule | VelocityProfile, *,
             objectives: Sequence[Objective | str] | Objective | str = ("spectral-radius",),
             initial_positions: Sequence[float] = (0.0,), duration: float = 600.0, window: float = 150.0,
             initial_covariance: np.ndarray | None = None, series: bool = False) -> Any:
    """Time-domain evaluation (:func:`sensorsched.evaluate.simulate`) with names and defaults: ``duration``
    and ``window`` in s, ``initial_positions`` theta(0) in m. ``result.values`` is (initial positions,
    objectives)."""
    from .evaluate.simulate import simulate as _simulate

    if isinstance(schedule, Schedule) and schedule.policy is not None:  # closed loop: flown step by step
        from .evaluate.faulty import simulate_policy

        return simulate_policy(as_problem(problem), schedule, initial_positions=list(initial_positions),
                               duration=duration, window=window, objectives=_objectives_list(objectives),
                               initial_covariance=initial_covariance, series=series)[0]
    return _simulate(as_problem(problem), as_profile(schedule), initial_positions=list(initial_positions),
                     duration=duration, window=window, objectives=_objectives_list(objectives),
                     initial_covariance=initial_covariance, series=series)


def _objectives_list(objs: Sequence[Objective | str] | Objective | str) -> list[Objective]:
    return objectives(objs)


def steady_state(problem: Problem | Scenario, schedule: Schedule | VelocityProfile,
                 objectives: Sequence[Objective | str] | Objective | str = ("spectral-radius",),
                 **kw: Any) -> Any:
    """The exact periodic steady state, worst case over every sampling phase
    (:func:`sensorsched.evaluate.steady_state`), with objectives by name."""
    from .evaluate.periodic import steady_state as _steady

    return _steady(as_problem(problem), as_profile(schedule), _objectives_list(objectives), **kw)


def load_results(directory: str | os.PathLike[str]) -> Any:
    """The :class:`~sensorsched.Results` of a results directory written by ``sensorsched run``."""
    from ._internal.experiment import Results

    return Results.load(directory)


