"""Cycle time for given dwell counts (the paper's Eq. 18).

    T = (length outside every region) / v_max + sum_i max(|F_i| / v_max, d_i / rate)

Fly at v_max outside the regions; inside region i, take the longer of crossing it at v_max and dwelling
d_i sampling periods. Exact for regions that do not overlap; the robust LP realises it when each region
has enough fully covered segments to absorb its extra dwell (otherwise the LP's T is larger).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sensorsched import Problem
from sensorsched.flying import fly, turn_envelope
from sensorsched.intervals import pieces
from sensorsched.profile import WHOLE_TOL, VelocityProfile
from sensorsched.trajectory import Trajectory, capped_times

__all__ = ["CycleModel", "BrakingCycle", "TurnCycle", "PassCycle", "MarginCycle", "union_length", "cycle_time",
           "samples_per_cycle", "ramp_loss"]


def union_length(problem: Problem) -> float:
    """Length (m) of the union of all sensing regions (:attr:`Problem.union_length`)."""
    return problem.union_length


def samples_per_cycle(cycle_time: float, rate: float) -> int:
    """c = ceil(T rate) for one cycle time T (s): :func:`sensorsched.ceil_samples` in Python floats, the
    same arithmetic (a product within 1e-9, relative, of a whole number is that number)."""
    x = cycle_time * rate
    r = round(x)
    return r if abs(x - r) <= WHOLE_TOL * max(1.0, abs(x)) else math.ceil(x)


def cycle_time(region_lengths: np.ndarray, free_length: float, dwell: np.ndarray, rate: float,
               v_max: float) -> np.ndarray:
    """Eq. 18: cycle time (s) for dwell counts ``dwell`` of shape B + (N,); returns shape B.

    Parameters
    ----------
    region_lengths : (N,) m
        |F_i|.
    free_length : float, m
        Length of the path outside every region.
    dwell : int array B + (N,)
        Observations per cycle d_i.
    rate : float, Hz
    v_max : float, m/s
    """
    d = np.asarray(dwell, dtype=float)
    return free_length / v_max + np.sum(np.maximum(np.asarray(region_lengths) / v_max, d / rate), axis=-1)


@dataclass(frozen=True)
class CycleModel:
    """Eq. 18 for one problem: |F_i| (N,) in m, free length in m, rate in Hz, v_max in m/s."""

    region_lengths: np.ndarray
    free_length: float
    rate: float
    v_max: float

    @classmethod
    def of(cls, problem: Problem) -> CycleModel:
        return cls(np.asarray(problem.region_lengths, dtype=float), problem.length - union_length(problem),
                   float(problem.rate), float(problem.v_max))

    def __call__(self, dwell: np.ndarray) -> np.ndarray:
        """Cycle time (s) for dwell counts of shape B + (N,); returns shape B."""
        return cycle_time(self.region_lengths, self.free_length, dwell, self.rate, self.v_max)

    @property
    def crossing(self) -> np.ndarray:
        """|F_i| / v_max in s, (N,)."""
        return self.region_lengths / self.v_max

    @property
    def eq18(self) -> bool:
        """True for the paper's Eq. 18 itself (the accelerator relies on its form)."""
        return type(self) is CycleModel

    def own(self, dwell: np.ndarray) -> np.ndarray:
        """Each point's term of the cycle time (s) at ``dwell``: max(|F_i| / v_max, d_i / rate); (N,).
        T is the free stretch's time plus their sum, and each term is at least d_i / rate."""
        return np.maximum(self.crossing, np.asarray(dwell) / self.rate)

    def moved_times(self, dwell: np.ndarray, movers: np.ndarray, cycle_time: float) -> np.ndarray:
        """Cycle time (s) after one more observation of each of ``movers``, from ``cycle_time`` at ``dwell``."""
        own = self.own(dwell)
        return cycle_time - own[movers] + np.maximum(self.crossing[movers], (dwell[movers] + 1) / self.rate)


@dataclass(frozen=True)
class BrakingCycle(CycleModel):
    """Eq. 18 with the cost of braking into and accelerating out of each dwell (acceleration ``a_max``).

    A dwell of d_i > rate |F_i| / v_max sampling periods is flown at u_i = |F_i| rate / d_i across the
    region (the robust LP spreads it), and a vehicle that brakes from v_max to u_i at a_max before the
    region and accelerates back after it loses (v_max - u_i)^2 / (2 a_max v_max) seconds on each ramp:
    the ramp covers (v_max^2 - u_i^2) / (2 a_max) m in 2 / (v_max + u_i) s per m instead of 1 / v_max.
    Point i's term is max(|F_i| / v_max, d_i / rate) + (v_max - u_i)^2 / (a_max v_max). A model (the
    ramps may overlap where regions are close): the bound is recomputed from the flown trajectory.
    """

    a_max: float = float("inf")

    @classmethod
    def braking(cls, problem: Problem, a_max: float) -> BrakingCycle:
        base = CycleModel.of(problem)
        return cls(base.region_lengths, base.free_length, base.rate, base.v_max, float(a_max))

    def own(self, dwell: np.ndarray) -> np.ndarray:
        d = np.asarray(dwell, dtype=float)
        dwelling = d / self.rate > self.crossing
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(dwelling, self.region_lengths * self.rate / np.maximum(d, 1.0), self.v_max)
        ramps = (self.v_max - np.minimum(u, self.v_max)) ** 2 / (self.a_max * self.v_max)
        return np.maximum(self.crossing, d / self.rate) + ramps

    def __call__(self, dwell: np.ndarray) -> np.ndarray:
        return self.free_length / self.v_max + np.sum(self.own(dwell), axis=-1)

    def moved_times(self, dwell: np.ndarray, movers: np.ndarray, cycle_time: float) -> np.ndarray:
        moved = np.repeat(np.asarray(dwell)[None, :], movers.size, axis=0)
        moved[np.arange(movers.size), movers] += 1
        return np.asarray(self(moved), dtype=float)


def ramp_loss(w: np.ndarray, u: np.ndarray, a_max: float | None, j_max: float | None) -> np.ndarray:
    """Time (s) lost by changing speed from ``w`` to ``u`` < ``w`` (m/s, broadcast) on a stretch that would
    otherwise be flown at ``w``: the change takes t s over (w + u) t / 2 m, which ``w`` covers in
    (w + u) t / (2 w) s, so the loss is t (w - u) / (2 w); t = (w - u) / a_max at a_max alone, and under a
    jerk limit the S-curve's (w - u) / a_max + a_max / j_max (or 2 sqrt((w - u) / j_max) when the change is
    below a_max^2 / j_max). 0 without an acceleration limit (the speed jumps) or when u >= w."""
    dv = np.maximum(np.asarray(w, dtype=float) - u, 0.0)
    if a_max is None:
        return np.zeros(np.shape(dv))
    if j_max is None:
        t = dv / a_max
    else:
        t = np.where(dv >= a_max * a_max / j_max, dv / a_max + a_max / j_max, 2.0 * np.sqrt(dv / j_max))
    return t * dv / (2.0 * np.asarray(w, dtype=float))


@dataclass(frozen=True)
class TurnCycle(CycleModel):
    """Eq. 18 on the speed the vehicle's turns leave it, with the braking into and out of every dwell.

    Without a plan the vehicle flies its path at w(theta), the fastest below v_max and its turn caps within
    ``a_max`` (:func:`sensorsched.flying.turn_envelope`; it brakes to v_min at every corner). A dwell of d_i
    samples is planned (the robust LP) at u_i = |F_i| rate / d_i across region i, and flown at min(w, u_i)
    there; the vehicle brakes from w at the region's entry to u_i before it and accelerates back after it
    (:func:`ramp_loss`, with the S-curve's longer change under ``j_max``). Point i's term is the time over
    F_i at min(w, u_i) (at least |F_i| / u_i = d_i / rate) plus the two ramps; the rest of the cycle is w's
    time outside every region (under ``j_max``, that of the S-curve :func:`sensorsched.flying.fly` makes of
    v_max, whose extra time over each region is added to its term, so that the model is that S-curve's
    cycle time when no point dwells). It grows with every dwell count, and each term is at least d_i / rate. A
    model (ramps of close regions may overlap): the bound is recomputed from the flown trajectory. With
    w = v_max everywhere (no turn caps, no jerk limit) it is :class:`BrakingCycle`'s model.
    """

    a_max: float | None = None
    j_max: float | None = None
    envelope: Trajectory | None = None
    starts: np.ndarray = field(default_factory=lambda: np.zeros(0))  # region pieces (P,), sorted by point
    ends: np.ndarray = field(default_factory=lambda: np.zeros(0))
    first: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # each point's first piece (N,)
    count: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # and its number of pieces
    w_in: np.ndarray = field(default_factory=lambda: np.zeros(0))  # w at each region's entry and exit (N,)
    w_out: np.ndarray = field(default_factory=lambda: np.zeros(0))
    free_time: float = 0.0
    jerk_extra: np.ndarray = field(default_factory=lambda: np.zeros(0))  # the S-curve's extra time per region (N,)

    @classmethod
    def turns(cls, problem: Problem) -> TurnCycle:
        """The model of ``problem``'s (first) vehicle: its turn caps, ``a_max`` and ``j_max``."""
        base = CycleModel.of(problem)
        vehicle = problem.vehicle
        env = turn_envelope(vehicle)
        a, b, who = pieces(problem.intervals, problem.length)
        order = np.argsort(who, kind="stable")
        a, b, who = a[order], b[order], who[order]
        n = problem.N
        count = np.bincount(who, minlength=n)
        first = np.concatenate([[0], np.cumsum(count)[:-1]]).astype(np.int64)
        L = problem.length
        enter = np.array([p.intervals[0].start for p in problem.points], dtype=float)
        leave = np.array([p.intervals[0].end for p in problem.points], dtype=float)
        w_in = np.asarray(env.point_speeds(np.mod(enter, L)), dtype=float)
        w_out = np.asarray(env.point_speeds(np.mod(leave, L)), dtype=float)
        inside = capped_times(env, a, b, np.full(a.size, np.inf))
        free_time = max(env.cycle_time - float(np.sum(inside)), 0.0)
        extra = np.zeros(n)
        if vehicle.j_max is not None:  # the S-curves of the turns themselves take longer, in and out of regions
            sc = fly(VelocityProfile(np.array([1.0 / vehicle.v_max]), L), vehicle)
            t_a = np.asarray(sc.time_at(a), dtype=float)
            t_b = np.where(b >= L, sc.cycle_time, np.asarray(sc.time_at(np.minimum(b, L * (1 - 1e-16))), dtype=float))
            free_time = max(sc.cycle_time - float(np.sum(t_b - t_a)), 0.0)
            extra = np.maximum(np.bincount(who, weights=(t_b - t_a) - inside, minlength=n), 0.0)
        return cls(base.region_lengths, base.free_length, base.rate, base.v_max, vehicle.a_max, vehicle.j_max, env,
                   a, b, first, count.astype(np.int64), w_in, w_out, free_time, extra)

    def _speeds(self, idx: np.ndarray, d: np.ndarray) -> np.ndarray:
        """The planned speed u (m/s) across the region of each point ``idx`` at ``d`` samples."""
        F = self.region_lengths[idx]
        dwelling = d / self.rate > F / self.v_max
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(dwelling, F * self.rate / np.maximum(d, 1.0), self.v_max)

    def _own(self, idx: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Each (point, dwell count) pair's term (s); flat arrays of one shape."""
        assert self.envelope is not None
        u = self._speeds(idx, d)
        n = self.count[idx]
        pair = np.repeat(np.arange(idx.size), n)
        piece = np.repeat(self.first[idx], n) + (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n))
        tau = capped_times(self.envelope, self.starts[piece], self.ends[piece], u[pair])
        region = np.zeros(idx.size)
        np.add.at(region, pair, tau)
        ramps = (ramp_loss(self.w_in[idx], u, self.a_max, self.j_max)
                 + ramp_loss(self.w_out[idx], u, self.a_max, self.j_max))
        extra = self.jerk_extra[idx] if self.jerk_extra.size else 0.0
        return np.maximum(region, d / self.rate) + ramps + extra

    @property
    def crossing(self) -> np.ndarray:
        """Each region's time (s) at w, no dwell; (N,)."""
        n = self.region_lengths.size
        return self._own(np.arange(n), np.zeros(n))

    def own(self, dwell: np.ndarray) -> np.ndarray:
        d = np.asarray(dwell, dtype=float)
        idx = np.broadcast_to(np.arange(d.shape[-1]), d.shape)
        return self._own(idx.ravel(), d.ravel()).reshape(d.shape)

    def __call__(self, dwell: np.ndarray) -> np.ndarray:
        return self.free_time + np.sum(self.own(dwell), axis=-1)

    def moved_times(self, dwell: np.ndarray, movers: np.ndarray, cycle_time: float) -> np.ndarray:
        own = np.repeat(self.own(dwell)[None, :], movers.size, axis=0)
        own[np.arange(movers.size), movers] = self._own(movers, np.asarray(dwell, dtype=float)[movers] + 1.0)
        return np.asarray(self.free_time + np.sum(own, axis=-1), dtype=float)


@dataclass(frozen=True)
class PassCycle(CycleModel):
    """The time between passes of a team of ``vehicles`` identical vehicles spaced evenly in time on one
    path: the cycle time of ``base`` divided by the team size. Lemma 3 holds with it in place of T (each
    point gets a series of d_i observations per pass, and the passes are T / K apart)."""

    base: CycleModel = field(default=None)  # type: ignore[assignment]
    vehicles: int = 1

    @classmethod
    def of_team(cls, base: CycleModel, vehicles: int) -> PassCycle:
        return cls(base.region_lengths, base.free_length, base.rate, base.v_max, base, int(vehicles))

    def own(self, dwell: np.ndarray) -> np.ndarray:
        return self.base.own(dwell) / self.vehicles

    def __call__(self, dwell: np.ndarray) -> np.ndarray:
        return self.base(dwell) / self.vehicles

    def moved_times(self, dwell: np.ndarray, movers: np.ndarray, cycle_time: float) -> np.ndarray:
        return self.base.moved_times(dwell, movers, cycle_time * self.vehicles) / self.vehicles


@dataclass(frozen=True)
class MarginCycle(CycleModel):
    """A plan with ``margin`` m extra samples in every pass, bounded as if m of them were lost.

    Each point dwells d_i + m samples; the bound counts d_i. With at most m samples of a pass lost, the
    first successful update of a pass is at most m sampling periods later in its pass than the one
    before, and since an update never grows a variance by more than it would have grown unobserved,
    the worst case puts the d_i successes first: Lemma 3 with the gap ceil(T rate) + 1 - d_i + m. The
    greedy sees that as a cycle of T(d + m) + m / rate (one sample count more per lost sample), so the
    cycle model is all that changes.
    """

    base: CycleModel = field(default=None)  # type: ignore[assignment]
    margin: int = 0

    @classmethod
    def of_margin(cls, base: CycleModel, margin: int) -> MarginCycle:
        return cls(base.region_lengths, base.free_length, base.rate, base.v_max, base, int(margin))

    def own(self, dwell: np.ndarray) -> np.ndarray:
        # at least d_i / rate, and T minus any point's term still bounds the rest (the end condition's use)
        return self.base.own(np.asarray(dwell) + self.margin)

    def __call__(self, dwell: np.ndarray) -> np.ndarray:
        return self.base(np.asarray(dwell) + self.margin) + self.margin / self.rate

    def moved_times(self, dwell: np.ndarray, movers: np.ndarray, cycle_time: float) -> np.ndarray:
        moved = np.repeat(np.asarray(dwell)[None, :], movers.size, axis=0)
        moved[np.arange(movers.size), movers] += 1
        return np.asarray(self(moved), dtype=float)
