"""The first-order (linear accumulation) model of Smith, Schwager and Rus (2012) for one problem.

Point i accumulates at rate p_i at all times and is consumed at rate c_i while the vehicle is in its
sensing region F_i. With the paper's Eq. 20 read as in ``docs/paper-notes.md``:

- p_i = W_i (the diagonal of W, per second);
- c_i = T_0 W_i f_s (``noise="W"``, the default) or c_i = T_0 V_i f_s (``noise="V"``, Eq. 20 as printed);
- T_0 = (length outside every region) / v_max + sum_i max(|F_i| / v_max, 1 / f_s), the cycle time of
  Eq. 18 with one observation per point (d = 1).

The stability condition c_i tau_i >= p_i T is used in the normalised form tau_i >= kappa_i T with
kappa_i = p_i / c_i (0 when p_i = 0, where the row is void).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

if TYPE_CHECKING:  # the overlaps come from Problem.segment_overlaps; loading the plugin needs no scipy
    from scipy import sparse

from sensorsched import Problem

__all__ = ["AccumulationModel", "accumulation_model", "union_length"]


def union_length(problem: Problem) -> float:
    """Length (m) of the union of all sensing regions (:attr:`Problem.union_length`)."""
    return problem.union_length


@dataclass(frozen=True, eq=False)
class AccumulationModel:
    """Rates and constants of the first-order LP for one problem and J segments.

    Attributes
    ----------
    p : (N,) growth rates p_i = W_i (state units squared per second).
    c : (N,) consumption rates c_i (same units).
    kappa : (N,) stability ratio p_i / c_i: the LP needs tau_i >= kappa_i T (dimensionless).
    T0 : cycle time of Eq. 18 with one observation per point (s).
    overlaps : sparse (N, J) |segment_j ∩ F_i| in m.
    seg : segment length L / J in m.
    a_min, a_max : inverse-speed bounds 1 / v_max and 1 / v_min (s/m).
    extra : (N,) s, a margin on the stability rows, tau_i >= kappa_i T + extra_i (0 for Smith et al.'s LP).
    """

    p: np.ndarray
    c: np.ndarray
    kappa: np.ndarray
    T0: float
    overlaps: sparse.csr_array
    seg: float
    a_min: float
    a_max: float
    extra: np.ndarray | None = None

    def extra_of(self, i: int) -> float:
        """extra_i in s (0 without a margin)."""
        return 0.0 if self.extra is None else float(self.extra[i])


def accumulation_model(problem: Problem, segments: int,
                       noise: Literal["W", "V"] = "W") -> AccumulationModel:
    """Build the first-order model of ``problem`` on ``segments`` equal segments (see module docstring)."""
    v_max, rate = problem.v_max, problem.rate
    F = problem.region_lengths
    outside = max(problem.length - union_length(problem), 0.0)
    T0 = outside / v_max + float(np.sum(np.maximum(F / v_max, 1.0 / rate)))
    p = problem.W_diag.astype(float)
    c = T0 * rate * (p if noise == "W" else problem.V)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(p > 0, p / c, 0.0)
    return AccumulationModel(p=p, c=c, kappa=kappa, T0=T0, overlaps=problem.segment_overlaps(segments),
                             seg=problem.length / segments, a_min=1.0 / v_max, a_max=1.0 / problem.v_min)
