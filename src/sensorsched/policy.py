"""Closed-loop schedules: a speed law that sees the estimate, instead of a fixed profile.

A scheduler may return a :class:`~sensorsched.schedule.Schedule` with a ``policy``: at every sample
instant t_k the time-domain evaluator gives the policy's :class:`Controller` each run's arc position and
its covariance after the update at t_k, and the controller sets the commanded speed for [t_k, t_k+1).
The schedule's ``profile`` is then the policy's nominal (open-loop) plan, recorded for reference; the
realised trajectory of every run is recorded with the run (``runs`` in the trial record). The exact
evaluator cannot evaluate a policy (it has no periodic steady state to find) and says so.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .problem import Problem

__all__ = ["Policy", "Controller"]


class Controller(ABC):
    """The state of a policy over B runs that advance together."""

    @abstractmethod
    def speed(self, k: int, theta: np.ndarray, cov: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Commanded speeds (B,) in m/s for [t_k, t_k+1).

        Parameters
        ----------
        k : the sample instant's index (t_k = k / rate)
        theta : (B,) arc positions (m, in [0, L)) at t_k
        cov : (B, N) variances, or (B, N, N) covariances, after the update at t_k
        v : (B,) the speed (m/s) each run arrived with (the commanded speed of the previous step, before
            any speed error)
        """


class Policy(ABC):
    """A closed-loop speed law for one vehicle."""

    @abstractmethod
    def controller(self, problem: Problem, runs: int) -> Controller:
        """A fresh controller for ``runs`` runs on ``problem`` (each starts knowing nothing of the others)."""

    def describe(self) -> Mapping[str, Any]:
        """JSON-serialisable facts about the policy for the record (its tuning)."""
        return {}
