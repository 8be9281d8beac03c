"""The experiment as data: what :func:`~.resolve.resolve` makes of a spec, and how a trial of it is built.

An :class:`Experiment` is the spec as validated, its digest and its sweep points. A :class:`SweepPoint`
holds the point's typed settings (:class:`PointSettings`: the scenario and evaluation sections with the
sweep's values set, the seed, ``on_error``) and its built components (path, footprint, process model,
schedulers, objectives, evaluators, the fleet), never the Spec: workers receive the points pickled
(:func:`~.trial.experiment_payload`) and parse or build nothing again. :meth:`SweepPoint.problem` turns a
trial index into the trial's Problem (random or given points, their sensing intervals per vehicle, W and
the drift) with the trial's own generators (:func:`trial_generators`), through
:func:`sensorsched.assemble.build_problem`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..assemble import build_problem
from ..errors import PluginFailure, ScenarioError
from ..geo import GeoOrigin
from ..geometry import PathGrid
from ..interfaces import Evaluator, Footprint, Objective, Path, ProcessModel, Scheduler
from ..problem import PointSet, Problem, Vehicle
from ..scenario import Scenario
from .boundary import guard
from .points import draw_positions
from .spec import EvaluationSpec, ScenarioSpec, Spec

__all__ = ["Experiment", "SweepPoint", "PointSettings", "PlannedScheduler", "FleetVehicle", "trial_generators",
           "initial_covariance"]


def trial_generators(seed: int, trial: int) -> tuple[np.random.Generator, np.random.Generator]:
    """Generators for a trial's points and its process noise, derived by SeedSequence spawning.

    Trial ``t`` of seed ``s`` is ``SeedSequence(s).spawn(...)[t]``, whatever the number of trials, the
    sweep point or the order of execution; its two children drive the points and W respectively.
    """
    ss = np.random.SeedSequence(seed, spawn_key=(trial,))
    a, b = ss.spawn(2)
    return np.random.default_rng(a), np.random.default_rng(b)


@dataclass(frozen=True, eq=False)
class PlannedScheduler:
    """One scheduler entry of a sweep point: its ``label``, registered ``plugin`` name, the built
    ``scheduler`` and the objectives it plans for (one schedule each)."""

    label: str
    plugin: str
    scheduler: Scheduler
    objectives: tuple[Objective, ...]
    package: str = "unknown package"


@dataclass(frozen=True, eq=False)
class FleetVehicle:
    """One vehicle of a sweep point: its built path and footprint and its limits (m/s, m/s^2)."""

    path: Path
    footprint: Footprint
    v_min: float
    v_max: float
    a_max: float | None
    a_lat: float | None = None
    j_max: float | None = None
    #: the turn caps a_lat puts on the path, ((start, end, cap), ...) (:attr:`sensorsched.problem.Vehicle.speed_caps`)
    speed_caps: tuple[tuple[float, float, float], ...] = ()


@dataclass(frozen=True, eq=False)
class PointSettings:
    """What a trial of one sweep point reads of the spec, typed: the ``scenario`` and ``evaluation`` sections
    at that point (a sweep value set on them), the run's ``seed`` and ``on_error``. A sweep point carries
    these and its built components, never the :class:`~.spec.Spec` itself: that stays in the process that
    resolved it (:attr:`Experiment.point_specs`)."""

    scenario: ScenarioSpec
    evaluation: EvaluationSpec
    seed: int
    on_error: str

    @classmethod
    def of(cls, spec: Spec) -> PointSettings:
        """The settings of a sweep point's spec."""
        return cls(spec.scenario, spec.evaluation, spec.seed, spec.on_error)


@dataclass(frozen=True, eq=False)
class SweepPoint:
    """One point of the sweep grid, resolved: its typed settings and its built components.

    ``fleet`` holds every vehicle (one without a team); ``path`` and ``footprint`` are the first one's.
    ``grid_of(v)`` (vehicle v's path sampled for sensing-interval searches) is made on first use in each
    process and never pickled. ``origin`` places the first path's plane on the Earth: the spec's
    ``scenario.path.origin``, else the path's own :attr:`~sensorsched.interfaces.Path.geo_origin`, else
    None (local metres only).
    """

    index: int
    label: str
    settings: PointSettings
    path: Path
    footprint: Footprint
    process: ProcessModel
    schedulers: tuple[PlannedScheduler, ...]
    objectives: tuple[Objective, ...]
    evaluators: tuple[Evaluator, ...]
    fleet: tuple[FleetVehicle, ...] = ()
    origin: GeoOrigin | None = None
    #: the package that registered each component, by ``KIND:NAME`` (named when a plugin fails)
    packages: Mapping[str, str] = field(default_factory=dict)
    _grids: dict[int, PathGrid] = field(default_factory=dict, init=False, repr=False)

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_grids"] = {}
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        for k, v in state.items():
            object.__setattr__(self, k, v)

    def grid_of(self, vehicle: int) -> PathGrid:
        """The sampled path of ``vehicle`` (shared by vehicles with the same path and footprint)."""
        if vehicle not in self._grids:
            fv = self.fleet[vehicle] if self.fleet else FleetVehicle(self.path, self.footprint, 0, 0, None)
            for k, g in self._grids.items():
                if self.fleet and self.fleet[k].path is fv.path and self.fleet[k].footprint is fv.footprint:
                    self._grids[vehicle] = g
                    break
            else:
                where = f"scenario.vehicles[{vehicle}]" if len(self.fleet) > 1 else "scenario"
                self._grids[vehicle] = PathGrid(guard(fv.path, "path", self.packages, f"{where}.path"),
                                                guard(fv.footprint, "footprint", self.packages,
                                                      f"{where}.footprint"))
        return self._grids[vehicle]

    @property
    def grid(self) -> PathGrid:
        return self.grid_of(0)

    def scenario(self, trial: int) -> Scenario:
        """The scenario of ``trial``: explicit or random points, their sensing intervals, W and V."""
        return _build_scenario(self, trial)

    def problem(self, trial: int) -> Problem:
        """The problem of ``trial`` (its scenario without the components)."""
        return _build_scenario(self, trial).problem


@dataclass(frozen=True, eq=False)
class Experiment:
    """A resolved spec: the spec as validated, where it came from, its digest and its sweep points.
    ``point_specs``: each sweep point's spec (its values set on the typed spec), for this process only:
    workers receive the points (:func:`~.trial.experiment_payload`)."""

    spec: Spec
    source: str
    digest: str
    points: tuple[SweepPoint, ...]
    point_specs: tuple[Spec, ...] = ()

    @property
    def tasks(self) -> list[tuple[int, int]]:
        """Every (sweep index, trial) of the experiment, in order."""
        return [(p.index, t) for p in self.points for t in range(self.spec.trials)]


def _build_scenario(point: SweepPoint, trial: int) -> Scenario:
    """The scenario of ``trial``: explicit or random points, their sensing intervals, W and V. A plugin
    that fails on the way is named with the sweep point and the trial."""
    try:
        return _scenario_of(point, trial)
    except PluginFailure as e:
        raise e.at(point.label, trial) from None


def _scenario_of(point: SweepPoint, trial: int) -> Scenario:
    sc = point.settings.scenario
    rng_points, rng_process = trial_generators(point.settings.seed, trial)
    path, grid = guard(point.path, "path", point.packages), point.grid
    L = float(path.length)
    pts = sc.points
    own_V: list[float | None]
    if pts.explicit is not None or pts.from_path:
        given: list[tuple[float | None, Any, float | None]]
        if pts.from_path:
            where = "scenario.points.from_path"
            given = [(None, poi.xy, poi.V) for poi in path.points_of_interest()]
        else:
            where = "scenario.points.explicit"
            given = [(p.position, p.xy, p.V) for p in pts.explicit]  # type: ignore[union-attr]
        xy, arc, own_V = [], [], []
        for position, p_xy, p_V in given:
            if position is not None:
                arc.append(float(np.mod(position, L)))
                xy.append(path.position(np.array(position)))
            else:
                arc.append(float("nan"))
                xy.append(np.asarray(p_xy, dtype=float))
            own_V.append(p_V)
        xy_a = np.array(xy, dtype=float).reshape(-1, 2)
        arc_a = np.array(arc)
        d = np.linalg.norm(xy_a[:, None] - xy_a[None, :], axis=-1)
        np.fill_diagonal(d, np.inf)
        if np.any(d < 1e-9):
            a, b = (int(x) for x in np.unravel_index(int(np.argmin(d)), d.shape))
            raise ScenarioError(f"{where}[{max(a, b)}]: duplicates point {min(a, b)}")
        intervals = grid.intervals(xy_a)
        sensed = True
    else:
        n = int(pts.count)  # type: ignore[arg-type]
        arc_a, intervals = draw_positions(grid, n, rng_points, sampler=pts.sampler, max_attempts=pts.max_attempts)
        xy_a = path.position(arc_a)
        own_V = [None] * n
        where, sensed = "scenario.points", False
    by_vehicle = [intervals] + [intervals if point.grid_of(v) is grid else point.grid_of(v).intervals(xy_a)
                                for v in range(1, len(point.fleet))]
    sv = sc.sensor.V
    V = [float(v) if v is not None else float(sv[i] if isinstance(sv, list) else sv) for i, v in enumerate(own_V)]
    W, A = guard(point.process, "process", point.packages).dynamics(PointSet(xy_a, arc_a, L), rng_process)
    fleet = point.fleet or (FleetVehicle(point.path, point.footprint, sc.vehicle.v_min, sc.vehicle.v_max,
                                         sc.vehicle.a_max, sc.vehicle.a_lat, sc.vehicle.j_max),)
    vehicles = tuple(Vehicle(length=float(fv.path.length), v_min=fv.v_min, v_max=fv.v_max, a_max=fv.a_max,
                             a_lat=fv.a_lat, j_max=fv.j_max, speed_caps=fv.speed_caps)
                     for fv in fleet)
    problem = build_problem(xy_a, arc_a, by_vehicle, V, W, A, float(sc.sensor.rate), vehicles, overlap=sc.overlap,
                            where=where, allow="set scenario.overlap: allow", sensed=sensed)
    return Scenario(point.path, point.footprint, problem)


def initial_covariance(settings: Spec | PointSettings, problem: Problem) -> np.ndarray:
    """The evaluation's initial covariance: (N,) variances or (N, N)."""
    ic = settings.evaluation.initial_covariance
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
