"""Greedy Knockdown (Algorithm 1) with a provably safe end condition.

Start with one observation per point; at every step compute the Eq. 18 cycle time and every point's
worst-case peak lambda_i (:mod:`.bound`), record the objective of the peaks, then add one observation:

``max`` rule (spectral radius, the paper's)
    to the point with the largest peak (lowest index on ties);
``decrease`` rule (trace, log-det, any other monotone objective of the peaks)
    to the point whose extra observation gives the smallest objective of the peaks (sum for trace, sum
    of logs for log-det): the largest decrease, or the smallest increase when none decreases.

A point never gets more observations than its v_min capacity (the most d with d / rate within the time
its region can take at v_min). The result is the dwell vector of the best step on the path (the first
one on ties), kept together with the peaks computed from it.

Only points with W_i > 0 enter the objective and the choice: a point with W_i = 0 has a zero peak
whatever it is given, keeps one observation, and would only make log-det -inf for every step.

End condition (``end="safe"``): stop only when no dwell vector d' >= d (componentwise, within the
capacities) can beat the best value so far; every later state of the path is such a d', so stopping
never loses the best value on the path. Both tests use that lambda_i grows with ceil(T rate) and falls
with d_i, and that T (Eq. 18) grows with every d_i.

* ``max`` rule: beating B needs lambda_i(d'_i, c) < B for all i, with c = ceil(T(d') rate). Let n_i(c)
  be the least such d_i (infinite when even the capacity does not reach below B). From c_0 = c(d),
  iterate d^k = max(d, n(c_k)), c_{k+1} = c(d^k): c_k is a lower bound on c(d') of every witness d', so
  an infinite n_i proves that none exists, and a fixed point c_{k+1} = c_k yields a witness. The test is
  exact: it stops as soon as the path cannot improve.
* ``decrease`` rule: a state with c(d') = c' leaves point i at most u_i(c') = floor(c' - rate * rest_i)
  observations (rest_i: the cycle time of the other points at their current dwell and the free path),
  so objective(lambda(u(c'), c')) bounds it from below; over a block [a, b] of c' the bound
  objective(lambda(u(b), a)) holds for all of them. Blocks are split (branch and bound) until every
  block is ruled out (stop) or a single c' remains whose bound is below the best (go on).

``max_depth`` reproduces the authors' code instead: stop as soon as the next move would bring some d_i
to the depth (6 in their code), whatever the values. As there, that state is not evaluated, so every
evaluated state has d_i <= max_depth - 1; the best step up to there is returned.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from sensorsched import ceil_samples

from .bound import peak_from_samples
from .cycle import CycleModel

__all__ = ["GreedyResult", "greedy_knockdown", "dwell_values", "v_min_capacity"]

Rule = Literal["max", "decrease"]
Reduce = Callable[[np.ndarray], np.ndarray]

_SLACK = 1e-6  # extra room (in sampling periods) in the budget bound: only makes it more conservative
_MAX_BLOCKS = 1 << 14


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
    """

    dwell: np.ndarray
    peaks: np.ndarray
    value: float
    cycle_time: float
    best_step: int
    values: np.ndarray
    stopped: str

    @property
    def steps(self) -> int:
        return int(self.values.size)


def v_min_capacity(region_time: np.ndarray, rate: float) -> np.ndarray:
    """Largest d with d / rate <= ``region_time`` (s, per point) in floating point; int (N,)."""
    t = np.asarray(region_time, dtype=float)
    d = np.floor(t * rate).astype(np.int64)
    d = np.where(d / rate > t, d - 1, d)
    d = np.where((d + 1) / rate <= t, d + 1, d)
    return np.maximum(d, 0)


def dwell_values(W: np.ndarray, V: np.ndarray, cycle: CycleModel, dwell: np.ndarray, reduce: Reduce,
                 gap: str = "corrected", active: np.ndarray | None = None) -> np.ndarray:
    """Objective of the worst-case peaks for a batch of dwell vectors (B, N) (Eq. 18 cycle times); (B,)."""
    d = np.atleast_2d(np.asarray(dwell))
    c = ceil_samples(cycle(d), cycle.rate)
    lam = peak_from_samples(W[None, :], V[None, :], d, c[:, None], cycle.rate, gap)
    act = np.flatnonzero(W > 0) if active is None else active
    return reduce(lam[:, act])


def _least_dwell(W, V, lo, hi, c, level, rate, gap):
    """Least d in [lo, hi] with lambda(d, c) < level, per point; hi + 1 where none (vectorised)."""
    none = ~(peak_from_samples(W, V, hi, c, rate, gap, clamp=True) < level)
    lo, hi = lo.copy(), hi.copy()
    while np.any(lo < hi):
        mid = (lo + hi) // 2
        ok = peak_from_samples(W, V, mid, c, rate, gap, clamp=True) < level
        hi = np.where(ok, mid, hi)
        lo = np.where(ok, lo, mid + 1)
    return np.where(none, -1, lo)


def _cannot_beat_max(W, V, d, cap, act, cycle: CycleModel, best: float, gap: str) -> bool:
    rate = cycle.rate
    Wa, Va, da, capa = W[act], V[act], d[act], cap[act]
    # A witness d' >= d with max_i lambda_i < best exists iff some c >= c(d) has n(c) finite and
    # Phi(c) = c(max(d, n(c))) <= c (then max(d, n(c)) is one). n(c) is finite up to c_fin.
    c = int(ceil_samples(cycle(d), rate))
    for _ in range(3):  # a few fixed-point steps: every witness has c(d') >= c_k
        n = _least_dwell(Wa, Va, da, capa, np.full(act.size, c), best, rate, gap)
        if np.any(n < 0):
            return True
        dk = d.copy()
        dk[act] = np.maximum(da, n)
        c_next = int(ceil_samples(cycle(dk), rate))
        if c_next <= c:
            return False
        c = c_next
    dcap = d.copy()
    dcap[act] = capa
    c_max = int(ceil_samples(cycle(dcap), rate))
    chunk = max(16, 4096 // max(act.size, 1))
    while c <= c_max:
        cs = np.arange(c, min(c + chunk, c_max + 1))
        cc = np.broadcast_to(cs[:, None], (cs.size, act.size))
        lo = np.broadcast_to(da, cc.shape)
        hi = np.broadcast_to(capa, cc.shape)
        n = _least_dwell(Wa[None, :], Va[None, :], lo, hi, cc, best, rate, gap)
        finite = np.all(n >= 0, axis=1)
        dk = np.broadcast_to(d, (cs.size, d.size)).copy()
        dk[:, act] = np.maximum(da[None, :], n)
        phi = ceil_samples(cycle(dk), rate)
        if np.any(finite & (phi <= cs)):
            return False
        if not finite.all():  # n(c) is infinite from here on (lambda grows with c)
            return True
        c = int(cs[-1]) + 1
    return True


def _cannot_beat_budget(W, V, d, cap, act, cycle: CycleModel, best: float, reduce: Reduce, gap: str) -> bool:
    rate = cycle.rate
    T = float(cycle(d))
    c0 = int(ceil_samples(T, rate))
    own = np.maximum(cycle.crossing, d / rate)
    rest = (T - own)[act]  # s, cycle time of everything but point i (others at their current dwell)
    Wa, Va, da, capa = W[act], V[act], d[act], cap[act]
    c_hi = int(np.max(capa + np.ceil(rate * rest))) + 1
    if c_hi < c0:
        c_hi = c0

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
        lam = peak_from_samples(Wa[None, :], Va[None, :], upper(b.astype(float)), a[:, None], rate, gap,
                                clamp=True)
        alive = ~(reduce(lam) >= best)
        if np.any(alive & (a == b)):
            return False
        a, b = a[alive], b[alive]
        mid = (a + b) // 2
        blocks = np.concatenate([np.stack([a, mid], 1), np.stack([mid + 1, b], 1)])
    return True


def greedy_knockdown(
    W: np.ndarray,
    V: np.ndarray,
    cycle: CycleModel,
    capacity: np.ndarray,
    *,
    rule: Rule = "max",
    reduce: Reduce | None = None,
    gap: str = "corrected",
    max_depth: int | None = None,
    end: Literal["safe", "exhaust"] = "safe",
    max_steps: int = 1_000_000,
) -> GreedyResult:
    """Greedy Knockdown dwell counts.

    Parameters
    ----------
    W, V : (N,)
        Process variances per second (diagonal of W) and observation noise variances.
    cycle : CycleModel
        Eq. 18 for the scenario (region lengths, free length, rate, v_max).
    capacity : (N,) int
        Most observations each point can get per cycle (its v_min capacity); all must be >= 1.
    rule : {"max", "decrease"}
        Which point gets the next observation (see the module docstring).
    reduce : callable (..., n) -> (...), optional
        Objective of the peaks of the points with W_i > 0 (default: max).
    gap : str
        Gap convention of the bound (:mod:`.bound`).
    max_depth : int, optional
        Stop when the next move would bring some d_i to it, without evaluating that state (the authors'
        code). Replaces the safe end condition.
    end : {"safe", "exhaust"}
        ``safe``: stop as soon as the best value provably cannot improve; ``exhaust``: follow the path
        until the rule has no admissible move (for tests).
    max_steps : int
        Hard limit on the number of steps.
    """
    W = np.asarray(W, dtype=float)
    V = np.asarray(V, dtype=float)
    cap = np.asarray(capacity, dtype=np.int64)
    if np.any(cap < 1):
        raise ValueError("every point needs a capacity of at least one observation")
    if end == "safe" and max_depth is None and gap not in ("corrected", "published-2019"):
        raise ValueError("the safe end condition is proved for the corrected and published-2019 gaps, "
                         f"not {gap!r}; "
                         "give max_depth or end='exhaust'")
    red: Reduce = reduce if reduce is not None else (lambda x: np.max(x, axis=-1))
    rate = cycle.rate
    n = W.size
    act = np.flatnonzero(W > 0)
    d = np.ones(n, dtype=np.int64)
    if act.size == 0:
        T = float(cycle(d))
        lam = peak_from_samples(W, V, d, ceil_samples(T, rate), rate, gap)
        return GreedyResult(d, lam, 0.0, T, 0, np.zeros(1), "trivial")
    values: list[float] = []
    best_val, best = np.inf, None
    stopped = "max-steps"
    wait, next_test = 1, 0
    for step in range(max_steps):
        T = float(cycle(d))
        c = int(ceil_samples(T, rate))
        lam = peak_from_samples(W, V, d, c, rate, gap)
        val = float(red(lam[act]))
        values.append(val)
        improved = val < best_val
        if improved:
            best_val, best = val, (d.copy(), lam, T, step)
        if rule == "max":
            a = int(act[np.argmax(lam[act])])
            if d[a] >= cap[a]:
                stopped = "path-end"
                break
        else:
            cand = act[d[act] < cap[act]]
            if cand.size == 0:
                stopped = "path-end"
                break
        # Test the end condition only where the path stalls, backing off exponentially after failed tests
        # (skipping a test only delays the stop; it never loses the best value).
        if improved:
            wait = 1
        elif end == "safe" and max_depth is None and step >= next_test:
            proved = (_cannot_beat_max(W, V, d, cap, act, cycle, best_val, gap) if rule == "max"
                      else _cannot_beat_budget(W, V, d, cap, act, cycle, best_val, red, gap))
            if proved:
                stopped = "proved"
                break
            next_test, wait = step + wait, 2 * wait
        if rule != "max":
            own = np.maximum(cycle.crossing, d / rate)
            T_new = T - own[cand] + np.maximum(cycle.crossing[cand], (d[cand] + 1) / rate)
            c_new = ceil_samples(T_new, rate)
            uniq, idx = np.unique(c_new, return_inverse=True)
            base = peak_from_samples(W[None, :], V[None, :], d[None, :], uniq[:, None], rate, gap)
            rows = base[idx]
            own_next = peak_from_samples(W[cand], V[cand], d[cand] + 1, c_new, rate, gap)
            rows[np.arange(cand.size), cand] = own_next
            a = int(cand[np.argmin(red(rows[:, act]))])
        if max_depth is not None and d[a] + 1 >= max_depth:
            stopped = "max-depth"  # as in the authors' code, the state reaching the depth is not evaluated
            break
        d[a] += 1
    assert best is not None
    dw, lam, T, step = best
    return GreedyResult(dw, lam, best_val, T, step, np.asarray(values), stopped)
