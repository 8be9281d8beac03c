"""Build a trial's Scenario from a validated spec: components by name, points, W, with per-trial seeds."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ScenarioError
from .geometry import PathGrid
from .interfaces import Footprint, Path, ProcessModel
from .intervals import find_overlaps
from .points import draw_positions
from .problem import Point, PointSet, Problem
from .registry import Registry, get_registry
from .scenario import Scenario
from .spec import Spec, build_component

__all__ = ["World", "world_of", "build_scenario", "build_problem", "trial_generators", "initial_covariance"]


def trial_generators(seed: int, trial: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Generators for a trial's points and its process noise, derived by SeedSequence spawning.

    Trial ``t`` of seed ``s`` is ``SeedSequence(s).spawn(...)[t]``, whatever the number of trials, the
    sweep point or the order of execution; its two children drive the points and W respectively.
    """
    ss = np.random.SeedSequence(seed, spawn_key=(trial,))
    a, b = ss.spawn(2)
    return np.random.default_rng(a), np.random.default_rng(b)


@dataclass(frozen=True, eq=False)
class World:
    """The fixed part of a sweep point: components and the path grid used for sensing intervals."""

    path: Path
    footprint: Footprint
    process: ProcessModel
    grid: PathGrid
    #: per-sweep-point cache of built components (e.g. scheduler instances), filled by the trial runner
    cache: dict = field(default_factory=dict)


def world_of(spec: Spec, registry: Registry | None = None, source: str = "<spec>") -> World:
    reg = registry or get_registry()
    sc = spec.scenario
    path = build_component("path", sc.path, registry=reg, source=source, field="scenario.path")
    footprint = build_component("footprint", sc.footprint, registry=reg, source=source, field="scenario.footprint")
    process = build_component("process", sc.process, registry=reg, source=source, field="scenario.process")
    return World(path, footprint, process, PathGrid(path, footprint))  # type: ignore[arg-type]


def _check_W(W: np.ndarray, n: int) -> np.ndarray:
    W = np.asarray(W, dtype=float)
    if W.shape not in ((n,), (n, n)):
        raise ScenarioError(f"scenario.process: W has shape {W.shape} for {n} points")
    if not np.all(np.isfinite(W)):
        raise ScenarioError("scenario.process: W has a non-finite entry")
    if W.ndim == 1:
        if np.any(W < 0):
            raise ScenarioError("scenario.process: W has a negative variance")
        return W
    scale = max(1.0, float(np.abs(W).max()))
    if np.abs(W - W.T).max() > 1e-12 * scale:
        raise ScenarioError("scenario.process: W is not symmetric")
    if np.linalg.eigvalsh(0.5 * (W + W.T))[0] < -1e-10 * scale:
        raise ScenarioError("scenario.process: W is not positive semi-definite")
    return 0.5 * (W + W.T)


def build_scenario(spec: Spec, trial: int, world: World) -> Scenario:
    """The scenario of ``trial``: explicit or random points, their sensing intervals, W and V."""
    sc = spec.scenario
    rng_points, rng_process = trial_generators(spec.seed, trial)
    path, grid = world.path, world.grid
    L = float(path.length)
    pts = sc.points
    own_V: list[float | None]
    if pts.explicit is not None:
        xy, arc, own_V = [], [], []
        for p in pts.explicit:
            if p.position is not None:
                arc.append(float(np.mod(p.position, L)))
                xy.append(path.position(np.array(p.position)))
            else:
                arc.append(float("nan"))
                xy.append(np.asarray(p.xy, dtype=float))
            own_V.append(p.V)
        xy_a = np.array(xy, dtype=float).reshape(-1, 2)
        arc_a = np.array(arc)
        d = np.linalg.norm(xy_a[:, None] - xy_a[None, :], axis=-1)
        np.fill_diagonal(d, np.inf)
        if np.any(d < 1e-9):
            a, b = (int(x) for x in np.unravel_index(int(np.argmin(d)), d.shape))
            raise ScenarioError(f"scenario.points.explicit[{max(a, b)}]: duplicates point {min(a, b)}")
        intervals = grid.intervals(xy_a)
        for i, ivs in enumerate(intervals):
            if not ivs:
                raise ScenarioError(f"scenario.points.explicit[{i}]: no position on the path puts this point "
                                    "inside the footprint")
    else:
        n = int(pts.count)  # type: ignore[arg-type]
        arc_a, intervals = draw_positions(grid, n, rng_points, sampler=pts.sampler, max_attempts=pts.max_attempts)
        xy_a = path.position(arc_a)
        own_V = [None] * n
    n = len(intervals)
    if sc.overlap == "error":
        clash = find_overlaps(intervals, L)
        if clash:
            first, second = clash[0]
            raise ScenarioError(f"scenario.points: the sensing regions of points {first} and {second} overlap "
                                "(set scenario.overlap: allow to accept overlapping regions)")
    sv = sc.sensor.V
    V = [float(v) if v is not None else float(sv[i] if isinstance(sv, list) else sv) for i, v in enumerate(own_V)]
    W = _check_W(world.process.covariance(PointSet(xy_a, arc_a, L), rng_process), n)
    points = tuple(
        Point((float(xy_a[i, 0]), float(xy_a[i, 1])), float(arc_a[i]), tuple(intervals[i]), V[i]) for i in range(n)
    )
    problem = Problem.of(points, W, rate=sc.sensor.rate, length=L, v_min=sc.vehicle.v_min, v_max=sc.vehicle.v_max)
    return Scenario(path, world.footprint, problem)


def initial_covariance(spec: Spec, problem: Problem) -> np.ndarray:
    """The evaluation's initial covariance: (N,) variances or (N, N)."""
    ic = spec.evaluation.initial_covariance
    n = problem.N
    if ic == "V":
        return problem.V.copy()
    if hasattr(ic, "W"):
        return float(ic.W) * (problem.W_diag if problem.diagonal else problem.W_matrix)
    a = np.asarray(ic, dtype=float)
    if a.ndim == 0:
        return np.full(n, float(a))
    if a.shape not in ((n,), (n, n)):
        raise ScenarioError(f"evaluation.initial_covariance: shape {a.shape} does not fit {n} points")
    if a.ndim == 2 and np.linalg.eigvalsh(0.5 * (a + a.T))[0] < -1e-10 * max(1.0, float(np.abs(a).max())):
        raise ScenarioError("evaluation.initial_covariance: not positive semi-definite")
    if a.ndim == 1 and np.any(a < 0):
        raise ScenarioError("evaluation.initial_covariance: negative variance")
    return a


def build_problem(spec: Spec, trial: int, world: World) -> Problem:
    """The problem of ``trial`` (:func:`build_scenario` without the components)."""
    return build_scenario(spec, trial, world).problem
