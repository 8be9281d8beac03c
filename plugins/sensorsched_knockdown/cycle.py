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
from sensorsched.profile import WHOLE_TOL

__all__ = ["CycleModel", "BrakingCycle", "PassCycle", "MarginCycle", "union_length", "cycle_time", "samples_per_cycle"]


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
