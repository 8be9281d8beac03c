"""Cycle time for given dwell counts (the paper's Eq. 18).

    T = (length outside every region) / v_max + sum_i max(|F_i| / v_max, d_i / rate)

Fly at v_max outside the regions; inside region i, take the longer of crossing it at v_max and dwelling
d_i sampling periods. Exact for regions that do not overlap; the robust LP realises it when each region
has enough fully covered segments to absorb its extra dwell (otherwise the LP's T is larger).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sensorsched import Problem
from sensorsched.profile import WHOLE_TOL

__all__ = ["CycleModel", "union_length", "cycle_time", "samples_per_cycle"]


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
