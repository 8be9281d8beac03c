"""The ``burst-loss`` fault model: lost frames that come in bursts (a two-state Gilbert-Elliott channel)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from sensorsched import FaultModel, ParameterError, Realisation


@dataclass(frozen=True, kw_only=True)
class BurstLoss(FaultModel):
    """The link is good or bad; every sample in the bad state is lost. Per sampling period the link turns
    bad with probability ``p_bad`` and good again with probability ``p_good``, so bursts last 1 / p_good
    samples on average and the long-run share of lost samples is p_bad / (p_bad + p_good)."""

    name: ClassVar[str] = "burst-loss"
    severity_name: ClassVar[str] = "share of samples lost"
    p_bad: float = 0.02
    p_good: float = 0.2

    def __post_init__(self) -> None:
        for field in ("p_bad", "p_good"):
            p = getattr(self, field)
            if not (isinstance(p, (int, float)) and 0.0 < p <= 1.0):
                raise ParameterError(field, f"must be a probability in (0, 1], got {p!r}")

    def severity(self) -> float:
        return self.p_bad / (self.p_bad + self.p_good)

    def realise(self, times: np.ndarray, vehicles: int, rng: np.random.Generator) -> Realisation:
        u = rng.random((vehicles, np.size(times)))
        lost = np.zeros(u.shape, dtype=bool)
        bad = rng.random(vehicles) < self.severity()  # the first state from the long-run law
        for k in range(u.shape[1]):
            lost[:, k] = bad
            bad = np.where(bad, u[:, k] >= self.p_good, u[:, k] < self.p_bad)
        return Realisation(lost)
