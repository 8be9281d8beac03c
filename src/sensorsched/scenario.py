"""A trial's world: the path and footprint components beside the :class:`~sensorsched.problem.Problem`
they give. Schedulers and evaluators see only the problem; drawings and exports need the path too."""

from __future__ import annotations

from dataclasses import dataclass

from .interfaces import Footprint, Path
from .problem import Problem

__all__ = ["Scenario"]


@dataclass(frozen=True, eq=False)
class Scenario:
    """The first vehicle's ``path`` and ``footprint`` and the ``problem`` they give for one trial."""

    path: Path
    footprint: Footprint
    problem: Problem
