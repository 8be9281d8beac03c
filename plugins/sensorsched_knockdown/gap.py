"""Gap conventions of the worst-case bound: how long a point's variance grows between its observations.

The cycle map of Lemma 3 (:mod:`.bound`) lets the variance of a point grow for ``step`` seconds between
the d observations of a series and for ``after`` seconds from the last observation of a series to the
first of the next, with c = ceil(T rate) the most sampling periods in a cycle of T seconds. The paper's
text and the authors' code differ in these two times; each convention is one small frozen class here,
and the rest of the plugin asks it instead of branching on its name.

``corrected`` (default, :class:`Corrected`)
    step = 1 / rate, after = T_wc = (c + 1 - d) / rate. Tight and valid (paper notes, Lemma 3).
``published-2019`` (:class:`Published2019`)
    The authors' oldest code: step = 1 s (growth W_i, not W_i / rate, between observations of a series)
    and after = c / rate whatever d is. Valid but loose for d >= 2 (identical in step to ``corrected``
    at 1 Hz).
``published-2020`` (:class:`Published2020`)
    Later commits, literally: step = 1 s and after = c / rate - d (seconds minus a count); at 1 Hz that
    is (c - d) / rate, one sampling period short, so simulated peaks can exceed it. Only for the
    investigation of the published figures; not a bound.

Every method takes numpy arrays (broadcast together) or Python numbers and does the same floating-point
operations for both, so that the array and the scalar paths of the accelerator give the same bits.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

__all__ = ["GapConvention", "GAP_CONVENTIONS", "Gap", "Corrected", "Published2019", "Published2020",
           "gap_convention"]

GapConvention = Literal["corrected", "published-2019", "published-2020"]
GAP_CONVENTIONS: tuple[str, ...] = ("corrected", "published-2019", "published-2020")


@dataclass(frozen=True)
class Gap:
    """One gap convention (module docstring). Stateless: instances of a class are equal.

    Attributes
    ----------
    name : str
        The spec-facing name.
    safe_end : bool
        The greedy's safe end condition is proved for this convention: the peak, extended by
        :meth:`clamp`, falls with d and grows with c.
    fills_cycle : bool
        (d - 1) step + after = c / rate: the series and the gap after it fill exactly the c sampling
        periods of a cycle, so one more observation moves one period from the gap into the series. The
        accelerator's closed-form proofs assume it.
    """

    name: ClassVar[str]
    safe_end: ClassVar[bool]
    fills_cycle: ClassVar[bool]

    # --- the cycle map ------------------------------------------------------------------------------
    def step(self, rate: float) -> float:
        """Growth time (s) between two observations of a series."""
        raise NotImplementedError

    def after(self, samples: Any, dwell: Any, rate: float) -> Any:
        """Growth time (s) from the last observation of a series to the first of the next.

        ``samples``: c = ceil(T rate); ``dwell``: d >= 1; broadcast together (or Python numbers).
        """
        raise NotImplementedError

    def clamp(self, dwell: Any, samples: Any, rate: float) -> Any:
        """The largest dwell count not above ``dwell`` whose gap after the series is not negative.

        A real schedule always has d <= c; the bound is extended to larger d by its value there (for
        ``corrected`` the peak under continuous sampling), which keeps it non-increasing in d and
        non-decreasing in c. Arrays only.
        """
        return dwell

    # --- the closed form of the accelerator (:class:`~sensorsched_knockdown.accel.table.PeakTable`) ---
    def unit(self, W: Any, rate: float) -> Any:
        """Growth in one step, step W, computed as the closed form takes it (array or Python float)."""
        raise NotImplementedError

    def excess(self, samples: Any, dwell: Any, rate: float) -> Any:
        """(after - step) / step: the growth after the series beyond one step, in steps."""
        raise NotImplementedError

    def samples_at(self, excess: np.ndarray, dwell: np.ndarray, rate: float) -> np.ndarray:
        """The sample count c whose :meth:`excess` is ``excess`` (a guide for searches, never trusted)."""
        raise NotImplementedError

    def least_excess(self, rest: np.ndarray, dwell: np.ndarray, rate: float) -> np.ndarray | None:
        """A lower bound (s) on after - step for every dwell count >= ``dwell`` of a point whose cycle has
        ``rest`` seconds outside its own term of Eq. 18 (or more); None where none is known."""
        return None


@dataclass(frozen=True)
class Corrected(Gap):
    """step = 1 / rate, after = (c + 1 - d) / rate: Lemma 3 as corrected (tight and valid)."""

    name: ClassVar[str] = "corrected"
    safe_end: ClassVar[bool] = True
    fills_cycle: ClassVar[bool] = True

    def step(self, rate: float) -> float:
        return 1.0 / rate

    def after(self, samples: Any, dwell: Any, rate: float) -> Any:
        return (samples + 1.0 - dwell) / rate

    def clamp(self, dwell: Any, samples: Any, rate: float) -> Any:
        return np.minimum(dwell, samples)

    def unit(self, W: Any, rate: float) -> Any:
        return W / rate

    def excess(self, samples: Any, dwell: Any, rate: float) -> Any:
        return samples - dwell

    def samples_at(self, excess: np.ndarray, dwell: np.ndarray, rate: float) -> np.ndarray:
        # The excess counts sampling periods here, so c is dwell + excess; the accelerator has always
        # scaled it by the rate, which is the same at 1 Hz. Only a guide (every guess is checked), kept
        # as it is so that the accelerator does the same work.
        return dwell + excess * rate

    def least_excess(self, rest: np.ndarray, dwell: np.ndarray, rate: float) -> np.ndarray | None:
        return rest  # (c - d) / rate >= T - d / rate >= rest


@dataclass(frozen=True)
class Published2019(Gap):
    """step = 1 s, after = c / rate: the authors' oldest code (valid, loose for d >= 2)."""

    name: ClassVar[str] = "published-2019"
    safe_end: ClassVar[bool] = True
    fills_cycle: ClassVar[bool] = False

    def step(self, rate: float) -> float:
        return 1.0

    def after(self, samples: Any, dwell: Any, rate: float) -> Any:
        return samples / rate

    def unit(self, W: Any, rate: float) -> Any:
        return W

    def excess(self, samples: Any, dwell: Any, rate: float) -> Any:
        return samples / rate - 1.0

    def samples_at(self, excess: np.ndarray, dwell: np.ndarray, rate: float) -> np.ndarray:
        return rate * (excess + 1.0)

    def least_excess(self, rest: np.ndarray, dwell: np.ndarray, rate: float) -> np.ndarray | None:
        return rest + dwell / rate - 1.0  # c / rate - 1 >= T - 1 >= rest + d / rate - 1


@dataclass(frozen=True)
class Published2020(Gap):
    """step = 1 s, after = c / rate - d: the authors' later code (one sampling period short; not a bound)."""

    name: ClassVar[str] = "published-2020"
    safe_end: ClassVar[bool] = False
    fills_cycle: ClassVar[bool] = False

    def step(self, rate: float) -> float:
        return 1.0

    def after(self, samples: Any, dwell: Any, rate: float) -> Any:
        return samples / rate - dwell

    def clamp(self, dwell: Any, samples: Any, rate: float) -> Any:
        return np.minimum(dwell, np.floor(np.asarray(samples) / rate))

    def unit(self, W: Any, rate: float) -> Any:
        return W

    def excess(self, samples: Any, dwell: Any, rate: float) -> Any:
        return samples / rate - dwell - 1.0

    def samples_at(self, excess: np.ndarray, dwell: np.ndarray, rate: float) -> np.ndarray:
        return rate * (excess + dwell + 1.0)


_GAPS: dict[str, Gap] = {g.name: g for g in (Corrected(), Published2019(), Published2020())}


def gap_convention(gap: str | Gap) -> Gap:
    """The convention named ``gap`` (one of :data:`GAP_CONVENTIONS`); a :class:`Gap` is returned as is."""
    if isinstance(gap, Gap):
        return gap
    try:
        return _GAPS[gap]
    except (KeyError, TypeError):
        raise ValueError(f"unknown gap convention {gap!r}; choose one of {', '.join(GAP_CONVENTIONS)}") from None
