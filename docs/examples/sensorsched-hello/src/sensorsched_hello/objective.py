"""The ``mean-variance`` objective: the average variance of the points."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from sensorsched import Objective


@dataclass(frozen=True, kw_only=True)
class MeanVariance(Objective):
    """Mean of the variances: trace / N (monotone in the Loewner order)."""

    name: ClassVar[str] = "mean-variance"

    def of_matrix(self, cov: np.ndarray) -> np.ndarray:
        return np.trace(cov, axis1=-2, axis2=-1) / cov.shape[-1]

    def of_diagonal(self, var: np.ndarray) -> np.ndarray:
        return np.mean(var, axis=-1)
