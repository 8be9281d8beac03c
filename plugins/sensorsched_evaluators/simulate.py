"""The ``simulate`` evaluator: the Kalman covariance along a run of ``duration`` s from each initial
position, its steady-state figure the maximum over the pre-update instants of the last ``window`` s."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from sensorsched import Case, Evaluation, EvaluationError, Evaluator, FaultModel, Objective, ParameterError, Value
from sensorsched.evaluate import (
    Run,
    SimulationResult,
    WindowWarning,
    realise_runs,
    simulate,
    simulate_many,
    simulate_policy,
    simulate_runs,
)
from sensorsched.faults import fault_rng
from sensorsched.team import DEFAULT_TEAM_START, TEAM_STARTS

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
    faults : tuple of FaultModel
        Fault models (``evaluation.faults``): every schedule and initial position is also run under each,
        ``repeats`` times, each run with its own draw; their rows carry ``fault`` (the model's label) and
        ``repeat``, and the trial record's ``runs`` keeps what each run realised.
    repeats : int
        Monte-Carlo draws per fault model, schedule and initial position (>= 1).
    team_start : {"formation", "arc-offset"}
        Where a team's vehicles start in a run from theta0 (:func:`sensorsched.team.start_positions`):
        ``formation`` puts the lead vehicle at theta0 and the others where the plan puts them relative to it
        in time; ``arc-offset`` puts vehicle v at theta0 + start_v (a mis-timed start where the speed varies).

    A schedule with a closed-loop policy is flown step by step (its fault-free rows too, each recorded in
    ``runs``). Each value row carries ``time_average``, the objective averaged over the continuous window. A
    window shorter than two cycles is reported once per run by the experiment, not here.
    """

    name: ClassVar[str] = "simulate"
    time_domain: ClassVar[bool] = True
    duration: float = 600.0
    window: float = 150.0
    initial_positions: tuple[float, ...] = (0.0,)
    series: bool = False
    faults: tuple[FaultModel, ...] = ()
    repeats: int = 1
    team_start: str = DEFAULT_TEAM_START

    def __post_init__(self) -> None:
        if self.team_start not in TEAM_STARTS:
            raise ParameterError("team_start", f"must be one of {', '.join(TEAM_STARTS)}, got {self.team_start!r}")
        if not (isinstance(self.repeats, int) and self.repeats >= 1):
            raise ParameterError("repeats", f"must be a whole number >= 1, got {self.repeats!r}")
        labels = [f.display for f in self.faults]
        for k, lab in enumerate(labels):
            if labels.index(lab) != k:
                raise ParameterError(f"faults[{k}]", f"label {lab!r} is used twice; give each fault a distinct label")
        if not (self.duration > 0 and np.isfinite(self.duration)):
            raise ParameterError("duration", f"must be a positive finite time in s, got {self.duration}")
        if not 0 <= self.window <= self.duration:
            raise ParameterError("window", f"must lie within the run of {self.duration} s, got {self.window}")
        if not self.initial_positions:
            raise ParameterError("initial_positions", "needs at least one initial position")

    def evaluate(self, case: Case, objectives: Sequence[Objective]) -> Evaluation:
        return self.evaluate_many([case], objectives)[0]

    def evaluate_many(self, cases: Sequence[Case], objectives: Sequence[Objective]) -> list[Evaluation]:
        fixed = [k for k, c in enumerate(cases) if c.schedule.policy is None]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", WindowWarning)  # reported once per run by the experiment
            results = simulate_many([(cases[k].problem, cases[k].schedule, cases[k].P0) for k in fixed],
                                    initial_positions=self.initial_positions, duration=self.duration,
                                    window=self.window, objectives=objectives, team_start=self.team_start)
        nominal: dict[int, tuple[SimulationResult, tuple[dict[str, Any], ...]]] = {
            k: (res, ()) for k, res in zip(fixed, results, strict=True)}
        out = []
        for k, c in enumerate(cases):
            if k not in nominal:  # a policy: its fault-free runs are closed-loop runs too
                res, runs = self._runs(c, None, -1, objectives)
                nominal[k] = (res, runs)
            res, runs = nominal[k]
            values = list(self._values(res, len(objectives)))
            all_runs = list(runs)
            for f, fault in enumerate(self.faults):
                fres, fruns = self._runs(c, fault, f, objectives)
                values += self._fault_values(fres, len(objectives), fault.display)
                all_runs += fruns
            out.append(Evaluation(tuple(values), res.point_peaks.max(axis=0),
                                  self._series(c, objectives) if self.series else (), tuple(all_runs)))
        return out

    def _draws(self, case: Case, f: int) -> list[tuple[float, int | None, np.random.Generator | None]]:
        if f < 0:
            return [(float(t), None, None) for t in self.initial_positions]
        seed, trial = case.seed if case.seed is not None else (0, 0)
        return [(float(t), r, fault_rng(seed, trial, f, b, r))
                for b, t in enumerate(self.initial_positions) for r in range(self.repeats)]

    def _runs(self, case: Case, fault: FaultModel | None, f: int, objectives: Sequence[Objective]
              ) -> tuple[SimulationResult, tuple[dict[str, Any], ...]]:
        try:
            runs: list[Run] = realise_runs(case.problem, case.schedule, case.P0, fault, self._draws(case, f),
                                           self.duration, self.team_start)
        except ValueError as e:
            raise EvaluationError(str(e).splitlines()[0]) from None
        res, seen = simulate_runs(case.problem, case.schedule, case.P0, runs, duration=self.duration,
                                  window=self.window, objectives=objectives, team_start=self.team_start)
        return res, tuple(r.record(s) for r, s in zip(runs, seen, strict=True))

    def _fault_values(self, res: SimulationResult, n_objectives: int, label: str) -> list[Value]:
        avg = res.time_average if res.time_average is not None else res.mean_values
        out = []
        for b, theta0 in enumerate(self.initial_positions):
            for r in range(self.repeats):
                i = b * self.repeats + r
                out += [Value(m, float(res.values[i, m]), float(theta0),
                              {"time_average": float(avg[i, m]), "fault": label, "repeat": r})
                        for m in range(n_objectives)]
        return out

    def _values(self, res: SimulationResult, n_objectives: int) -> tuple[Value, ...]:
        avg = res.time_average if res.time_average is not None else res.mean_values
        return tuple(Value(m, float(res.values[b, m]), float(theta0), {"time_average": float(avg[b, m])})
                     for b, theta0 in enumerate(self.initial_positions) for m in range(n_objectives))

    def _series(self, case: Case, objectives: Sequence[Objective]) -> tuple[dict[str, Any], ...]:
        """Objective at every sample instant, before and after its update, from the first initial position."""
        theta0 = self.initial_positions[:1]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", WindowWarning)
            if case.schedule.policy is not None:
                res = simulate_policy(case.problem, case.schedule, initial_positions=theta0, duration=self.duration,
                                      window=self.window, objectives=objectives, initial_covariance=case.P0,
                                      series=True)[0]
            else:
                res = simulate(case.problem, case.schedule, initial_positions=theta0, duration=self.duration,
                               window=self.window, objectives=objectives, initial_covariance=case.P0, series=True,
                               team_start=self.team_start)
        assert res.series is not None and res.series_post is not None
        return tuple({"objective": o.name, "initial_position": float(theta0[0]), "t": res.times.tolist(),
                      "pre": res.series[0, :, m].tolist(), "post": res.series_post[0, :, m].tolist()}
                     for m, o in enumerate(objectives))
