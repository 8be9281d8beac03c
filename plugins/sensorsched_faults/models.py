"""The built-in fault models. Each draws one run's :class:`~sensorsched.faults.Realisation` from its own
generator; vehicles of a team draw independently (each has its own sensor, link and wind)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from sensorsched import FaultModel, ParameterError, Realisation

__all__ = ["Dropout", "Outage", "SpeedError"]


def _finite(field: str, x: float, *, low: float = -math.inf, high: float = math.inf, what: str = "") -> None:
    if not (isinstance(x, (int, float)) and math.isfinite(x) and low <= x <= high):
        raise ParameterError(field, f"must be {what or f'a finite number in [{low}, {high}]'}, got {x!r}")


@dataclass(frozen=True, kw_only=True)
class Dropout(FaultModel):
    """Each sample of each vehicle is lost with probability ``p``, independently (a dropped frame).

    Parameters
    ----------
    p : float
        Probability in [0, 1] that a sample is lost. ``p = 0`` is the fault-free run exactly.
    """

    name: ClassVar[str] = "dropout"
    severity_name: ClassVar[str] = "share of samples lost"
    p: float = 0.05

    def severity(self) -> float:
        return float(self.p)

    def __post_init__(self) -> None:
        _finite("p", self.p, low=0.0, high=1.0, what="a probability in [0, 1]")

    def realise(self, times: np.ndarray, vehicles: int, rng: np.random.Generator) -> Realisation:
        u = rng.random((vehicles, np.size(times)))
        return Realisation(u < self.p)


@dataclass(frozen=True, kw_only=True)
class Outage(FaultModel):
    """The sensor is off over intervals of time: given ``intervals``, or random ones.

    Random outages start as a Poisson process of ``rate`` per second (counted while the sensor is on) and
    last an exponential time of mean ``mean`` s; every sample instant inside an outage [start, end) is lost.

    Parameters
    ----------
    rate : float
        Outages per second of sensing, >= 0 (0: none).
    mean : float
        Mean outage length, s (> 0).
    intervals : list of [start, end] or None
        Explicit outages (s from the run's start, start < end); when given, ``rate`` and ``mean`` are not
        used and every vehicle is off at the same times.
    """

    name: ClassVar[str] = "outage"
    severity_name: ClassVar[str] = "share of time off (random outages)"
    rate: float = 0.01
    mean: float = 10.0
    intervals: tuple[tuple[float, float], ...] | None = None

    def severity(self) -> float:
        """The long-run share of time the sensor is off: rate mean / (1 + rate mean) (an alternating
        renewal process); NaN for explicit intervals (their share depends on the run's length)."""
        if self.intervals is not None:
            return math.nan
        return self.rate * self.mean / (1.0 + self.rate * self.mean)

    def __post_init__(self) -> None:
        _finite("rate", self.rate, low=0.0, what="a rate >= 0 per second")
        if not (isinstance(self.mean, (int, float)) and math.isfinite(self.mean) and self.mean > 0):
            raise ParameterError("mean", f"must be a positive length of time in s, got {self.mean!r}")
        for k, iv in enumerate(self.intervals or ()):
            if len(iv) != 2 or not all(math.isfinite(x) for x in iv) or not iv[0] < iv[1]:
                raise ParameterError(f"intervals[{k}]", f"must be [start, end] in s with start < end, got {list(iv)}")

    def realise(self, times: np.ndarray, vehicles: int, rng: np.random.Generator) -> Realisation:
        t = np.asarray(times, dtype=float)
        lost = np.zeros((vehicles, t.size), dtype=bool)
        if self.intervals is not None:
            for a, b in self.intervals:
                lost[:, (t >= a) & (t < b)] = True
            return Realisation(lost)
        if self.rate == 0 or t.size == 0:
            return Realisation(lost)
        end = float(t[-1])
        for v in range(vehicles):
            starts, ends = self._outages(end, rng)
            if not starts.size:
                continue
            j = np.searchsorted(starts, t, side="right") - 1  # the last outage started at or before t
            lost[v] = (j >= 0) & (t < ends[np.maximum(j, 0)])
        return Realisation(lost)

    def events(self, duration: float, vehicles: int) -> float:
        """Outages expected in a run: rate x duration per vehicle (explicit intervals: their number)."""
        if self.intervals is not None:
            return float(len(self.intervals))
        return float(self.rate) * float(duration) * vehicles

    def _outages(self, end: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """One vehicle's outages [start, end) starting up to ``end`` s, sorted and disjoint. The draws are
        those of alternating ``rng.exponential(1 / rate)`` (gap) and ``rng.exponential(mean)`` (length)
        calls until a gap passes ``end``, drawn in batches, and ``rng`` is left exactly where those calls
        would leave it (the next vehicle's outages and every later draw are the same)."""
        scale = (1.0 / self.rate, self.mean)
        n = 2 * max(16, int(1.2 * self.rate * end) + 8)  # most runs need one batch
        state = rng.bit_generator.state
        while True:
            z = rng.standard_exponential(n) * np.where(np.arange(n) % 2 == 0, scale[0], scale[1])
            # clock after each draw: gap, gap + length, gap + length + gap, ... (the loop's additions)
            clock = np.cumsum(z)
            past = np.flatnonzero(clock[0::2] > end)  # the first gap that passes the end stops the loop
            if past.size:
                k = int(past[0])  # outages 0 .. k-1 happen
                break
            n *= 2
            rng.bit_generator.state = state
        rng.bit_generator.state = state
        rng.standard_exponential(2 * k + 1)  # consume what the calls would have
        starts = clock[0 : 2 * k : 2]
        return starts, starts + z[1 : 2 * k : 2]


@dataclass(frozen=True, kw_only=True)
class SpeedError(FaultModel):
    """The vehicle flies (1 + e(t)) times the commanded speed: a constant ``bias`` plus a gust.

    The gust is ``gust`` * tanh(z(t)), z a stationary Ornstein-Uhlenbeck process of unit variance and
    correlation time ``correlation_time`` s, drawn exactly every ``hold`` s (rounded up to whole sampling
    periods) and held in between; so |e - bias| < ``gust`` always. Each run draws z(0) from its
    stationary law. Holding the gust keeps a realised run a few hundred knots long.

    Parameters
    ----------
    bias : float
        Constant relative error (e.g. -0.1: 10 % slower than commanded, a steady headwind).
    gust : float
        Amplitude of the gust, a fraction of the commanded speed (>= 0).
    correlation_time : float
        s (> 0): how slowly the gust varies.
    hold : float
        s (> 0): how long each drawn gust value holds.

    ``|bias| + gust`` must be below 1 so the vehicle always moves forward.
    """

    name: ClassVar[str] = "speed-error"
    severity_name: ClassVar[str] = "largest relative speed error |bias| + gust"
    bias: float = 0.0
    gust: float = 0.1
    correlation_time: float = 30.0
    hold: float = 5.0

    def __post_init__(self) -> None:
        _finite("bias", self.bias, low=-1.0, high=1.0)
        _finite("gust", self.gust, low=0.0, high=1.0)
        for field in ("correlation_time", "hold"):
            x = getattr(self, field)
            if not (isinstance(x, (int, float)) and math.isfinite(x) and x > 0):
                raise ParameterError(field, f"must be a positive time in s, got {x!r}")
        if abs(self.bias) + self.gust >= 1.0:
            raise ParameterError("gust", f"|bias| + gust = {abs(self.bias) + self.gust:g} must be below 1 "
                                 "(the vehicle would stop or fly backwards)")

    def severity(self) -> float:
        return abs(self.bias) + self.gust

    def realise(self, times: np.ndarray, vehicles: int, rng: np.random.Generator) -> Realisation:
        t = np.asarray(times, dtype=float)
        K = t.size
        lost = np.zeros((vehicles, K), dtype=bool)
        if K < 2:
            return Realisation(lost, np.full((vehicles, K), 1.0 + self.bias))
        dt = float(t[1] - t[0])
        block = max(int(math.ceil(self.hold / dt - 1e-9)), 1)
        n = -(-K // block)
        rho = math.exp(-block * dt / self.correlation_time)
        xi = rng.standard_normal((vehicles, n))
        z = np.empty((vehicles, n))
        z[:, 0] = xi[:, 0]
        c = math.sqrt(1.0 - rho * rho)
        for j in range(1, n):
            z[:, j] = rho * z[:, j - 1] + c * xi[:, j]
        e = self.bias + self.gust * np.tanh(z)
        return Realisation(lost, 1.0 + np.repeat(e, block, axis=1)[:, :K])
