"""A trial's world: the path and footprint components beside the :class:`~sensorsched.problem.Problem`
they give. Schedulers and evaluators see only the problem; drawings and exports need the path too.

:meth:`Scenario.from_points` builds one from plain data (a path, a footprint, point coordinates, W)
without a spec or a plugin package of one's own; :meth:`Scenario.plan` runs any scheduler on it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .assemble import build_problem, check_W
from .errors import ScenarioError
from .interfaces import Footprint, Objective, Path, Scheduler
from .problem import Problem, Vehicle

if TYPE_CHECKING:
    from .schedule import Schedule

__all__ = ["Scenario", "check_W"]


def _component(kind: str, base: type, x: Any) -> Any:
    """A component instance from itself or a mapping ``{"type": NAME, ...parameters}`` (registered name)."""
    if isinstance(x, base):
        return x
    if isinstance(x, Mapping) and "type" in x:
        from ._internal.registry import get_registry

        cls = get_registry().get(kind, str(x["type"]))
        return cls(**{k: v for k, v in x.items() if k != "type"})
    if isinstance(x, str):
        from ._internal.registry import get_registry

        return get_registry().get(kind, x)()
    raise TypeError(f"{kind}: expected a {base.__name__}, a registered name or a mapping with a 'type', "
                    f"got {type(x).__name__}")


@dataclass(frozen=True, eq=False)
class Scenario:
    """The first vehicle's ``path`` and ``footprint`` and the ``problem`` they give for one trial."""

    path: Path
    footprint: Footprint
    problem: Problem

    @classmethod
    def from_points(
        cls,
        path: Path | Mapping[str, Any] | str,
        footprint: Footprint | Mapping[str, Any] | str,
        points: Sequence[Sequence[float]] | np.ndarray | None = None,
        W: float | Sequence[float] | np.ndarray = 1.0,
        *,
        positions: Sequence[float] | np.ndarray | None = None,
        V: float | Sequence[float] = 10.0,
        rate: float = 1.0,
        v_min: float = 0.1,
        v_max: float = 30.0,
        overlap: str = "error",
    ) -> Scenario:
        """A scenario from plain data.

        Parameters
        ----------
        path, footprint
            Components, or registered names with parameters: ``{"type": "polygon", "waypoints": [...]}``.
        points : (N, 2) array-like, m
            Planar coordinates of the points of interest; or give ``positions`` instead.
        W : float, (N,) or (N, N), per second
            Process noise: one variance for every point, the variances, or a full symmetric PSD matrix.
        positions : (N,) array-like, m
            Arc positions of points on the path (instead of ``points``).
        V : float or (N,)
            Observation noise variances (> 0).
        rate : float
            Sampling rate, Hz.
        v_min, v_max : float
            Speed limits, m/s.
        overlap : ``"error"`` or ``"allow"``
            Whether points whose sensing regions overlap are refused (as a spec's ``scenario.overlap``).

        Raises
        ------
        ScenarioError
            A point no position on the path senses, overlapping regions (``overlap="error"``), a W or V of
            the wrong shape, or invalid limits; the message names the point or the argument.
        """
        from .geometry import PathGrid

        p = _component("path", Path, path)
        f = _component("footprint", Footprint, footprint)
        L = float(p.length)
        if (points is None) == (positions is None):
            raise ScenarioError("give exactly one of points (planar coordinates, m) or positions (arc lengths, m)")
        if positions is not None:
            arc = np.mod(np.asarray(positions, dtype=float).ravel(), L)
            xy = np.asarray(p.position(arc), dtype=float).reshape(-1, 2)
        else:
            xy = np.asarray(points, dtype=float)
            if xy.ndim != 2 or xy.shape[1] != 2 or not np.all(np.isfinite(xy)):
                raise ScenarioError(f"points: expected finite (N, 2) planar coordinates in m, got shape {xy.shape}")
            arc = np.full(len(xy), math.nan)
        n = len(xy)
        if n == 0:
            raise ScenarioError("points: a scenario needs at least one point")
        if not (0 < v_min < v_max and math.isfinite(v_max)):
            raise ScenarioError(f"need 0 < v_min < v_max < inf, got v_min={v_min}, v_max={v_max}")
        if not (rate > 0 and math.isfinite(rate)):
            raise ScenarioError(f"rate: must be a positive sampling rate in Hz, got {rate}")
        Vs = np.broadcast_to(np.asarray(V, dtype=float), (n,)) if np.ndim(V) == 0 else np.asarray(V, dtype=float)
        if Vs.shape != (n,) or not np.all(np.isfinite(Vs) & (Vs > 0)):
            raise ScenarioError(f"V: need one finite variance > 0 or {n} of them")
        Wa = np.asarray(W, dtype=float)
        Wa = np.full(n, float(Wa)) if Wa.ndim == 0 else Wa
        problem = build_problem(xy, arc, [PathGrid(p, f).intervals(xy)], Vs, Wa, None, rate,
                                [Vehicle(length=L, v_min=float(v_min), v_max=float(v_max))], overlap=overlap,
                                where="points", allow="pass overlap='allow'")
        return cls(p, f, problem)

    def plan(self, scheduler: Scheduler | Mapping[str, Any] | str,
             objective: Objective | str = "spectral-radius") -> Schedule:
        """Plan ``scheduler`` (a Scheduler, a registered name, or ``{"type": NAME, ...parameters}``) on this
        scenario's problem for ``objective`` (an Objective or its registered name)."""
        s = _component("scheduler", Scheduler, scheduler)
        return s.plan(self.problem, _component("objective", Objective, objective))  # type: ignore[no-any-return]
