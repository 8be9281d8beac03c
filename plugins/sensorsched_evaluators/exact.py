"""The ``exact`` evaluator: the periodic steady state of the Kalman filter, worst case over every
sampling phase (:func:`sensorsched.evaluate.steady_state`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

from sensorsched import Case, Evaluation, Evaluator, Objective, Value
from sensorsched.evaluate import steady_state

__all__ = ["Exact"]


@dataclass(frozen=True, kw_only=True)
class Exact(Evaluator):
    """Exact periodic steady state, worst case over the sampling phase; one row per objective.

    A cycle that is not a whole number of sampling periods is padded first (on segments outside every
    region); each row carries the padded ``cycle_time`` and ``padded``.
    """

    name: ClassVar[str] = "exact"

    def evaluate(self, case: Case, objectives: Sequence[Objective]) -> Evaluation:
        res = steady_state(case.problem, case.schedule, objectives, initial_covariance=case.P0)
        cols = {"cycle_time": res.cycle_time, "padded": bool(res.padded)}
        return Evaluation(tuple(Value(m, float(res.values[m]), None, cols) for m in range(len(objectives))))
