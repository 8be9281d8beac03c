"""The abstract interfaces every component implements.

A component is a frozen, keyword-only dataclass with a class attribute ``name`` (the registered name a
spec file uses, e.g. ``type: circle``) and its parameters as fields. The fields are the component's
schema: the spec loader validates a spec's mapping against them, so a component never re-validates.

Units: metres, seconds, metres per second, radians; covariances in the state's units squared;
process noise ``W`` per second. Arrays put points along axis 0 unless a batch axis leads.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

if TYPE_CHECKING:
    from .evaluation import Case, Evaluation
    from .faults import Realisation
    from .geo import GeoOrigin
    from .problem import PointSet, Problem
    from .schedule import Schedule

__all__ = ["Component", "Path", "PointOfInterest", "Corner", "Footprint", "ProcessModel", "Objective", "Scheduler",
           "Evaluator", "FaultModel"]


@dataclass(frozen=True, kw_only=True)
class Component:
    """Base of all components: a registered ``name`` and a ``kind`` (path, footprint, ...).

    ``infinite`` names the parameters for which infinity is meaningful (``tau = .inf``: no reversion);
    a spec giving any other numeric parameter an infinity, NaN, a boolean or a magnitude above 1e100
    is refused with one line naming the field before the component is built.
    """

    name: ClassVar[str] = ""
    kind: ClassVar[str] = ""
    infinite: ClassVar[tuple[str, ...]] = ()


@dataclass(frozen=True)
class PointOfInterest:
    """A point a path carries with it (e.g. a Point feature of its source file): planar ``xy`` (m), an
    optional own observation noise ``V`` (> 0; None: the sensor's) and an optional ``name``."""

    xy: tuple[float, float]
    V: float | None = None
    name: str | None = None


@dataclass(frozen=True)
class Corner:
    """A corner of a path: where its heading jumps. ``theta`` is the arc position of the vertex (m, in
    [0, L)); ``turn`` the unsigned change of heading there (radians, in (0, pi]).

    The turn model of a corner is the stop-and-turn: the vehicle reaches the vertex on the incoming
    edge, turns on the spot (the heading, and a heading-relative footprint with it, jumps at ``theta``)
    and leaves along the outgoing edge; its lateral acceleration is unbounded unless it passes the
    vertex at rest, so a lateral-acceleration limit caps the speed at the vertex at the slowest speed
    the vehicle flies (:func:`sensorsched.geometry.speed_caps`). A path that rounds its corners (a
    fillet of a given radius) has no corners but curvature instead.
    """

    theta: float
    turn: float


@dataclass(frozen=True, kw_only=True)
class Path(Component, ABC):
    """A closed curve in the plane parameterised by arc length ``theta`` in [0, length).

    The vehicle travels in the direction of increasing ``theta``; ``position(length)`` equals
    ``position(0)``.

    How sharply the path turns is given by :meth:`curvature` (1/m, unsigned) on its smooth parts and by
    :meth:`corners` where its heading jumps; :meth:`max_curvature_over` bounds the curvature over
    stretches of arc. :func:`sensorsched.geometry.speed_caps` turns these into the piecewise-constant
    speed caps sqrt(a_lat / kappa) that a lateral-acceleration limit ``a_lat`` puts on a vehicle.
    """

    kind: ClassVar[str] = "path"
    #: True when every point of the path looks the same from the path (a circle): the path is mapped
    #: onto itself by a rigid motion taking any theta to any other. Enables exact shift-invariant
    #: sensing intervals for points on the path (with a heading-relative footprint).
    homogeneous: ClassVar[bool] = False

    @property
    @abstractmethod
    def length(self) -> float:
        """Perimeter L in m."""

    @abstractmethod
    def position(self, theta: np.ndarray) -> np.ndarray:
        """Planar position at arc length ``theta`` (m, any shape S, taken modulo L); returns S + (2,)."""

    @abstractmethod
    def heading(self, theta: np.ndarray) -> np.ndarray:
        """Direction of travel at ``theta`` in radians, counter-clockwise from +x; returns shape S."""

    @property
    def resolution(self) -> float:
        """Arc step (m) fine enough that sampling the path at it misses no feature of its shape.

        The sensing-interval search samples the path at the smaller of this and the footprint's
        resolution before refining boundaries by bisection. Default: L / 2048.
        """
        return self.length / 2048.0

    @property
    def geo_origin(self) -> GeoOrigin | None:
        """Where the path's plane lies on the Earth, for a path that knows it (optional).

        A :class:`~sensorsched.geo.GeoOrigin` (WGS 84 latitude and longitude of the plane's (0, 0); x east,
        y north) for a path read from geographic data, such as the built-in ``geojson`` route; exports
        then write geographic files (a QGroundControl plan, GeoJSON in WGS 84) unless the spec gives
        ``scenario.path.origin`` itself. Default None: the path is in local metres only.
        """
        return None

    def points_of_interest(self) -> tuple[PointOfInterest, ...]:
        """Points of interest that come with the path (optional), in the path's plane.

        A spec takes them with ``scenario.points: {from_path: true}``. Default: none.
        """
        return ()

    # --- how sharply the path turns -------------------------------------------------------------------
    def curvature(self, theta: np.ndarray) -> np.ndarray:
        """Unsigned curvature |d heading / d theta| (1/m) at arc length ``theta`` (any shape S, taken
        modulo L); returns shape S. 0 on straight stretches; at a corner (:meth:`corners`) the value is
        that of the stretch the corner starts (the corner itself is a jump of heading, not curvature).

        A path that can turn implements it (every built-in path does); the default raises
        NotImplementedError, and a lateral-acceleration limit is then refused for the path.
        """
        raise NotImplementedError(f"path {self.name!r} does not give its curvature")

    def corners(self) -> tuple[Corner, ...]:
        """The corners of the path (where its heading jumps), in increasing ``theta``; each is flown as a
        stop-and-turn (:class:`Corner`). Default: none (a smooth path)."""
        return ()

    def curvature_breaks(self) -> np.ndarray:
        """Arc positions (m, sorted, in [0, L)) where the curvature may jump, e.g. where a straight edge
        meets a circular fillet; :meth:`max_curvature_over` treats the curvature as smooth between them.
        Default: none."""
        return np.zeros(0)

    def max_curvature_over(self, start: np.ndarray, end: np.ndarray) -> np.ndarray:
        """The largest curvature (1/m) over each stretch [start_k, end_k] of arc (m, shapes (M,), start <=
        end <= start + L, taken modulo L), corners excluded; returns shape (M,).

        Default: :meth:`curvature` sampled at a quarter of :attr:`resolution` and at the stretch's ends and
        :meth:`curvature_breaks` inside it, each sampled maximum refined by golden-section search over its
        two neighbouring steps (so a smooth maximum between samples is found to ~1e-9 of the step). A
        path whose curvature is piecewise constant overrides this with the exact value.
        """
        start = np.asarray(start, dtype=float).reshape(-1)
        end = np.asarray(end, dtype=float).reshape(-1)
        L = float(self.length)
        a = np.mod(start, L)
        b = a + np.clip(end - start, 0.0, L)  # the stretches on the unwrapped arc [0, 2 L]
        h = float(self.resolution) / 4.0
        breaks = np.asarray(self.curvature_breaks(), dtype=float).reshape(-1)
        grid = np.unique(np.concatenate([np.linspace(0.0, 2.0 * L, int(np.ceil(2.0 * L / h)) + 1), a, b,
                                         breaks, breaks + L]))
        k = np.asarray(self.curvature(grid), dtype=float)
        ia, ib = np.searchsorted(grid, a), np.searchsorted(grid, b)
        j = np.array([i + int(np.argmax(k[i:e + 1])) for i, e in zip(ia, ib, strict=True)], dtype=np.int64)
        lo, hi = grid[np.maximum(j - 1, ia)], grid[np.minimum(j + 1, ib)]
        return np.maximum(k[j], _golden_max(self.curvature, lo, hi))

def _golden_max(f: Any, lo: np.ndarray, hi: np.ndarray, steps: int = 60) -> np.ndarray:
    """The largest values of ``f`` (a function of arrays) found by golden-section search on each bracket
    [lo_k, hi_k] at once, shapes (M,); exact for a function unimodal on its bracket."""
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo.astype(float), hi.astype(float)
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = np.asarray(f(c), dtype=float), np.asarray(f(d), dtype=float)
    for _ in range(steps):
        left = fc >= fd  # the maximum lies in [a, d]: d <- c, c new; else in [c, b]: c <- d, d new
        a, b = np.where(left, a, c), np.where(left, d, b)
        new = np.where(left, b - g * (b - a), a + g * (b - a))
        fn = np.asarray(f(new), dtype=float)
        c, d, fc, fd = (np.where(left, new, d), np.where(left, c, new), np.where(left, fn, fd),
                        np.where(left, fc, fn))
    return np.maximum(fc, fd)


@dataclass(frozen=True, kw_only=True)
class Footprint(Component, ABC):
    """The region B(theta) a sensor covers, relative to the vehicle's pose."""

    kind: ClassVar[str] = "footprint"

    @property
    @abstractmethod
    def reach(self) -> float:
        """Radius (m) of a disk about the vehicle that contains the whole footprint."""

    @property
    @abstractmethod
    def resolution(self) -> float:
        """Smallest feature size (m) of the footprint, e.g. its shorter side; sets the search step."""

    @property
    def heading_relative(self) -> bool:
        """True when the footprint turns with the vehicle (contains depends on the offset in the body
        frame only). Default False, which is always safe."""
        return False

    @abstractmethod
    def contains(self, offset: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """Whether points are inside the footprint.

        Parameters
        ----------
        offset : array, shape S + (2,)
            Point minus vehicle position, world frame, m.
        heading : array, shape S
            Vehicle heading in radians (a footprint fixed to the world may ignore it).

        Returns
        -------
        bool array of shape S.
        """


@dataclass(frozen=True, kw_only=True)
class ProcessModel(Component, ABC):
    """The environmental model: a linear process x' = A x + w at the points, w white noise of intensity
    W per second. The paper's random walk (Wiener process) has A = 0: x(t + tau) = x(t) + w, w ~ N(0, tau W).
    """

    kind: ClassVar[str] = "process"

    @abstractmethod
    def covariance(self, points: PointSet, rng: np.random.Generator) -> np.ndarray:
        """The per-second process covariance W of the points.

        Returns either shape (N,), the diagonal of a diagonal W, or a symmetric positive semi-definite
        (N, N) matrix. Zero variances are allowed. ``rng`` is the only source of randomness.
        """

    def dynamics(self, points: PointSet, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray | None]:
        """W and the drift A of the points, drawn together from ``rng`` (the framework calls this).

        A is None for the random walk, N numbers (per second) for a diagonal A, or an (N, N) matrix.
        The default is :meth:`covariance` with A = None; a model with dynamics overrides this (and
        its ``covariance`` returns the W of the same draw).
        """
        return self.covariance(points, rng), None


@dataclass(frozen=True, kw_only=True)
class Objective(Component, ABC):
    """A scalar measure of uncertainty of a covariance matrix (spectral radius, trace, log-det)."""

    kind: ClassVar[str] = "objective"
    #: True when the objective is non-decreasing in the Loewner order; then the objective of
    #: per-point variance bounds bounds the objective of a diagonal covariance.
    monotone: ClassVar[bool] = True
    #: True when the value is the logarithm of a volume-like quantity (log-det): reports then compare a
    #: value v with a reference r by the change of the geometric-mean variance, exp((v - r) / N) - 1,
    #: rather than by (v - r) / r, which has no meaning for a logarithm.
    logarithmic: ClassVar[bool] = False
    #: The least value the objective takes on a covariance: 0 for the spectral radius and the trace, -inf
    #: for log-det (a covariance with variances below 1 has a negative log-det). A bound below it is no bound.
    lowest: ClassVar[float] = 0.0

    @abstractmethod
    def of_matrix(self, cov: np.ndarray) -> np.ndarray:
        """Objective of covariances of shape B + (N, N); returns shape B."""

    @abstractmethod
    def of_diagonal(self, var: np.ndarray) -> np.ndarray:
        """Objective of diagonal covariances given by their variances, shape B + (N,); returns shape B."""


@dataclass(frozen=True, kw_only=True)
class Scheduler(Component, ABC):
    """Chooses the inverse-speed profile along the path.

    ``segments`` is J, the number of equal-length segments of the piecewise-constant profile.

    :meth:`plan` receives a :class:`~sensorsched.problem.Problem` and an :class:`Objective`; by names and
    on a scenario, :meth:`sensorsched.Scenario.plan` (``scenario.plan("knockdown", "trace")``).
    """

    kind: ClassVar[str] = "scheduler"
    #: True when ``plan`` handles a team itself (a problem with several vehicles) and returns one
    #: VehiclePlan per vehicle; otherwise the framework plans for one vehicle and the team flies that
    #: plan (:mod:`sensorsched.team`).
    teams: ClassVar[bool] = False
    segments: int = 200

    def __post_init__(self) -> None:
        from .errors import ParameterError

        if not (isinstance(self.segments, int) and self.segments >= 1):
            raise ParameterError("segments", f"J must be a whole number >= 1, got {self.segments!r}")

    @abstractmethod
    def plan(self, problem: Problem, objective: Objective) -> Schedule:
        """Plan a schedule for ``problem`` that aims to minimise ``objective``.

        Must return a :class:`~sensorsched.schedule.Schedule` with ``segments`` inverse speeds within
        [1/v_max, 1/v_min]. Raise :class:`~sensorsched.errors.PlanningError` with a one-line reason
        when the problem is outside what the method supports or its program is infeasible.
        """


@dataclass(frozen=True, kw_only=True)
class Evaluator(Component, ABC):
    """Turns a schedule on a problem into values of the objectives (the rows of ``results.csv``).

    A spec names evaluators in ``evaluation.method``; the evaluator's fields are filled from the keys
    of the spec's ``evaluation`` section that have their names (``duration``, ``window``,
    ``initial_positions``, ...), so evaluators share those settings.
    """

    kind: ClassVar[str] = "evaluator"
    #: True when the rows are the time-domain kernel's (:func:`sensorsched.evaluate.simulate`): from each
    #: initial position, the largest value over the last ``window`` s of a run, and the runs of a closed-loop
    #: or faulty schedule kept in the trial record. The run's window note, the report's robustness and fault
    #: tables and its lower-bound gap, and verify's re-computation of recorded runs go by it.
    time_domain: ClassVar[bool] = False
    #: True when a case rebuilt from a trial record alone (no path object: :attr:`Case.paths` None) can be
    #: evaluated, so that ``verify`` re-computes the evaluator's rows; False for one that needs the paths
    #: themselves (a flight simulator): verify lists its rows as not re-computed instead.
    from_record: ClassVar[bool] = True

    @abstractmethod
    def evaluate(self, case: Case, objectives: Sequence[Objective]) -> Evaluation:
        """Evaluate one case (a problem, a schedule and the initial covariance) under ``objectives``.

        Raise :class:`~sensorsched.errors.EvaluationError` with a one-line reason when the schedule
        cannot be evaluated.
        """

    def evaluate_many(self, cases: Sequence[Case], objectives: Sequence[Objective]) -> list[Evaluation]:
        """:meth:`evaluate` for several cases (of one sweep point); an evaluator may batch them, as
        long as each result equals the one of :meth:`evaluate` alone."""
        return [self.evaluate(c, objectives) for c in cases]


@dataclass(frozen=True, kw_only=True)
class FaultModel(Component, ABC):
    """Something that goes wrong in a run: lost samples, a sensor outage, a speed error.

    A spec lists fault models in ``evaluation.faults``; the time-domain evaluator runs every schedule
    and initial position under each of them ``evaluation.repeats`` times, each run with its own draw
    (:func:`sensorsched.faults.fault_rng`). ``label`` names the model in ``results.csv`` (``fault``) and
    reports; the default is the model's name and parameters (:attr:`display`).
    """

    kind: ClassVar[str] = "fault"
    label: str = ""

    @property
    def display(self) -> str:
        """The label of the fault's rows: ``label``, else e.g. ``dropout p=0.05``."""
        if self.label:
            return self.label
        from dataclasses import fields

        def text(x: Any) -> str:
            return f"{x:g}" if isinstance(x, float) else str(x).replace(" ", "")

        params = [f"{f.name}={text(getattr(self, f.name))}" for f in fields(self)
                  if f.init and f.name != "label" and getattr(self, f.name) is not None]
        return " ".join([self.name, *params])

    #: what :meth:`severity` measures, for the axis of the report's fault figure ("" when it has none)
    severity_name: ClassVar[str] = ""

    def severity(self) -> float:
        """How strong the fault is, in the unit :attr:`severity_name` states (the fault level the report
        plots against; 0 = no fault); NaN when the model has no single such number."""
        return math.nan

    def events(self, duration: float, vehicles: int) -> float:
        """About how many random events (outages, gust draws, ...) one run of ``duration`` s with
        ``vehicles`` vehicles draws beyond one number per sample instant: the run's budget refuses a model
        whose realisations could not be held (default 0: nothing beyond the samples)."""
        return 0.0

    @abstractmethod
    def realise(self, times: np.ndarray, vehicles: int, rng: np.random.Generator) -> Realisation:
        """Draw what happens in one run with sample instants ``times`` (K,) s, for ``vehicles`` vehicles.

        Returns a :class:`~sensorsched.faults.Realisation`: the lost instants (vehicles, K) and the speed
        factors (vehicles, K) over each sampling period, or None for no speed error. ``rng`` is the only
        source of randomness.
        """
