"""The coordinated search: candidates (every vehicle's dwell counts, lap and start), their exact team
value, and a local search over them.

A :class:`Candidate` gives each vehicle v

- ``dwell[v]``: observations per lap of each point its path sees (between the count it gets at v_max
  and the most its region holds at v_min);
- its lap n_v in whole sampling periods, in one of two ways. Locked laps (``ratio`` = (r_0, ..., r_K-1),
  small whole numbers): n_v = r_v m with m = max_v ceil(f_v / r_v) + ``extra``, f_v the fewest sampling
  periods v's plan fits in, so the laps keep their ratio as the dwell counts change (the ratios are the
  cycle ratios of vehicles on different paths; identical vehicles lock 1 : 1 : ... : 1). Free laps
  (``ratio`` = ()): n_v = max(f_v, ``cycle[v]``), 0 asking for the fastest. The team repeats every
  n = lcm(n_v) samples;
- ``shift[v]``: when it starts, in 1 / ``resolution`` sampling periods after its base start: for vehicles
  that fly one path with the same limits on locked 1 : 1 laps the base is the even spacing v n_0 / K
  samples, else 0; vehicle 0 starts at its theta = 0.

:class:`Search` turns a candidate into every vehicle's flight (:class:`~.flights.Fleet`, kept by key) and
scores it with :func:`~.worst_case.team_worst_case`: the planning objective's worst case over the
common sampling phase, and, to break ties on a plateau of that value (the spectral radius is a maximum,
so most moves leave it unchanged), the sum of the points' worst peaks. The local search
(:meth:`Search.descend`) tries single moves from the best candidate in a fixed order and takes the
first that improves on it (the value by more than 1e-12 relative, or the value within that and the tie
break by more than 1e-9):

1. one more observation of the worst points (largest peak first): by every vehicle that sees the point
   at once, then by each one of them;
2. one fewer observation of the least loaded points (smallest peak first), likewise;
3. one more observation of one of the two worst points for one fewer of another point, by one vehicle;
4. an observation moved from one vehicle to another over a point both see;
5. a start moved by 1 / ``start_steps`` of the lap, one sampling period, or one step of the resolution;
6. the laps: one sampling period more or less (``extra``, or one vehicle's free lap), the fastest laps,
   and a change of lock (free laps locked at a ratio, another ratio, or unlocked), which is scored with
   the best of ``start_steps`` starts of every other vehicle (scanned one vehicle after another).

It stops at a local optimum (no move improves) or when ``max_evaluations`` candidates have been scored
(every distinct candidate counts once; a repeated one is a cache hit). A candidate whose team period
exceeds ``max_team_samples`` or that a vehicle cannot fly scores infinity.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace

import numpy as np

from sensorsched import EvaluationError, Objective, Problem, Schedule, VehiclePlan
from sensorsched.evaluate import steady_state

from .flights import Fleet, Flight
from .worst_case import team_worst_case

__all__ = ["Candidate", "Scored", "Search", "ratios"]

#: Lap ratios tried for two vehicles on different paths (and 1 : 1 : ... : 1 for more).
PAIR_RATIOS = ((1, 1), (1, 2), (2, 1), (2, 3), (3, 2), (3, 4), (4, 3))


def ratios(K: int) -> tuple[tuple[int, ...], ...]:
    """The lap locks the search tries for K vehicles on different paths."""
    return PAIR_RATIOS if K == 2 else (tuple(1 for _ in range(K)),)


@dataclass(frozen=True)
class Candidate:
    """Every vehicle's dwell counts, its lap (locked ``ratio`` with ``extra`` samples, or free ``cycle``
    requests) and its start ``shift``. See the module docstring."""

    dwell: tuple[tuple[int, ...], ...]
    ratio: tuple[int, ...]
    extra: int
    cycle: tuple[int, ...]
    shift: tuple[int, ...]

    @classmethod
    def locked(cls, dwell: Sequence[Sequence[int]], ratio: Sequence[int], extra: int = 0) -> Candidate:
        K = len(dwell)
        return cls(tuple(tuple(int(x) for x in d) for d in dwell), tuple(int(r) for r in ratio), int(extra),
                   (0,) * K, (0,) * K)

    @classmethod
    def free(cls, dwell: Sequence[Sequence[int]], cycle: Sequence[int] | None = None) -> Candidate:
        K = len(dwell)
        return cls(tuple(tuple(int(x) for x in d) for d in dwell), (), 0,
                   tuple(int(c) for c in cycle) if cycle is not None else (0,) * K, (0,) * K)


@dataclass(frozen=True, eq=False)
class Scored:
    """A candidate's realisation and score: the flights (None: not flyable), each vehicle's start (arc, m),
    the planning objective's worst case ``value``, the tie break and the point peaks (worst phase)."""

    candidate: Candidate
    flights: tuple[Flight, ...] | None
    starts: tuple[float, ...]
    value: float
    tie: float
    point_peaks: np.ndarray | None

    def better_than(self, other: Scored) -> bool:
        a, b = self.value, other.value
        if not math.isfinite(a):
            return False
        if not math.isfinite(b):
            return True
        scale = max(abs(a), abs(b), 1e-300)
        if a < b - 1e-12 * scale:
            return True
        return abs(a - b) <= 1e-12 * scale and self.tie < other.tie - 1e-9 * max(abs(self.tie), abs(other.tie))

    def schedule(self) -> Schedule:
        """The team schedule this candidate flies (no bounds: the caller adds what it checked)."""
        assert self.flights is not None
        plans = [VehiclePlan(f.profile, s, f.trajectory) for f, s in zip(self.flights, self.starts, strict=True)]
        return Schedule.team(plans)


class Search:
    """Scores candidates on ``problem`` for ``objective`` (kept by candidate) and runs the local search."""

    def __init__(self, problem: Problem, objective: Objective, fleet: Fleet, *, resolution: int,
                 max_team_samples: int, max_evaluations: int, start_steps: int) -> None:
        self.problem, self.objective, self.fleet = problem, objective, fleet
        self.resolution, self.max_team_samples, self.max_evaluations = resolution, max_team_samples, max_evaluations
        self.start_steps = start_steps
        self.identical = problem.identical_vehicles
        self.fast = problem.diagonal and problem.drift_diagonal and objective.monotone
        self.cache: dict[Candidate, Scored] = {}
        self.evaluations = 0

    @property
    def exhausted(self) -> bool:
        return self.evaluations >= self.max_evaluations

    # --- realisation and score --------------------------------------------------------------------
    def laps(self, cand: Candidate) -> list[int] | None:
        """n_v of every vehicle, or None when some vehicle cannot fly its dwell counts."""
        fast = []
        for v, d in enumerate(cand.dwell):
            f = self.fleet.fastest(v, d)
            if f is None:
                return None
            fast.append(f)
        if cand.ratio:
            m = max(-(-f // r) for f, r in zip(fast, cand.ratio, strict=True)) + cand.extra
            return [r * m for r in cand.ratio]
        return [max(f, c) for f, c in zip(fast, cand.cycle, strict=True)]

    def spaced(self, cand: Candidate) -> bool:
        """Whether the base starts are the even spacing (identical vehicles on locked equal laps)."""
        return self.identical and bool(cand.ratio) and len(set(cand.ratio)) == 1

    def score(self, cand: Candidate) -> Scored:
        """The candidate's score (computed once; ``evaluations`` counts the distinct candidates)."""
        got = self.cache.get(cand)
        if got is not None:
            return got
        self.evaluations += 1
        out = self._score(cand)
        self.cache[cand] = out
        return out

    def _infinite(self, cand: Candidate) -> Scored:
        return Scored(cand, None, (), math.inf, math.inf, None)

    def _score(self, cand: Candidate) -> Scored:
        laps = self.laps(cand)
        if laps is None or math.lcm(*laps) > self.max_team_samples:
            return self._infinite(cand)
        flights = []
        for v, (d, k) in enumerate(zip(cand.dwell, laps, strict=True)):
            f = self.fleet.flight(v, d, k)
            if f is None:
                return self._infinite(cand)
            flights.append(f)
        dt = 1.0 / self.problem.rate
        K = len(flights)
        spaced = self.spaced(cand)
        starts, times = [], []
        for v, f in enumerate(flights):
            base = v * laps[0] / K if spaced else 0.0
            T = f.motion.cycle_time
            tau = math.fmod((base + cand.shift[v] / self.resolution) * dt, T)
            tau = tau + T if tau < 0 else tau
            start = 0.0 if v == 0 else float(f.motion.theta_at(tau))
            starts.append(start)
            times.append(float(f.motion.time_at(start)))
        if self.fast:
            res = team_worst_case(self.problem, [f.passes for f in flights], times, [self.objective])
            value, peaks = float(res.values[0]), res.point_peaks
        else:  # a full W or drift: the exact evaluator itself
            plans = [VehiclePlan(f.profile, s, f.trajectory) for f, s in zip(flights, starts, strict=True)]
            try:
                ex = steady_state(self.problem, Schedule.team(plans), [self.objective])
            except EvaluationError:
                return self._infinite(cand)
            value, peaks = float(ex.values[0]), ex.point_peaks
        tie = float(np.sum(peaks)) if np.all(np.isfinite(peaks)) else math.inf
        return Scored(cand, tuple(flights), tuple(starts), value, tie, peaks)

    def scan(self, cand: Candidate) -> Scored:
        """The best of ``cand`` with every other vehicle's start at each of ``start_steps`` positions over
        its lap (one vehicle after another, each keeping the best found)."""
        best = self.score(cand)
        laps = self.laps(cand)
        if laps is None:
            return best
        Q = self.resolution
        for v in range(1, len(laps)):
            step = max(1, (laps[v] * Q) // self.start_steps)
            base = best.candidate
            for j in range(1, self.start_steps):
                if self.exhausted:
                    return best
                got = self.score(replace(base, shift=_set(base.shift, v, base.shift[v] + j * step)))
                if got.better_than(best):
                    best = got
        return best

    # --- moves -------------------------------------------------------------------------------------
    def moves(self, best: Scored) -> Iterator[tuple[Candidate, bool]]:
        """Candidates one move from ``best`` in the order of the module docstring, each with whether it is
        scored with a scan of the starts."""
        c = best.candidate
        fleet = self.fleet
        K = fleet.size
        peaks = best.point_peaks if best.point_peaks is not None else np.zeros(self.problem.N)
        order = np.argsort(-np.where(np.isfinite(peaks), peaks, np.inf), kind="stable")
        where = [{int(i): k for k, i in enumerate(fleet.seen[v])} for v in range(K)]
        every = [v for v in range(K)]
        for i in order.tolist():  # 1. more of the worst points, by every vehicle that sees them, then by one
            both = [v for v in every if i in where[v]]
            if K > 1 and len(both) > 1 and all(c.dwell[v][where[v][i]] < fleet.caps[v][where[v][i]] for v in both):
                yield self._dwell_all(c, both, [where[v][i] for v in both], +1), False
            for v in range(K):
                k = where[v].get(i)
                if k is not None and c.dwell[v][k] < fleet.caps[v][k]:
                    yield self._dwell(c, v, k, +1), False
        for i in order[::-1].tolist():  # 2. less of the least loaded, by every vehicle, then by one
            both = [v for v in every if i in where[v]]
            if K > 1 and len(both) > 1 and all(c.dwell[v][where[v][i]] > fleet.floors[v][where[v][i]] for v in both):
                yield self._dwell_all(c, both, [where[v][i] for v in both], -1), False
            for v in range(K):
                k = where[v].get(i)
                if k is not None and c.dwell[v][k] > fleet.floors[v][k]:
                    yield self._dwell(c, v, k, -1), False
        for i in order[:2].tolist():  # 3. one more of the two worst points for one fewer of another point
            for v in range(K):
                k = where[v].get(i)
                if k is None or c.dwell[v][k] >= fleet.caps[v][k]:
                    continue
                for j in order[::-1].tolist():
                    m = where[v].get(j)
                    if m is not None and j != i and c.dwell[v][m] > fleet.floors[v][m]:
                        yield self._dwell(self._dwell(c, v, k, +1), v, m, -1), False
        for i in order.tolist():  # 4. moved between vehicles
            who = [v for v in range(K) if i in where[v]]
            for u in who:
                for v in who:
                    ku, kv = where[u][i], where[v][i]
                    if u != v and c.dwell[u][ku] > fleet.floors[u][ku] and c.dwell[v][kv] < fleet.caps[v][kv]:
                        yield self._dwell(self._dwell(c, u, ku, -1), v, kv, +1), False
        laps = self.laps(c) or [1] * K
        Q = self.resolution
        for v in range(1, K):  # 5. starts
            for step in (max(1, (laps[v] * Q) // self.start_steps), Q, 1):
                for sign in (1, -1):
                    yield replace(c, shift=_set(c.shift, v, c.shift[v] + sign * step)), False
        # 6. laps
        if c.ratio:
            yield replace(c, extra=c.extra + 1), False
            if c.extra > 0:
                yield replace(c, extra=c.extra - 1), False
                yield replace(c, extra=0), False
        else:
            for v in range(K):
                fast = fleet.fastest(v, c.dwell[v]) or laps[v]
                for want in (laps[v] + 1, laps[v] - 1, 0):
                    n_v = max(fast, want)
                    if n_v != laps[v]:
                        yield replace(c, cycle=_set(c.cycle, v, 0 if n_v == fast else n_v)), False
        locks: list[tuple[int, ...]] = [(1,) * K] if self.identical else list(ratios(K))
        for r in locks:
            if r != c.ratio:
                yield replace(c, ratio=r, extra=0, cycle=(0,) * K), True
        if c.ratio:
            yield replace(c, ratio=(), extra=0, cycle=(0,) * K), True

    @staticmethod
    def _dwell_all(c: Candidate, vs: Sequence[int], ks: Sequence[int], delta: int) -> Candidate:
        out = c
        for v, k in zip(vs, ks, strict=True):
            out = Search._dwell(out, v, k, delta)
        return out

    @staticmethod
    def _dwell(c: Candidate, v: int, k: int, delta: int) -> Candidate:
        d = list(c.dwell[v])
        d[k] += delta
        return replace(c, dwell=_set(c.dwell, v, tuple(d)))

    def descend(self, first: Candidate | Scored) -> Scored:
        """The local search from ``first`` (module docstring); returns the best candidate found."""
        best = first if isinstance(first, Scored) else self.score(first)
        improved = True
        while improved and not self.exhausted:
            improved = False
            tried: set[Candidate] = set()
            for cand, scan in self.moves(best):
                if cand == best.candidate or cand in tried:
                    continue
                tried.add(cand)
                if self.exhausted:
                    break
                got = self.scan(cand) if scan else self.score(cand)
                if got.better_than(best):
                    best = got
                    improved = True
                    break
        return best


def _set(t: Sequence, i: int, x: object) -> tuple:
    out = list(t)
    out[i] = x
    return tuple(out)
