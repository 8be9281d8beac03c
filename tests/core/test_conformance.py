"""The conformance suite itself: each deliberately broken component fails exactly the check it breaks.

Every broken component below is a correct one with one rule broken; its test asserts the set of failing
check ids, so a check that stops firing, or one that fires on the wrong rule, fails here. The correct
components pass every check, and the helpers (checks_for, check_component, parametrize_with_checks, the
wrappers, the pytest plugin) are tested for what they promise.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import ClassVar

import numpy as np
import pytest

from plugin_venv import PluginVenv
from sensorsched import (
    Corner,
    Footprint,
    Objective,
    Path,
    PlanningError,
    PointSet,
    Problem,
    ProcessModel,
    Schedule,
    Scheduler,
)
from sensorsched.evaluate.simulate import simulate
from sensorsched.testing import (
    Check,
    CheckFailed,
    ConformanceError,
    check_component,
    check_footprint,
    check_objective,
    check_path,
    check_process,
    check_scheduler,
    checks_for,
    parametrize_with_checks,
    seeded_rng,
    tiny_problem,
)
from sensorsched.testing._core import all_check_ids, describe

ROOT = FilePath(__file__).resolve().parents[2]


def failing(component, **options) -> dict[str, str]:
    """The ids of the checks that fail on ``component``, with their messages."""
    out = {}
    for cid, run in checks_for(component, **options):
        try:
            run()
        except CheckFailed as e:
            assert e.check_id == cid
            out[cid] = e.detail
    return out


# --- schedulers -------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class AtVMax(Scheduler):
    """Correct: the whole path at v_max, no bound."""

    name: ClassVar[str] = "at-v-max"

    def alpha(self, problem: Problem) -> np.ndarray:
        return np.full(self.segments, 1.0 / problem.v_max)

    def plan(self, problem, objective):
        return Schedule.from_alpha(self.alpha(problem), problem.length, diagnostics={"speed": problem.v_max})


@dataclass(frozen=True, kw_only=True)
class SimulatedBound(AtVMax):
    """At v_max, with a bound ``factor`` times the peak simulated from 40 initial positions."""

    name: ClassVar[str] = "simulated-bound"
    factor: float = 1.05

    def plan(self, problem, objective):
        if not problem.N:
            raise PlanningError("simulated-bound: no point is seen from the path")
        s = super().plan(problem, objective)
        T = s.cycle_time
        res = simulate(problem, s.profile, initial_positions=np.linspace(0, problem.length, 40, endpoint=False),
                       duration=60 * T + 300, window=20 * T + 20, objectives=[objective])
        return Schedule(profile=s.profile, bounds={objective.name: self.factor * float(res.values.max())})


@dataclass(frozen=True, kw_only=True)
class Refuser(AtVMax):
    name: ClassVar[str] = "refuser"

    def plan(self, problem, objective):
        raise PlanningError("refuser: refuses every problem")


@dataclass(frozen=True, kw_only=True)
class TooFast(AtVMax):
    name: ClassVar[str] = "too-fast"

    def alpha(self, problem):
        return np.full(self.segments, 1.0 / (1.5 * problem.v_max))


@dataclass(frozen=True, kw_only=True)
class TooSlow(AtVMax):
    name: ClassVar[str] = "too-slow"

    def alpha(self, problem):
        a = super().alpha(problem)
        a[3] = 2.0 / problem.v_min
        return a


@dataclass(frozen=True, kw_only=True)
class Jittery(AtVMax):
    """Nondeterministic: draws from fresh OS entropy."""

    name: ClassVar[str] = "jittery"

    def alpha(self, problem):
        return super().alpha(problem) * np.random.default_rng().uniform(1.0, 1.1, self.segments)


@dataclass(frozen=True, kw_only=True)
class Overconfident(AtVMax):
    """Claims a spectral-radius bound below what the schedule achieves."""

    name: ClassVar[str] = "overconfident"

    def plan(self, problem, objective):
        return Schedule.from_alpha(self.alpha(problem), problem.length, bounds={"spectral-radius": 1.0})


@dataclass(frozen=True, kw_only=True)
class OverconfidentPoints(AtVMax):
    """Claims point bounds below the variances the schedule achieves."""

    name: ClassVar[str] = "overconfident-points"

    def plan(self, problem, objective):
        return Schedule.from_alpha(self.alpha(problem), problem.length, point_bounds=np.full(problem.N, 0.5))


@dataclass(frozen=True, kw_only=True)
class ExtraSegment(AtVMax):
    name: ClassVar[str] = "extra-segment"

    def alpha(self, problem):
        return np.full(self.segments + 1, 1.0 / problem.v_max)


@dataclass(frozen=True, kw_only=True)
class WrongLength(AtVMax):
    name: ClassVar[str] = "wrong-length"

    def plan(self, problem, objective):
        return Schedule.from_alpha(self.alpha(problem), 2 * problem.length)


@dataclass(frozen=True, kw_only=True)
class Mutator(AtVMax):
    """Writes into the problem's cached segment overlaps."""

    name: ClassVar[str] = "mutator"

    def plan(self, problem, objective):
        problem.segment_overlaps(self.segments).data[:] = 0.0
        return super().plan(problem, objective)


@dataclass(frozen=True, kw_only=True)
class ValueErrorOnTwo(AtVMax):
    name: ClassVar[str] = "value-error"

    def plan(self, problem, objective):
        if problem.N == 2:
            raise ValueError("two points are too few")
        return super().plan(problem, objective)


@dataclass(frozen=True, kw_only=True)
class ReturnsArray(AtVMax):
    name: ClassVar[str] = "returns-array"

    def plan(self, problem, objective):
        return self.alpha(problem) if problem.N == 2 else super().plan(problem, objective)


@dataclass(frozen=True, kw_only=True)
class LongRefusal(AtVMax):
    name: ClassVar[str] = "long-refusal"

    def plan(self, problem, objective):
        if problem.N == 2:
            raise PlanningError("long-refusal: cannot plan\nbecause of a long story")
        return super().plan(problem, objective)


@dataclass(frozen=True, kw_only=True)
class HalfDwell(AtVMax):
    name: ClassVar[str] = "half-dwell"

    def plan(self, problem, objective):
        return Schedule.from_alpha(self.alpha(problem), problem.length, dwell=np.full(problem.N, 1.5))


@dataclass(frozen=True, kw_only=True)
class OpaqueDiagnostics(AtVMax):
    name: ClassVar[str] = "opaque-diagnostics"

    def plan(self, problem, objective):
        return Schedule.from_alpha(self.alpha(problem), problem.length, diagnostics={"solver": object()})


@dataclass(frozen=True, kw_only=True)
class Nameless(AtVMax):
    name: ClassVar[str] = ""


@dataclass(frozen=True, kw_only=True)
class Blind(AtVMax):
    """Takes the largest region length without asking whether there is any: a team vehicle whose path
    sees no point ends in numpy's "zero-size array to reduction operation maximum"."""

    name: ClassVar[str] = "blind"

    def plan(self, problem, objective):
        slowest = float(np.max(problem.region_lengths))
        return Schedule.from_alpha(self.alpha(problem), problem.length, diagnostics={"longest": slowest})


BROKEN_SCHEDULERS = [
    (Refuser(), {"scheduler:plans-something"}),
    (TooFast(), {"scheduler:alpha-within-limits"}),
    (TooSlow(), {"scheduler:alpha-within-limits"}),
    (Jittery(), {"scheduler:deterministic"}),
    (Overconfident(), {"scheduler:bound-holds"}),
    (OverconfidentPoints(), {"scheduler:bound-holds"}),
    (SimulatedBound(factor=0.97), {"scheduler:bound-holds"}),
    (ExtraSegment(), {"scheduler:segments"}),
    (WrongLength(), {"scheduler:segments"}),
    (Mutator(), {"scheduler:does-not-mutate-input"}),
    (ValueErrorOnTwo(), {"scheduler:returns-schedule"}),
    (ReturnsArray(), {"scheduler:returns-schedule"}),
    (LongRefusal(), {"scheduler:refusal-one-line"}),
    (HalfDwell(), {"scheduler:dwell-whole"}),
    (OpaqueDiagnostics(), {"scheduler:diagnostics-json"}),
    (Nameless(), {"scheduler:is-component"}),
    (Blind(), {"scheduler:sees-no-point"}),
]


# --- paths ------------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class Ring(Path):
    """Correct: a circle of ``perimeter`` m, counter-clockwise."""

    name: ClassVar[str] = "ring"
    perimeter: float = 300.0

    @property
    def length(self) -> float:
        return self.perimeter

    @property
    def radius(self) -> float:
        return self.perimeter / (2 * np.pi)

    def angle(self, theta):
        return np.asarray(theta, dtype=float) / self.radius

    def position(self, theta):
        phi = self.angle(theta)
        return np.stack([self.radius * np.cos(phi), self.radius * np.sin(phi)], -1)

    def heading(self, theta):
        return np.mod(self.angle(theta) + np.pi / 2, 2 * np.pi)


@dataclass(frozen=True, kw_only=True)
class Uneven(Ring):
    """The same circle, not at unit speed: theta does not measure arc length."""

    name: ClassVar[str] = "uneven"

    def angle(self, theta):  # speed 1 + 0.3 sin(2u) in [0.7, 1.3], 1 where theta wraps
        u = 2 * np.pi * np.asarray(theta, dtype=float) / self.perimeter
        return u + 0.3 * np.sin(u) ** 2


@dataclass(frozen=True, kw_only=True)
class HalfCircle(Ring):
    """Open: half a circle at unit speed (theta taken modulo L), so it jumps back where theta wraps."""

    name: ClassVar[str] = "half-circle"

    @property
    def radius(self) -> float:
        return self.perimeter / np.pi

    def angle(self, theta):
        return np.mod(np.asarray(theta, dtype=float), self.perimeter) / self.radius


@dataclass(frozen=True, kw_only=True)
class Clipped(Ring):
    """Clips theta to [0, L] instead of taking it modulo L."""

    name: ClassVar[str] = "clipped"

    def angle(self, theta):
        return np.clip(np.asarray(theta, dtype=float), 0, self.perimeter) / self.radius


@dataclass(frozen=True, kw_only=True)
class Overlong(Ring):
    """Reports a length 25 % longer than its curve (and so moves at 0.8 m per m of theta)."""

    name: ClassVar[str] = "overlong"

    @property
    def length(self) -> float:
        return 1.25 * self.perimeter

    def angle(self, theta):
        return 2 * np.pi * np.asarray(theta, dtype=float) / self.length


@dataclass(frozen=True, kw_only=True)
class Backwards(Ring):
    name: ClassVar[str] = "backwards"

    def heading(self, theta):
        return np.mod(super().heading(theta) + np.pi, 2 * np.pi)


@dataclass(frozen=True, kw_only=True)
class NanHeading(Ring):
    name: ClassVar[str] = "nan-heading"

    def heading(self, theta):
        th = np.asarray(theta, dtype=float)
        return np.where((th > 100) & (th < 110), np.nan, super().heading(theta))


@dataclass(frozen=True, kw_only=True)
class NanPosition(Ring):
    name: ClassVar[str] = "nan-position"

    def position(self, theta):
        th = np.asarray(theta, dtype=float)
        return np.where(((th > 100) & (th < 110))[..., None], np.nan, super().position(theta))


@dataclass(frozen=True, kw_only=True)
class FlatPositions(Ring):
    """Returns positions as (size, 2) whatever the shape of theta."""

    name: ClassVar[str] = "flat-positions"

    def position(self, theta):
        return super().position(np.ravel(theta))


@dataclass(frozen=True, kw_only=True)
class NoResolution(Ring):
    name: ClassVar[str] = "no-resolution"

    @property
    def resolution(self) -> float:
        return 0.0


@dataclass(frozen=True, kw_only=True)
class CurvedRing(Ring):
    """Correct: the ring with its curvature, 1 / radius."""

    name: ClassVar[str] = "curved-ring"

    def curvature(self, theta):
        return np.full(np.shape(theta), 1.0 / self.radius)


@dataclass(frozen=True, kw_only=True)
class TooCurved(CurvedRing):
    """Claims twice the ring's curvature (the diameter taken for the radius)."""

    name: ClassVar[str] = "too-curved"

    def curvature(self, theta):
        return 2.0 * super().curvature(theta)


@dataclass(frozen=True, kw_only=True)
class Square(Path):
    """Correct: a square of side ``side`` m, counter-clockwise from (0, 0), its corners stop-and-turns."""

    name: ClassVar[str] = "square"
    side: float = 50.0

    @property
    def length(self) -> float:
        return 4 * self.side

    def _edge(self, theta):
        th = np.mod(np.asarray(theta, dtype=float), self.length)
        k = np.minimum((th // self.side).astype(int), 3)
        return k, th - k * self.side

    def position(self, theta):
        k, s = self._edge(theta)
        corner = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) * self.side
        d = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
        return corner[k] + s[..., None] * d[k]

    def heading(self, theta):
        return self._edge(theta)[0] * (np.pi / 2)

    def curvature(self, theta):
        return np.zeros(np.shape(theta))

    def corners(self):
        return tuple(Corner(k * self.side, np.pi / 2) for k in range(4))


@dataclass(frozen=True, kw_only=True)
class MisturnedSquare(Square):
    """Says its corners turn by 45 degrees."""

    name: ClassVar[str] = "misturned-square"

    def corners(self):
        return tuple(Corner(c.theta, np.pi / 4) for c in super().corners())


BROKEN_PATHS = [
    (TooCurved(), {"path:curvature"}),
    (MisturnedSquare(), {"path:curvature"}),
    (Uneven(), {"path:arc-length"}),
    (HalfCircle(), {"path:closed"}),
    (Clipped(), {"path:periodic"}),
    (Overlong(), {"path:length-matches-curve"}),
    (Backwards(), {"path:heading-direction"}),
    (NanHeading(), {"path:finite-heading"}),
    (NanPosition(), {"path:finite-position"}),
    (FlatPositions(), {"path:shapes"}),
    (NoResolution(), {"path:resolution"}),
]


# --- footprints -------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class Round(Footprint):
    """Correct: a disk of ``radius`` m about the vehicle."""

    name: ClassVar[str] = "round"
    radius: float = 10.0

    @property
    def reach(self) -> float:
        return self.radius

    @property
    def resolution(self) -> float:
        return self.radius

    @property
    def heading_relative(self) -> bool:
        return True

    def contains(self, offset, heading):
        offset = np.asarray(offset, dtype=float)
        return np.hypot(offset[..., 0], offset[..., 1]) <= self.radius


@dataclass(frozen=True, kw_only=True)
class KeepDims(Round):
    """contains returns shape S + (1,)."""

    name: ClassVar[str] = "keep-dims"

    def contains(self, offset, heading):
        return super().contains(offset, heading)[..., None]


@dataclass(frozen=True, kw_only=True)
class IntContains(Round):
    name: ClassVar[str] = "int-contains"

    def contains(self, offset, heading):
        return super().contains(offset, heading).astype(int)


@dataclass(frozen=True, kw_only=True)
class ShortReach(Round):
    name: ClassVar[str] = "short-reach"

    @property
    def reach(self) -> float:
        return self.radius / 2


@dataclass(frozen=True, kw_only=True)
class Annulus(Round):
    """Sees a ring from 2 m to ``radius``: not the point under the vehicle."""

    name: ClassVar[str] = "annulus"

    def contains(self, offset, heading):
        offset = np.asarray(offset, dtype=float)
        return super().contains(offset, heading) & (np.hypot(offset[..., 0], offset[..., 1]) >= 2.0)


@dataclass(frozen=True, kw_only=True)
class WorldRectangle(Round):
    """A 16 m x 6 m rectangle fixed to the world axes that claims to turn with the vehicle."""

    name: ClassVar[str] = "world-rectangle"

    @property
    def resolution(self) -> float:
        return 6.0

    def contains(self, offset, heading):
        offset = np.asarray(offset, dtype=float)
        return (np.abs(offset[..., 0]) <= 8.0) & (np.abs(offset[..., 1]) <= 3.0)


@dataclass(frozen=True, kw_only=True)
class CoarseResolution(Round):
    name: ClassVar[str] = "coarse-resolution"

    @property
    def resolution(self) -> float:
        return 3 * self.radius


BROKEN_FOOTPRINTS = [
    (KeepDims(), {"footprint:shape"}),
    (IntContains(), {"footprint:shape"}),
    (ShortReach(), {"footprint:reach"}),
    (Annulus(), {"footprint:vehicle-inside"}),
    (WorldRectangle(), {"footprint:heading-relative"}),
    (CoarseResolution(), {"footprint:sizes"}),
]


# --- objectives -------------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class Mean(Objective):
    """Correct: the mean variance."""

    name: ClassVar[str] = "mean"

    def of_matrix(self, cov):
        return np.trace(cov, axis1=-2, axis2=-1) / cov.shape[-1]

    def of_diagonal(self, var):
        return np.mean(var, axis=-1)


@dataclass(frozen=True, kw_only=True)
class MeanOrTrace(Mean):
    """of_diagonal is the mean but of_matrix the trace."""

    name: ClassVar[str] = "mean-or-trace"

    def of_matrix(self, cov):
        return np.trace(cov, axis1=-2, axis2=-1)


@dataclass(frozen=True, kw_only=True)
class Flattening(Objective):
    """The largest variance of the whole batch: reduces every axis."""

    name: ClassVar[str] = "flattening"

    def of_matrix(self, cov):
        return np.max(np.linalg.eigvalsh(cov))

    def of_diagonal(self, var):
        return np.max(var)


@dataclass(frozen=True, kw_only=True)
class Precision(Objective):
    """Trace of the inverse: decreasing in the Loewner order, but declared monotone."""

    name: ClassVar[str] = "precision"

    def of_matrix(self, cov):
        return np.trace(np.linalg.inv(cov), axis1=-2, axis2=-1)

    def of_diagonal(self, var):
        return np.sum(1.0 / np.asarray(var), axis=-1)


@dataclass(frozen=True, kw_only=True)
class HonestPrecision(Precision):
    """The same, declared not monotone: passes."""

    name: ClassVar[str] = "honest-precision"
    monotone: ClassVar[bool] = False


BROKEN_OBJECTIVES = [
    (MeanOrTrace(), {"objective:diagonal-equals-matrix"}),
    (Flattening(), {"objective:shapes"}),
    (Precision(), {"objective:monotone"}),
]


# --- process models ---------------------------------------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class Drawn(ProcessModel):
    """Correct: W_i ~ U[low, high] from the generator it is handed."""

    name: ClassVar[str] = "drawn"
    low: float = 0.1
    high: float = 1.0

    def covariance(self, points: PointSet, rng):
        return rng.uniform(self.low, self.high, len(points))


@dataclass(frozen=True, kw_only=True)
class Correlated(ProcessModel):
    """Correct: a squared-exponential kernel over arc distance with a nugget, drawn from nothing."""

    name: ClassVar[str] = "correlated"

    def covariance(self, points: PointSet, rng):
        d = points.arc_distance()
        return np.exp(-(d**2) / (2 * 80.0**2)) + 0.01 * np.eye(len(points))


@dataclass(frozen=True, kw_only=True)
class FreshEntropy(Drawn):
    name: ClassVar[str] = "fresh-entropy"

    def covariance(self, points, rng):
        return np.random.default_rng().uniform(self.low, self.high, len(points))


@dataclass(frozen=True, kw_only=True)
class GlobalState(Drawn):
    name: ClassVar[str] = "global-state"

    def covariance(self, points, rng):
        return np.random.uniform(self.low, self.high, len(points))


@dataclass(frozen=True, kw_only=True)
class Indefinite(Correlated):
    name: ClassVar[str] = "indefinite"

    def covariance(self, points, rng):
        return super().covariance(points, rng) - 0.5 * np.eye(len(points))


@dataclass(frozen=True, kw_only=True)
class Lopsided(Correlated):
    name: ClassVar[str] = "lopsided"

    def covariance(self, points, rng):
        W = super().covariance(points, rng)
        W[0, 1] += 0.1
        return W


@dataclass(frozen=True, kw_only=True)
class NegativeVariance(Drawn):
    name: ClassVar[str] = "negative-variance"

    def covariance(self, points, rng):
        return super().covariance(points, rng) - 2.0


@dataclass(frozen=True, kw_only=True)
class OneTooMany(Drawn):
    name: ClassVar[str] = "one-too-many"

    def covariance(self, points, rng):
        return rng.uniform(self.low, self.high, len(points) + 1)


@dataclass(frozen=True, kw_only=True)
class NanVariance(Drawn):
    name: ClassVar[str] = "nan-variance"

    def covariance(self, points, rng):
        w = super().covariance(points, rng)
        w[2] = np.nan
        return w


@dataclass(frozen=True, kw_only=True)
class Flattener(Drawn):
    """Writes into the points it is given."""

    name: ClassVar[str] = "flattener"

    def covariance(self, points, rng):
        points.xy[:, 1] = 0.0
        return super().covariance(points, rng)


BROKEN_PROCESSES = [
    (FreshEntropy(), {"process:seeded"}),
    (GlobalState(), {"process:seeded"}),
    (Indefinite(), {"process:psd"}),
    (Lopsided(), {"process:psd"}),
    (NegativeVariance(), {"process:psd"}),
    (OneTooMany(), {"process:shape"}),
    (NanVariance(), {"process:finite"}),
    (Flattener(), {"process:does-not-mutate-input"}),
]



def nameless(cls):
    """``cls`` without a registered name."""
    return dataclass(frozen=True, kw_only=True)(type(f"Nameless{cls.__name__}", (cls,), {"name": ""}))


BROKEN_NAMES = [(nameless(c)(), {f"{k}:is-component"}) for c, k in (
    (AtVMax, "scheduler"), (Ring, "path"), (Round, "footprint"), (Mean, "objective"), (Drawn, "process"))]

GOOD = [AtVMax(), SimulatedBound(), Ring(), Ring(perimeter=47.0), CurvedRing(), Square(), Round(), Round(radius=4.0),
        Mean(), HonestPrecision(), Drawn(), Correlated()]
BROKEN = (BROKEN_SCHEDULERS + BROKEN_PATHS + BROKEN_FOOTPRINTS + BROKEN_OBJECTIVES + BROKEN_PROCESSES
          + BROKEN_NAMES)


@dataclass(frozen=True, kw_only=True)
class Pointless(Ring):
    """A path of no length: most checks cannot even sample it, but path:length says why."""

    name: ClassVar[str] = "pointless"

    @property
    def length(self) -> float:
        return 0.0


@pytest.mark.parametrize("component, expected", BROKEN, ids=[describe(c) for c, _ in BROKEN])
def test_a_broken_component_fails_exactly_the_check_it_breaks(component, expected):
    assert set(failing(component)) == expected


@parametrize_with_checks(GOOD)
def test_correct_components_pass_every_check(component, check):
    check()


def test_a_path_of_no_length_fails_path_length():
    found = failing(Pointless())
    assert "path:length" in found and found["path:length"] == "length must be positive and finite, got 0.0"


def test_every_check_is_exercised_by_a_broken_component():
    fired = set().union(*(e for _, e in BROKEN), {"path:length"})
    missing = sorted(set(all_check_ids()) - fired)
    assert not missing, f"no broken component fails {missing}"


# --- what the messages say --------------------------------------------------------------------------
def test_messages_say_which_rule_and_by_how_much():
    msg = failing(TooFast())["scheduler:alpha-within-limits"]
    assert re.search(r"45 m/s\), faster than v_max = 30 m/s by 50 % \(tolerance 1e-9 relative\)", msg), msg
    msg = failing(Overconfident())["scheduler:bound-holds"]
    assert re.search(r"peak of 'spectral-radius', [\d.]+, exceeds its bound 1 by \d+ % "
                     r"\(tolerance 1e-9 relative\), from initial position", msg), msg
    msg = failing(OverconfidentPoints())["scheduler:bound-holds"]
    assert "the objective of its point bounds" in msg or "its point bound" in msg, msg
    msg = failing(SimulatedBound(factor=0.97))["scheduler:bound-holds"]
    pct = float(re.search(r"by ([\d.]+) %", msg).group(1))
    assert 0.5 < pct < 5, msg  # 3 % below the peak: the excess is about 3 % of the bound
    msg = failing(Uneven())["path:arc-length"]
    speed = float(re.search(r"a speed of ([\d.]+)", msg).group(1))
    assert speed == pytest.approx(1.3, abs=0.01) and "tolerance 1 + 1e-6" in msg, msg
    msg = failing(HalfCircle())["path:closed"]
    assert re.search(r"position\(L - h\) is [\d.]+ m from position\(0\)", msg) and "tolerance" in msg, msg
    msg = failing(Overlong())["path:length-matches-curve"]
    assert re.search(r"off by 20 % \(tolerance 0.1 %\)", msg), msg
    msg = failing(ShortReach())["footprint:reach"]
    assert "beyond reach = 5 m" in msg, msg
    msg = failing(Indefinite())["process:psd"]
    assert re.search(r"smallest eigenvalue is -0\.\d+ \(tolerance -1e-10", msg), msg
    msg = failing(Jittery())["scheduler:deterministic"]
    assert "segments differ, by up to" in msg and "bit for bit" in msg, msg
    msg = failing(Refuser())["scheduler:plans-something"]
    assert "planned none of the" in msg and "refuser: refuses every problem" in msg, msg


def test_a_check_failure_names_its_id_and_the_component():
    (run,) = [r for cid, r in checks_for(TooFast(segments=40)) if cid == "scheduler:alpha-within-limits"]
    with pytest.raises(CheckFailed) as e:
        run()
    assert isinstance(e.value, AssertionError) and e.value.check_id == "scheduler:alpha-within-limits"
    assert str(e.value).startswith("scheduler:alpha-within-limits failed for too-fast(segments=40): problem 0")


def test_an_exception_inside_a_check_is_a_failure_of_that_check():
    @dataclass(frozen=True, kw_only=True)
    class Raising(Mean):
        name: ClassVar[str] = "raising"

        def of_matrix(self, cov):
            raise RuntimeError("boom")

    found = failing(Raising())
    assert set(found) == {"objective:shapes", "objective:diagonal-equals-matrix", "objective:monotone"}
    assert found["objective:shapes"] == "raised RuntimeError: boom"


# --- checks_for, check_component, the wrappers ------------------------------------------------------
def test_checks_for_yields_unique_ids_of_the_components_kind_in_a_stable_order():
    for component, kind in ((AtVMax(), "scheduler"), (Ring(), "path"), (Round(), "footprint"), (Mean(), "objective"),
                            (Drawn(), "process")):
        checks = list(checks_for(component))
        ids = [c.id for c in checks]
        assert all(isinstance(c, Check) for c in checks)
        assert len(ids) == len(set(ids)) >= 4 and all(i.startswith(kind + ":") for i in ids)
        assert ids == [c.id for c in checks_for(component)]
        assert ids[0] == f"{kind}:is-component"


def test_checks_that_do_not_apply_are_not_yielded():
    assert "objective:monotone" in [c.id for c in checks_for(Mean())]
    assert "objective:monotone" not in [c.id for c in checks_for(HonestPrecision())]
    assert "footprint:heading-relative" in [c.id for c in checks_for(Round())]

    @dataclass(frozen=True, kw_only=True)
    class Fixed(WorldRectangle):
        name: ClassVar[str] = "fixed"

        @property
        def heading_relative(self) -> bool:
            return False

    assert "footprint:heading-relative" not in [c.id for c in checks_for(Fixed())]
    check_footprint(Fixed())


def test_checks_share_one_plan_per_problem_and_objective():
    calls = []

    @dataclass(frozen=True, kw_only=True)
    class Counting(AtVMax):
        name: ClassVar[str] = "counting"

        def plan(self, problem, objective):
            calls.append(problem.N)
            return super().plan(problem, objective)

    objectives = [Mean()]
    checks = list(checks_for(Counting(), objectives=objectives))
    assert not calls  # nothing is planned before a check runs
    for c in checks:
        if c.id != "scheduler:deterministic":
            c()
    # two default problems, one objective: planned once for every check; and once on a path with no point
    assert len([n for n in calls if n]) == 2 and calls.count(0) == 1
    dict(checks)["scheduler:deterministic"]()
    assert len([n for n in calls if n]) == 2 + 2 * 2


def test_check_component_raises_naming_every_failing_id():
    with pytest.raises(ConformanceError) as e:
        check_component(ExtraSegment())
    assert isinstance(e.value, AssertionError)
    assert list(e.value.failures) == ["scheduler:segments"]
    assert "extra-segment failed 1 of" in str(e.value) and "alpha has shape (201,), not (200,)" in str(e.value)
    check_component(ExtraSegment(), expected_failed_checks={"scheduler:segments": "known"})
    with pytest.raises(ValueError, match="unknown scheduler check"):
        check_component(ExtraSegment(), expected_failed_checks={"scheduler:segmnts": "typo"})


def test_unknown_options_and_non_components_are_refused():
    with pytest.raises(TypeError, match=r"unknown option\(s\) n for the scheduler checks"):
        checks_for(AtVMax(), n=3)
    with pytest.raises(TypeError, match="not a sensorsched component"):
        checks_for(object())  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="problems must be a non-empty sequence"):
        checks_for(AtVMax(), problems=[])
    with pytest.raises(ConformanceError, match="path:is-component"):
        check_path(Round())


def test_the_old_wrappers_keep_their_signatures_and_raise_assertion_errors():
    check_scheduler(AtVMax(), [tiny_problem()], initial_positions=(0.0, 5.0))
    check_scheduler(AtVMax(), problems=[tiny_problem()], objectives=[Mean()])
    check_path(Ring())
    check_footprint(Round())
    check_objective(Mean())
    check_process(Drawn(), 3)
    check_process(Drawn(), n=7)
    for call in (lambda: check_scheduler(Refuser()), lambda: check_path(Uneven()),
                 lambda: check_footprint(Annulus()), lambda: check_objective(MeanOrTrace()),
                 lambda: check_process(GlobalState())):
        with pytest.raises(AssertionError):
            call()
    with pytest.raises(ConformanceError, match="scheduler:plans-something"):
        check_scheduler(Refuser())


def test_process_checks_use_n_points():
    seen = []

    @dataclass(frozen=True, kw_only=True)
    class Recording(Drawn):
        name: ClassVar[str] = "recording"

        def covariance(self, points, rng):
            seen.append(len(points))
            return super().covariance(points, rng)

    check_process(Recording(), n=3)
    assert seen and set(seen) == {3}


def test_the_scheduler_checks_use_the_problems_and_objectives_given():
    seen = []

    @dataclass(frozen=True, kw_only=True)
    class Recording(AtVMax):
        name: ClassVar[str] = "recording"

        def plan(self, problem, objective):
            seen.append((problem.N, objective.name))
            return super().plan(problem, objective)

    check_scheduler(Recording(), [tiny_problem(positions=(20.0, 120.0, 220.0), W=(0.5, 0.2, 0.1))],
                    objectives=[Mean(), Precision()])
    # the given problems and objectives; and the first of each with its points removed (sees-no-point)
    assert set(seen) == {(3, "mean"), (3, "precision"), (0, "mean")}


# --- nothing needs a registered plugin --------------------------------------------------------------
@pytest.fixture
def no_plugins(monkeypatch):
    from sensorsched._internal import registry

    monkeypatch.setattr(registry, "_DEFAULT", registry.Registry())  # a registry that loaded nothing
    return registry.get_registry()


def test_the_suite_needs_no_registered_plugin(no_plugins):
    assert not any(no_plugins.names(k) for k in ("path", "footprint", "process", "objective", "scheduler"))
    seen = set()

    @dataclass(frozen=True, kw_only=True)
    class Recording(SimulatedBound):
        name: ClassVar[str] = "recording"

        def plan(self, problem, objective):
            seen.add(objective.name)
            return super().plan(problem, objective)

    for component in (Recording(), Ring(), Round(), Mean(), Drawn()):
        check_component(component)
    assert seen == {"spectral-radius", "trace"}  # the reference objectives stand in for registered ones
    with pytest.raises(ConformanceError, match="scheduler:bound-holds"):
        check_scheduler(Overconfident())


def test_tiny_problem_needs_no_plugin(no_plugins):
    p = tiny_problem(positions=(10.0, 200.0), W=(1.0, 0.3), V=5.0)
    assert p.N == 2 and p.length == 500.0 and p.single_interval
    # the closed form: a 30 m x 17.32 m rectangle over a circle of 500 m sees 2 R phi of arc per point
    R = 500 / (2 * np.pi)
    phi = min(np.arcsin(30 / (2 * R)), np.arccos(1 - 17.32 / (2 * R)))
    assert np.allclose(p.region_lengths, 2 * R * phi, rtol=1e-12)


# --- parametrize_with_checks ------------------------------------------------------------------------
def test_parametrize_with_checks_gives_one_case_per_component_and_check_with_readable_ids():
    deco = parametrize_with_checks([AtVMax(segments=50), Ring()])
    argnames, params = deco.mark.args
    assert argnames == "component, check"
    ids = [p.id for p in params]
    assert "at-v-max(segments=50)-scheduler:bound-holds" in ids and "ring-path:closed" in ids
    assert len(ids) == len(list(checks_for(AtVMax()))) + len(list(checks_for(Ring())))
    assert all(isinstance(p.values[1], Check) and p.id.endswith("-" + p.values[1].id) for p in params)


def test_parametrize_with_checks_marks_expected_failures_xfail():
    deco = parametrize_with_checks([TooFast(), Ring()], expected_failed_checks=lambda c: (
        {"scheduler:alpha-within-limits": "flies too fast on purpose"} if isinstance(c, Scheduler) else {}))
    params = deco.mark.args[1]
    marked = {p.id: p.marks for p in params if p.marks}
    assert list(marked) == ["too-fast-scheduler:alpha-within-limits"]
    (mark,) = marked["too-fast-scheduler:alpha-within-limits"]
    assert mark.name == "xfail" and mark.kwargs["reason"] == "flies too fast on purpose"
    with pytest.raises(ValueError, match="unknown check"):
        parametrize_with_checks([Ring()], expected_failed_checks=lambda c: {"path:closd": "typo"})


def test_parametrize_with_checks_passes_options_to_the_kinds_that_take_them():
    seen = []

    @dataclass(frozen=True, kw_only=True)
    class Sizes(Drawn):
        name: ClassVar[str] = "sizes"

        def covariance(self, points, rng):
            seen.append(len(points))
            return super().covariance(points, rng)

    @dataclass(frozen=True, kw_only=True)
    class Aims(AtVMax):
        name: ClassVar[str] = "aims"

        def plan(self, problem, objective):
            seen.append(objective.name)
            return super().plan(problem, objective)

    deco = parametrize_with_checks([Aims(), Sizes()], n=3, objectives=[Mean()])
    for p in deco.mark.args[1]:
        p.values[1]()
    assert set(seen) == {3, "mean"}
    with pytest.raises(TypeError, match=r"unknown option\(s\) problems"):
        parametrize_with_checks([Ring(), Drawn()], problems=[tiny_problem()])


def test_describe_names_the_parameters_that_differ_from_their_defaults():
    assert describe(AtVMax()) == "at-v-max"
    assert describe(SimulatedBound(factor=0.5, segments=20)) == "simulated-bound(segments=20,factor=0.5)"
    assert describe(Nameless()) == "Nameless"


# --- the pytest plugin ------------------------------------------------------------------------------
PLUGIN_TESTS = '''
import numpy as np
from dataclasses import dataclass
from typing import ClassVar
from sensorsched import Objective


@dataclass(frozen=True, kw_only=True)
class Mean(Objective):
    name: ClassVar[str] = "mean"

    def of_matrix(self, cov):
        return np.trace(cov, axis1=-2, axis2=-1) / cov.shape[-1]

    def of_diagonal(self, var):
        return np.mean(var, axis=-1)


@dataclass(frozen=True, kw_only=True)
class Sloppy(Mean):
    name: ClassVar[str] = "sloppy"

    def of_matrix(self, cov):
        return np.trace(cov, axis1=-2, axis2=-1)


def test_fixtures(tiny_problem, tiny_problem_factory, seeded_rng):
    assert tiny_problem.N == 4 and tiny_problem.length == 500.0
    assert tiny_problem_factory(positions=(10.0,), W=(1.0,)).N == 1
    assert seeded_rng.integers(1 << 30) == np.random.default_rng(np.random.SeedSequence(12345)).integers(1 << 30)


def test_checks_pass(sensorsched_checks):
    sensorsched_checks(Mean())


def test_checks_fail(sensorsched_checks):
    sensorsched_checks(Sloppy())
'''


def _run_pytest(cmd: list[str], cwd: FilePath, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


def test_the_pytest_plugin_provides_the_fixtures(tmp_path):
    import os

    (tmp_path / "test_uses_fixtures.py").write_text(PLUGIN_TESTS)
    env = dict(os.environ, PYTEST_DISABLE_PLUGIN_AUTOLOAD="1")
    r = _run_pytest([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p",
                     "sensorsched.testing.pytest_plugin", "test_uses_fixtures.py"], tmp_path, env)
    out = r.stdout + r.stderr
    assert re.search(r"\b1 failed, 2 passed\b", out), out
    assert "During handling" not in out, out
    assert "test_checks_fail - Failed: sloppy failed 1 of" in out and "objective:diagonal-equals-matrix" in out, out
    # loading the plugin loads neither the registry nor a component plugin (conftest.py may still choose)
    probe = ("import sys, sensorsched.testing.pytest_plugin; "
             "print(sorted(m for m in sys.modules if m == 'sensorsched._internal.registry' "
             "or m.startswith('sensorsched_')))")
    r = _run_pytest([sys.executable, "-c", probe], tmp_path, env)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr
    # without the plugin there are no such fixtures
    r = _run_pytest([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "test_uses_fixtures.py"],
                    tmp_path, env)
    assert "fixture 'tiny_problem' not found" in r.stdout, r.stdout


@pytest.fixture(scope="module")
def installed_sensorsched(tmp_path_factory):
    """This tree's sensorsched, installed (not editable) into a throw-away venv over this interpreter."""
    base = tmp_path_factory.mktemp("installed-sensorsched")
    src = base / "sensorsched"
    skip = shutil.ignore_patterns("__pycache__", "*.egg-info", "build")
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "src", src / "src", ignore=skip)
    shutil.copytree(ROOT / "plugins", src / "plugins", ignore=skip)
    # the wheel is built by this interpreter's pip (its isolated build gets the setuptools that
    # pyproject.toml asks for), then installed into the venv
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(base / "dist"), str(src)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    (wheel,) = (base / "dist").glob("sensorsched-*.whl")
    venv = PluginVenv(base / "venv")
    r = venv.run(f"pip install --no-deps {wheel}", base)
    assert r.returncode == 0, r.stdout + r.stderr
    return venv


@pytest.mark.slow  # a wheel built and pip-installed into a throw-away virtual environment
def test_an_installed_sensorsched_gives_pytest_the_fixtures_through_its_entry_point(installed_sensorsched, tmp_path):
    (tmp_path / "test_uses_fixtures.py").write_text(PLUGIN_TESTS)
    venv = installed_sensorsched
    r = venv.run("env -u PYTEST_DISABLE_PLUGIN_AUTOLOAD python -m pytest -q -p no:cacheprovider "
                 "test_uses_fixtures.py", tmp_path)
    out = r.stdout + r.stderr
    assert re.search(r"\b1 failed, 2 passed\b", out) and "objective:diagonal-equals-matrix" in out, out
    assert "warning" not in out.lower(), out  # e.g. no PytestAssertRewriteWarning from the entry point
    r = venv.run("env -u PYTEST_DISABLE_PLUGIN_AUTOLOAD python -m pytest -q -p no:cacheprovider -p no:sensorsched "
                 "test_uses_fixtures.py", tmp_path)
    assert "fixture 'tiny_problem' not found" in r.stdout, r.stdout


def test_the_pytest11_entry_point_names_the_plugin_module():
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["entry-points"]["pytest11"] == {"sensorsched": "sensorsched.testing.pytest_plugin"}


def _fixtures(source: str) -> set[str]:
    """The names of the fixtures a module defines (``name=`` of the decorator, else the function's)."""
    import ast

    out = set()
    for node in ast.parse(source).body:
        if not isinstance(node, ast.FunctionDef):
            continue
        for d in node.decorator_list:
            if "fixture" not in ast.unparse(d):
                continue
            named = [k.value.value for k in getattr(d, "keywords", []) if k.arg == "name"]
            out.add(named[0] if named else node.name)
    return out


def test_the_project_fixtures_do_not_clash_with_the_plugin():
    plugin = _fixtures((ROOT / "src" / "sensorsched" / "testing" / "pytest_plugin.py").read_text())
    assert plugin == {"tiny_problem", "tiny_problem_factory", "seeded_rng", "sensorsched_checks"}
    ours = _fixtures((ROOT / "tests" / "conftest.py").read_text())
    assert ours == {"rng", "tiny", "registry"} and not ours & plugin


# --- the guide documents every check ----------------------------------------------------------------
def test_the_plugin_guide_lists_every_check_id():
    text = (ROOT / "docs" / "plugin-guide.md").read_text()
    missing = [cid for cid in all_check_ids() if f"`{cid}`" not in text]
    assert not missing, f"docs/plugin-guide.md does not list {missing}"


def test_seeded_rng_is_reproducible():
    assert seeded_rng(3).uniform() == seeded_rng(3).uniform() != seeded_rng(4).uniform()
