"""What an evaluator takes and gives: a case to evaluate and the values it finds."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .problem import Problem
from .schedule import Schedule

if TYPE_CHECKING:
    from .interfaces import Path

__all__ = ["Case", "Value", "Evaluation"]


@dataclass(frozen=True, eq=False)
class Case:
    """One schedule to evaluate on its problem, from the initial covariance ``P0`` ((N,) or (N, N)).

    ``seed`` is (the spec's seed, the trial), from which fault draws are seeded
    (:func:`sensorsched.faults.fault_rng`); None outside an experiment (then (0, 0)). ``paths`` are the
    vehicles' paths (one :class:`~sensorsched.interfaces.Path` per vehicle), for an evaluator that needs
    the geometry and not only the problem's numbers (a flight simulator); None where the caller has only
    the problem (a case rebuilt from a trial record).
    """

    problem: Problem
    schedule: Schedule
    P0: np.ndarray
    seed: tuple[int, int] | None = None
    paths: tuple[Path, ...] | None = None


@dataclass(frozen=True)
class Value:
    """One value of one objective: a row of ``results.csv``.

    ``objective`` indexes the objectives the evaluator was given; ``initial_position`` (m) is the run's
    theta(0), None where the evaluator does not depend on it; ``columns`` are extra results columns
    (``cycle_time`` there replaces the schedule's own, for an evaluator that flies a padded cycle).
    """

    objective: int
    value: float
    initial_position: float | None = None
    columns: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """An evaluator's values for one case, and what it adds to the case's schedule record.

    ``point_peaks`` ((N,), per-point largest pre-update variance in the window, worst over the initial
    positions) is stored with the schedule as ``point_peaks``; ``series`` entries go to the trial
    record's ``series`` list, ``runs`` entries (faulty and closed-loop runs: what re-computes their rows)
    to its ``runs`` list.
    """

    values: tuple[Value, ...]
    point_peaks: np.ndarray | None = None
    series: tuple[Mapping[str, Any], ...] = ()
    runs: tuple[Mapping[str, Any], ...] = ()
