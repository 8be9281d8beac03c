"""The ``surveyed`` process model: measured variances read from a file named in the spec."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import ClassVar

import numpy as np

from sensorsched import ParameterError, PointSet, ProcessModel


@dataclass(frozen=True, kw_only=True)
class Surveyed(ProcessModel):
    """W_i from ``table``, a text file of one variance per line (per second), one line per point."""

    name: ClassVar[str] = "surveyed"
    table: FilePath
    variances: tuple[float, ...] = field(init=False, default=())

    def __post_init__(self) -> None:
        try:
            values = tuple(float(x) for x in FilePath(self.table).read_text().split())
        except OSError as e:
            raise ParameterError("table", f"cannot read {self.table}: {e.strerror}") from None
        except ValueError:
            raise ParameterError("table", f"{self.table} must hold one number per line") from None
        if not values or min(values) < 0:
            raise ParameterError("table", f"{self.table} must hold variances >= 0")
        object.__setattr__(self, "variances", values)  # what was read is part of the frozen value

    def covariance(self, points: PointSet, rng: np.random.Generator) -> np.ndarray:
        if len(points) > len(self.variances):
            raise ValueError(f"{self.table} has {len(self.variances)} variances for {len(points)} points")
        return np.array(self.variances[: len(points)])
