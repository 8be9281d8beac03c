"""Greedy Knockdown (the paper's Algorithm 1), as one loop over a peak oracle and the Eq. 18 cycle time.

Start with one observation per point; at every step compute the Eq. 18 cycle time T (:mod:`.cycle`),
every point's worst-case peak lambda_i at c = ceil(T rate) (:mod:`.bound`), and the objective of the
peaks; keep the best step (the first on ties: its dwell counts and peaks together); then add one
observation, by the rule:

``max`` rule (spectral radius, the paper's), :class:`MaxRule`
    to the point with the largest peak (lowest index on ties);
``decrease`` rule (trace, log-det, any other monotone objective of the peaks), :class:`DecreaseRule`
    to the point whose extra observation gives the smallest objective of the peaks (sum for trace, sum
    of logs for log-det): the largest decrease, or the smallest increase when none decreases.

A point never gets more observations than its v_min capacity (the most d with d / rate within the time
its region can take at v_min); the path ends when the rule has no admissible move. Only points with
W_i > 0 enter the objective and the choice: a point with W_i = 0 has a zero peak whatever it is given,
keeps one observation, and would only make log-det -inf for every step. When to stop is the end
condition (:mod:`.end`): the provably safe one by default, the authors' ``max_depth``, or ``exhaust``.

:func:`greedy_knockdown` runs it on the readable pieces (:class:`.bound.Peaks` and the end tests of
:mod:`.end`); :func:`.accel.greedy_knockdown` gives the same result, bit for bit, on the accelerator's. The
scheduler chooses between them (``accelerate``); this module never imports the accelerator, which builds
on it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from sensorsched import ceil_samples

from .bound import PeakOracle, Peaks, peak_from_samples
from .cycle import CycleModel, samples_per_cycle
from .end import EndCondition, cannot_beat_budget, cannot_beat_max, end_condition
from .gap import Gap, gap_convention

__all__ = ["GreedyResult", "MaxRule", "DecreaseRule", "knockdown", "greedy_knockdown", "dwell_values", "Search",
           "search_of", "trivial", "readable", "v_min_capacity"]

Rule = Literal["max", "decrease"]
Reduce = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True, eq=False)
class GreedyResult:
    """Outcome of the greedy.

    Attributes
    ----------
    dwell : (N,) int
        d_i of the best step.
    peaks : (N,) float
        lambda_i of that step (Eq. 18 cycle time).
    value : float
        Objective of the peaks of the points with W_i > 0 at that step.
    cycle_time : float
        Eq. 18 cycle time (s) of that step.
    best_step : int
        Index of the best step (0: one observation each).
    values : (steps,) float
        Objective at every evaluated step.
    stopped : str
        ``proved`` (safe end condition), ``path-end`` (the rule has no admissible move),
        ``max-depth``, ``max-steps`` or ``trivial`` (no point has W_i > 0).
    oracle : PeakOracle or None
        The peaks the greedy used (None when trivial), for bounds at other sample counts.
    """

    dwell: np.ndarray
    peaks: np.ndarray
    value: float
    cycle_time: float
    best_step: int
    values: np.ndarray
    stopped: str
    oracle: PeakOracle | None = field(default=None, repr=False)

    @property
    def steps(self) -> int:
        return int(self.values.size)


def _largest(x: np.ndarray) -> np.ndarray:
    return np.max(x, axis=-1)


@dataclass(frozen=True, eq=False)
class MaxRule:
    """The paper's rule: the next observation to the active point with the largest peak.

    ``active``: the points with W_i > 0, (k,); ``capacity``: (N,); ``objective``: of the active peaks,
    (..., k) -> (...), max by default.
    """

    active: np.ndarray
    capacity: np.ndarray
    objective: Reduce = _largest

    def value(self, peaks: np.ndarray) -> float:
        return float(self.objective(peaks[self.active]))

    def choose(self, dwell: np.ndarray, peaks: np.ndarray, cycle_time: float) -> int | None:
        """The point to observe once more (lowest index on ties); None when it is at its capacity."""
        a = int(self.active[np.argmax(peaks[self.active])])
        return a if dwell[a] < self.capacity[a] else None


@dataclass(frozen=True, eq=False)
class DecreaseRule:
    """The rule for other monotone objectives: the move with the smallest objective of the peaks after it."""

    active: np.ndarray
    capacity: np.ndarray
    objective: Reduce
    peaks: PeakOracle
    cycle: CycleModel

    def value(self, peaks: np.ndarray) -> float:
        return float(self.objective(peaks[self.active]))

    def choose(self, dwell: np.ndarray, peaks: np.ndarray, cycle_time: float) -> int | None:
        """The best admissible move (lowest index on ties); None when every active point is at capacity."""
        act, rate = self.active, self.cycle.rate
        movers = act[dwell[act] < self.capacity[act]]
        if movers.size == 0:
            return None
        T = self.cycle.moved_times(dwell, movers, cycle_time)
        after = self.peaks.after_moves(dwell, movers, ceil_samples(T, rate))
        return int(movers[np.argmin(self.objective(after[:, act]))])


def knockdown(peaks: PeakOracle, cycle: CycleModel, rule: MaxRule | DecreaseRule, end: EndCondition, *,
              max_steps: int = 1_000_000) -> GreedyResult:
    """Algorithm 1: the greedy path from one observation each, and its best step.

    Parameters
    ----------
    peaks : PeakOracle
        lambda of every point for a dwell vector and a sample count (:class:`.bound.Peaks`).
    cycle : CycleModel
        Eq. 18 for the problem.
    rule : MaxRule or DecreaseRule
        The objective of the peaks (``rule.value``) and who gets the next observation (``rule.choose``).
    end : EndCondition
        When to stop (:mod:`.end`).
    max_steps : int
        Hard limit on the number of steps.
    """
    d = np.ones(cycle.region_lengths.size, dtype=np.int64)
    values: list[float] = []
    best_value, best = np.inf, None
    stopped = "max-steps"
    for step in range(max_steps):
        T = float(cycle(d))  # Eq. 18
        lam = peaks(d, samples_per_cycle(T, cycle.rate))  # Lemma 3 / Eq. 17, every point
        value = rule.value(lam)
        values.append(value)
        improved = value < best_value
        if improved:  # dwell counts and the value computed from them, together
            best_value, best = value, (d.copy(), lam, T, step)
        a = rule.choose(d, lam, T)
        if a is None:
            stopped = "path-end"
            break
        reason = end(step, d, a, improved, best_value)
        if reason is not None:
            stopped = reason
            break
        d[a] += 1
    assert best is not None
    dwell, lam, T, best_step = best
    return GreedyResult(dwell, lam, best_value, T, best_step, np.asarray(values), stopped, peaks)


def make_rule(rule: Rule, active: np.ndarray, capacity: np.ndarray, objective: Reduce, peaks: PeakOracle,
              cycle: CycleModel) -> MaxRule | DecreaseRule:
    """The rule named ``rule`` for these points."""
    if rule == "max":
        return MaxRule(active, capacity, objective)
    if rule == "decrease":
        return DecreaseRule(active, capacity, objective, peaks, cycle)
    raise ValueError(f"unknown rule {rule!r}; choose max or decrease")


@dataclass(frozen=True)
class Search:
    """The checked inputs of a greedy search: variances and capacities as arrays, the gap convention,
    the drift (None for none), the points with W_i > 0 (``active``), the objective of their peaks and
    whether it is the default one (their max)."""

    W: np.ndarray
    V: np.ndarray
    capacity: np.ndarray
    gap: Gap
    drift: np.ndarray | None
    active: np.ndarray
    objective: Reduce
    default: bool


def search_of(W: np.ndarray, V: np.ndarray, capacity: np.ndarray, *, reduce: Reduce | None, gap: str | Gap,
              max_depth: int | None, end: str, drift: np.ndarray | None) -> Search:
    """The inputs of :func:`greedy_knockdown` checked (a ValueError names what is wrong)."""
    W = np.asarray(W, dtype=float)
    V = np.asarray(V, dtype=float)
    cap = np.asarray(capacity, dtype=np.int64)
    g = gap_convention(gap)
    if np.any(cap < 1):
        raise ValueError("every point needs a capacity of at least one observation")
    if end == "safe" and max_depth is None and not g.safe_end:
        raise ValueError(f"the safe end condition is proved for the corrected and published-2019 gaps, not "
                         f"{g.name!r}; give max_depth or end='exhaust'")
    if drift is not None and not np.any(drift):
        drift = None
    return Search(W, V, cap, g, drift, np.flatnonzero(W > 0), reduce if reduce is not None else _largest,
                  reduce is None)


def trivial(s: Search, cycle: CycleModel) -> GreedyResult:
    """The result when no point has W_i > 0: one observation each, nothing to choose."""
    d = np.ones(s.W.size, dtype=np.int64)
    T = float(cycle(d))
    lam = peak_from_samples(s.W, s.V, d, ceil_samples(T, cycle.rate), cycle.rate, s.gap, drift=s.drift)
    return GreedyResult(d, lam, 0.0, T, 0, np.zeros(1), "trivial")


def greedy_knockdown(
    W: np.ndarray,
    V: np.ndarray,
    cycle: CycleModel,
    capacity: np.ndarray,
    *,
    rule: Rule = "max",
    reduce: Reduce | None = None,
    gap: str | Gap = "corrected",
    max_depth: int | None = None,
    end: Literal["safe", "exhaust"] = "safe",
    max_steps: int = 1_000_000,
    drift: np.ndarray | None = None,
) -> GreedyResult:
    """Greedy Knockdown dwell counts, on the readable pieces (:func:`.accel.greedy_knockdown`: the same,
    accelerated).

    Parameters
    ----------
    W, V : (N,)
        Process variances per second (diagonal of W) and observation noise variances.
    cycle : CycleModel
        Eq. 18 for the problem (region lengths, free length, rate, v_max).
    capacity : (N,) int
        Most observations each point can get per cycle (its v_min capacity); all must be >= 1.
    rule : {"max", "decrease"}
        Which point gets the next observation (module docstring).
    reduce : callable (..., k) -> (...), optional
        Objective of the peaks of the points with W_i > 0 (default: max).
    gap : str or Gap
        Gap convention of the bound (:mod:`.gap`).
    max_depth : int, optional
        Stop when the next move would bring some d_i to it, without evaluating that state (the authors'
        code). Replaces the safe end condition.
    end : {"safe", "exhaust"}
        ``safe``: stop as soon as the best value provably cannot improve; ``exhaust``: follow the path
        until the rule has no admissible move (for tests).
    max_steps : int
        Hard limit on the number of steps.
    drift : (N,) or None
        The points' own drift per second (a diagonal A; None: the random walk), for the peaks.
    """
    s = search_of(W, V, capacity, reduce=reduce, gap=gap, max_depth=max_depth, end=end, drift=drift)
    if s.active.size == 0:
        return trivial(s, cycle)
    return readable(s, cycle, rule=rule, max_depth=max_depth, end=end, max_steps=max_steps)


def readable(s: Search, cycle: CycleModel, *, rule: Rule, max_depth: int | None, end: str,
             max_steps: int) -> GreedyResult:
    """Algorithm 1 on :class:`.bound.Peaks` and the end tests of :mod:`.end`, for checked inputs."""
    peaks = Peaks(s.W, s.V, cycle.rate, s.gap, s.drift)
    cap, act, objective = s.capacity, s.active, s.objective
    if rule == "max":
        def cannot_beat(d: np.ndarray, best: float) -> bool:
            return cannot_beat_max(peaks, d, cap, act, cycle, best)
    else:
        def cannot_beat(d: np.ndarray, best: float) -> bool:
            return cannot_beat_budget(peaks, d, cap, act, cycle, best, objective)
    return knockdown(peaks, cycle, make_rule(rule, act, cap, objective, peaks, cycle),
                     end_condition(end, max_depth, cannot_beat), max_steps=max_steps)


def v_min_capacity(region_time: np.ndarray, rate: float) -> np.ndarray:
    """Largest d with d / rate <= ``region_time`` (s, per point) in floating point; int (N,)."""
    t = np.asarray(region_time, dtype=float)
    d = np.floor(t * rate).astype(np.int64)
    d = np.where(d / rate > t, d - 1, d)
    d = np.where((d + 1) / rate <= t, d + 1, d)
    return np.maximum(d, 0)


def dwell_values(W: np.ndarray, V: np.ndarray, cycle: CycleModel, dwell: np.ndarray, reduce: Reduce,
                 gap: str | Gap = "corrected", active: np.ndarray | None = None) -> np.ndarray:
    """Objective of the worst-case peaks for a batch of dwell vectors (B, N) (Eq. 18 cycle times); (B,)."""
    d = np.atleast_2d(np.asarray(dwell))
    c = ceil_samples(cycle(d), cycle.rate)
    lam = peak_from_samples(W[None, :], V[None, :], d, c[:, None], cycle.rate, gap)
    act = np.flatnonzero(W > 0) if active is None else active
    return reduce(lam[:, act])
