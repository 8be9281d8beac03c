"""The ``simulate`` evaluator: the Kalman covariance along a run of ``duration`` s from each initial
position, its steady-state figure the maximum over the pre-update instants of the last ``window`` s."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from sensorsched import Case, Evaluation, Evaluator, Objective, ParameterError, Value
from sensorsched.evaluate import SimulationResult, WindowWarning, simulate, simulate_many

__all__ = ["Simulate"]


@dataclass(frozen=True, kw_only=True)
class Simulate(Evaluator):
    """Time-domain evaluation (:func:`sensorsched.evaluate.simulate`), batched over cases.

    Parameters
    ----------
    duration : float
        Length of each run, s.
    window : float
        The steady-state window [duration - window, duration], s.
    initial_positions : tuple of float
        Arc positions theta(0) of the runs, m; one row per position and objective.
    series : bool
        Also record every objective before and after each update, from the first initial position
        (the trial record's ``series``).

    Each value row carries ``time_average``, the objective averaged over the continuous window. A
    window shorter than two cycles is reported once per run by the experiment, not here.
    """

    name: ClassVar[str] = "simulate"
    duration: float = 600.0
    window: float = 150.0
    initial_positions: tuple[float, ...] = (0.0,)
    series: bool = False

    def __post_init__(self) -> None:
        if not (self.duration > 0 and np.isfinite(self.duration)):
            raise ParameterError("duration", f"must be a positive finite time in s, got {self.duration}")
        if not 0 <= self.window <= self.duration:
            raise ParameterError("window", f"must lie within the run of {self.duration} s, got {self.window}")
        if not self.initial_positions:
            raise ParameterError("initial_positions", "needs at least one initial position")

    def evaluate(self, case: Case, objectives: Sequence[Objective]) -> Evaluation:
        return self.evaluate_many([case], objectives)[0]

    def evaluate_many(self, cases: Sequence[Case], objectives: Sequence[Objective]) -> list[Evaluation]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", WindowWarning)  # reported once per run by the experiment
            results = simulate_many([(c.problem, c.schedule, c.P0) for c in cases],
                                    initial_positions=self.initial_positions, duration=self.duration,
                                    window=self.window, objectives=objectives)
        return [Evaluation(self._values(res, len(objectives)), res.point_peaks.max(axis=0),
                           self._series(c, objectives) if self.series else ())
                for c, res in zip(cases, results, strict=True)]

    def _values(self, res: SimulationResult, n_objectives: int) -> tuple[Value, ...]:
        avg = res.time_average if res.time_average is not None else res.mean_values
        return tuple(Value(m, float(res.values[b, m]), float(theta0), {"time_average": float(avg[b, m])})
                     for b, theta0 in enumerate(self.initial_positions) for m in range(n_objectives))

    def _series(self, case: Case, objectives: Sequence[Objective]) -> tuple[dict[str, Any], ...]:
        """Objective at every sample instant, before and after its update, from the first initial position."""
        theta0 = self.initial_positions[:1]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", WindowWarning)
            res = simulate(case.problem, case.schedule, initial_positions=theta0, duration=self.duration,
                           window=self.window, objectives=objectives, initial_covariance=case.P0, series=True)
        assert res.series is not None and res.series_post is not None
        return tuple({"objective": o.name, "initial_position": float(theta0[0]), "t": res.times.tolist(),
                      "pre": res.series[0, :, m].tolist(), "post": res.series_post[0, :, m].tolist()}
                     for m, o in enumerate(objectives))
