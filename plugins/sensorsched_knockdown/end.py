"""When Greedy Knockdown stops: the end condition of Algorithm 1, a pluggable piece.

The paper leaves the end condition open. :func:`end_condition` gives one of

:class:`SafeEnd` (default)
    Stop only when no dwell vector d' >= d (componentwise, within the capacities) can beat the best
    value so far. Every later state of the path is such a d', so stopping never loses the best value
    on the path. The test runs only where the path stalls, with exponential back-off after failed tests
    (skipping a test only delays the stop).
:class:`MaxDepth`
    The authors' code: stop as soon as the next move would bring some d_i to the depth (6 in their
    code), without evaluating that state, so every evaluated state has d_i <= depth - 1.
:class:`Exhaust`
    Follow the path until the rule has no admissible move (for tests).

The safe tests, on any peak oracle (:class:`~sensorsched_knockdown.bound.PeakOracle`), use that lambda_i
(clamped, :func:`~sensorsched_knockdown.bound.peak_from_samples`) grows with c = ceil(T rate) and falls
with d_i, and that T (Eq. 18) grows with every d_i:

* :func:`cannot_beat_max` (spectral radius): beating B needs lambda_i(d'_i, c) < B for every i, with
  c = c(d'). With n_i(c) the least such d_i (:func:`least_dwell`), a witness exists iff some c >= c(d)
  has every n_i(c) finite and c(max(d, n(c))) <= c. Exact.
* :func:`cannot_beat_budget` (any other monotone objective): a state with c(d') = c' leaves point i at
  most u_i(c') = floor(c' - rate rest_i) observations (rest_i: the cycle time of everything but point
  i at the current dwell), so objective(lambda(u(c'), c')) bounds it from below; over a block [a, b] of
  c' the bound objective(lambda(u(b), a)) holds for all of them. Blocks are split until every one is
  ruled out (stop) or a single c' remains whose bound is below the best (go on).

The accelerator (:mod:`.accel.end`) answers :func:`cannot_beat_max` the same, faster.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from sensorsched import ceil_samples

from .bound import PeakOracle
from .cycle import CycleModel, samples_per_cycle

__all__ = ["EndCondition", "SafeEnd", "MaxDepth", "Exhaust", "end_condition", "least_dwell", "cannot_beat_max",
           "cannot_beat_budget"]

#: (dwell, best) -> True when no d' >= dwell can beat ``best``
CannotBeat = Callable[[Any, float], bool]
Reduce = Callable[[np.ndarray], np.ndarray]

_SLACK = 1e-6  # extra room (in sampling periods) in the budget bound: only makes it more conservative
_MAX_BLOCKS = 1 << 14


class EndCondition(Protocol):
    """Asked once per evaluated step, after the rule chose the move; returns why to stop, or None."""

    def __call__(self, step: int, dwell: Any, move: int, improved: bool, best: float) -> str | None:
        """``dwell``: the current d (array or list), ``move``: the point about to get one more
        observation, ``improved``: this step set the best value ``best``."""
        ...


class Exhaust:
    """Never stop: follow the path to its end."""

    def __call__(self, step: int, dwell: Any, move: int, improved: bool, best: float) -> str | None:
        return None


@dataclass(frozen=True)
class MaxDepth:
    """The authors' end condition: stop when the move would bring a dwell count to ``depth``."""

    depth: int

    def __call__(self, step: int, dwell: Any, move: int, improved: bool, best: float) -> str | None:
        return "max-depth" if dwell[move] + 1 >= self.depth else None


class SafeEnd:
    """Stop when ``cannot_beat(dwell, best)`` proves that the best value is final.

    Tested only at steps that did not improve, backing off exponentially after failed tests. One
    instance per run (it keeps the back-off state).
    """

    def __init__(self, cannot_beat: CannotBeat) -> None:
        self.cannot_beat = cannot_beat
        self._wait, self._next = 1, 0

    def __call__(self, step: int, dwell: Any, move: int, improved: bool, best: float) -> str | None:
        if improved:
            self._wait = 1
            return None
        if step < self._next:
            return None
        if self.cannot_beat(dwell, best):
            return "proved"
        self._next, self._wait = step + self._wait, 2 * self._wait
        return None


def end_condition(end: str, max_depth: int | None, cannot_beat: CannotBeat) -> EndCondition:
    """``max_depth`` if given (it replaces the safe end), else ``end``: "safe" or "exhaust"."""
    if max_depth is not None:
        return MaxDepth(max_depth)
    if end == "safe":
        return SafeEnd(cannot_beat)
    if end == "exhaust":
        return Exhaust()
    raise ValueError(f"unknown end condition {end!r}; choose safe or exhaust")


def least_dwell(peaks: PeakOracle, idx: np.ndarray, lo: np.ndarray, hi: np.ndarray, samples: np.ndarray | int,
                level: float) -> np.ndarray:
    """n: the least d in [lo, hi] with lambda_idx(d, c) < ``level``, by bisection; -1 where even hi is not.

    lambda is the clamped peak, which falls with d. All arguments broadcast together (points ``idx``,
    dwell bounds ``lo`` <= ``hi``, sample counts ``samples``); returns their broadcast shape.
    """
    idx, lo, hi, c = np.broadcast_arrays(idx, lo, hi, samples)
    none = ~(peaks(hi, c, idx, clamp=True) < level)
    lo, hi = lo.copy(), hi.copy()
    while np.any(lo < hi):
        open_ = lo < hi
        mid = (lo + hi) // 2
        below = peaks(mid, c, idx, clamp=True) < level
        hi = np.where(open_ & below, mid, hi)
        lo = np.where(open_ & ~below, mid + 1, lo)
    return np.where(none, -1, lo)


def _with(dwell: np.ndarray, idx: np.ndarray, values: np.ndarray) -> np.ndarray:
    out = dwell.copy()
    out[..., idx] = values
    return out


def cannot_beat_max(peaks: PeakOracle, dwell: np.ndarray, capacity: np.ndarray, active: np.ndarray,
                    cycle: CycleModel, best: float) -> bool:
    """Whether no d' >= ``dwell`` within ``capacity`` has lambda_i(d'_i, c(d')) < ``best`` for all active i.

    Exact, by the fixed-point iteration c <- c(max(d, n(c))) from c = c(d) (module docstring): every
    witness d' has c(d') at or above each iterate, since n(c) grows with c; an infinite n_i(c) proves
    that there is none, and an iterate that does not grow is a witness, max(d, n(c)).

    Parameters
    ----------
    peaks : PeakOracle
    dwell, capacity : (N,) int
    active : (k,) int
        The points with W_i > 0.
    cycle : CycleModel
        Eq. 18.
    best : float
        The level to beat.
    """
    da, capa = dwell[active], capacity[active]
    c = samples_per_cycle(float(cycle(dwell)), cycle.rate)
    while True:
        n = least_dwell(peaks, active, da, capa, c, best)
        if (n < 0).any():
            return True
        c_next = samples_per_cycle(float(cycle(_with(dwell, active, np.maximum(da, n)))), cycle.rate)
        if c_next <= c:
            return False
        c = c_next


def cannot_beat_budget(peaks: PeakOracle, dwell: np.ndarray, capacity: np.ndarray, active: np.ndarray,
                       cycle: CycleModel, best: float, reduce: Reduce) -> bool:
    """Whether no d' >= ``dwell`` within ``capacity`` has ``reduce``(lambda(d')[active]) < ``best``.

    Branch and bound over blocks of sample counts (module docstring); arguments as
    :func:`cannot_beat_max`, ``reduce``: the objective of the active peaks, (..., k) -> (...). False
    also when the number of blocks exceeds a limit (no proof).
    """
    rate = cycle.rate
    T = float(cycle(dwell))
    c0 = int(ceil_samples(T, rate))
    own = cycle.own(dwell)  # each point's term of the cycle time, at least d_i / rate
    rest = (T - own)[active]  # s, cycle time of everything but point i (others at their current dwell)
    da, capa = dwell[active], capacity[active]
    c_hi = max(int(np.max(capa + np.ceil(rate * rest))) + 1, c0)

    def upper(cb: np.ndarray) -> np.ndarray:  # most observations point i can have when c <= cb
        u = np.floor(cb[:, None] + _SLACK + 1e-9 * np.maximum(1.0, cb[:, None]) - rate * rest[None, :])
        return np.clip(u.astype(np.int64), da[None, :], capa[None, :])

    blocks = np.array([[c0, c_hi]], dtype=np.int64)
    used = 0
    while blocks.size:
        used += blocks.shape[0]
        if used > _MAX_BLOCKS:
            return False
        a, b = blocks[:, 0], blocks[:, 1]
        lam = peaks(upper(b.astype(float)), a[:, None], active, clamp=True)
        alive = ~(reduce(lam) >= best)
        if np.any(alive & (a == b)):
            return False
        a, b = a[alive], b[alive]
        mid = (a + b) // 2
        blocks = np.concatenate([np.stack([a, mid], 1), np.stack([mid + 1, b], 1)])
    return True
