"""The boundary between the framework and plugin code: calls that name the plugin when they fail, and
checks of what a plugin returns against its interface.

Every call into a path, footprint or process model while a scenario is built goes through
:class:`Guarded`: an exception (SystemExit included; a KeyboardInterrupt stays the user's) or an output
the interface does not allow (a position that is not finite, a footprint answer of the wrong shape, a W
that is not an array of numbers) becomes one :class:`~sensorsched.errors.PluginFailure` line,
``plugin X (package P) failed in HOOK for sweep S trial T: reason``. :func:`probe` tries a sweep point's
components once at resolve time, so that a component broken for every input is refused before any
trial runs. :func:`check_schedule` and :func:`evaluation_problem` check what schedulers and evaluators
return.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ParameterError, PluginFailure, ScenarioError, SensorschedError
from ..evaluation import Evaluation, Value
from ..flying import flies_as_planned, flown_limits_broken, fly_schedule
from ..interfaces import Objective
from ..problem import Problem
from ..profile import VelocityProfile
from ..schedule import Schedule
from ..trajectory import Trajectory

if TYPE_CHECKING:
    from .experiment_model import PlannedScheduler

__all__ = ["Guarded", "guard", "package_of", "unwrap", "reason_of", "call", "probe_path", "probe_footprint",
           "probe_objective", "plan_failure", "check_schedule", "claims_problem", "evaluation_problem"]


def reason_of(e: BaseException) -> str:
    """``Type: first line of the message`` of an exception raised by a plugin."""
    text = str(e).strip()
    return f"{type(e).__name__}: {text.splitlines()[0] if text else 'no message'}"


def call(plugin: str, package: str, hook: str, fn: Callable[..., Any], *args: Any, **kw: Any) -> Any:
    """``fn(*args, **kw)``; whatever it raises (but a KeyboardInterrupt, a missing attribute and the
    framework's own one-line errors) becomes a :class:`PluginFailure` naming the plugin, its package and
    the hook."""
    try:
        return fn(*args, **kw)
    except (SensorschedError, ParameterError, KeyboardInterrupt):
        raise
    except AttributeError as e:
        if fn is getattr and len(args) == 2 and not hasattr(type(args[0]), str(args[1])):
            raise  # no such attribute: getattr(x, name, default) must see an AttributeError
        raise PluginFailure.of(plugin, package, hook, reason_of(e)) from None
    except BaseException as e:  # SystemExit and GeneratorExit included: a plugin must never end the run
        raise PluginFailure.of(plugin, package, hook, reason_of(e)) from None


def _shape_of(x: Any) -> tuple[int, ...]:
    return tuple(np.shape(x))


def _numbers(out: Any) -> np.ndarray | None:
    try:
        a = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        return None
    return a


def _check_position(out: Any, args: tuple[Any, ...]) -> str | None:
    theta = np.asarray(args[0]) if args else np.zeros(0)
    a = _numbers(out)
    if a is None:
        return f"returned {type(out).__name__}, not an array of positions"
    if a.shape != theta.shape + (2,):
        return (f"returned positions of shape {a.shape} for arc lengths of shape {theta.shape} "
                f"(expected {theta.shape + (2,)})")
    if not np.all(np.isfinite(a)):
        k = int(np.flatnonzero(~np.isfinite(a).all(axis=-1).ravel())[0])
        return f"returned a position that is not finite ({a.reshape(-1, 2)[k].tolist()} at theta = " \
               f"{float(np.ravel(theta)[k])!r} m)"
    return None


def _check_heading(out: Any, args: tuple[Any, ...]) -> str | None:
    theta = np.asarray(args[0]) if args else np.zeros(0)
    a = _numbers(out)
    if a is None:
        return f"returned {type(out).__name__}, not an array of headings"
    if a.shape != theta.shape:
        return f"returned headings of shape {a.shape} for arc lengths of shape {theta.shape}"
    if not np.all(np.isfinite(a)):
        return "returned a heading that is not finite"
    return None


def _check_contains(out: Any, args: tuple[Any, ...]) -> str | None:
    offset = np.asarray(args[0]) if args else np.zeros((0, 2))
    want = offset.shape[:-1]
    shape = _shape_of(out)
    if shape != want:
        return f"returned an answer of shape {shape} for offsets of shape {offset.shape} (expected {want})"
    a = np.asarray(out)
    if a.dtype != bool and not (np.issubdtype(a.dtype, np.integer) and np.all((a == 0) | (a == 1))):
        return f"returned {a.dtype} values, not true/false"
    return None


def _check_dynamics(out: Any, args: tuple[Any, ...]) -> str | None:
    if not (isinstance(out, tuple) and len(out) == 2):
        return f"returned {type(out).__name__}, not a pair (W, A)"
    return _check_W(out[0], args) or _check_A(out[1], args)


def _check_W(W: Any, args: tuple[Any, ...]) -> str | None:
    n = len(args[0]) if args else 0
    a = _numbers(W)
    if a is None:
        return f"returned W of type {type(W).__name__}, not an array of numbers"
    if a.shape not in ((n,), (n, n)):
        return f"returned W of shape {a.shape} for {n} points (expected ({n},) or ({n}, {n}))"
    if not np.all(np.isfinite(a)):
        return "returned a W with an entry that is not finite"
    return None


def _check_A(A: Any, args: tuple[Any, ...]) -> str | None:
    if A is None:
        return None
    n = len(args[0]) if args else 0
    a = _numbers(A)
    if a is None:
        return f"returned a drift A of type {type(A).__name__}, not an array of numbers"
    if a.shape not in ((n,), (n, n)):
        return f"returned a drift A of shape {a.shape} for {n} points"
    if not np.all(np.isfinite(a)):
        return "returned a drift A with an entry that is not finite"
    return None


def _positive(what: str) -> Callable[[Any, tuple[Any, ...]], str | None]:
    def check(out: Any, args: tuple[Any, ...]) -> str | None:
        try:
            x = float(out)
        except (TypeError, ValueError):
            return f"gives a {what} of type {type(out).__name__}, not a number"
        if not (np.isfinite(x) and x > 0):
            return f"gives a {what} of {x!r} m: it must be positive and finite"
        return None
    return check


#: output checks by (component kind, attribute): a reason when the output breaks the interface
CHECKS: dict[tuple[str, str], Callable[[Any, tuple[Any, ...]], str | None]] = {
    ("path", "position"): _check_position,
    ("path", "heading"): _check_heading,
    ("path", "length"): _positive("length"),
    ("path", "resolution"): _positive("resolution"),
    ("footprint", "contains"): _check_contains,
    ("footprint", "reach"): _positive("reach"),
    ("footprint", "resolution"): _positive("resolution"),
    ("process", "dynamics"): _check_dynamics,
    ("process", "covariance"): _check_W,
}


class Guarded:
    """A component seen through the boundary: attribute reads and method calls that fail, or give what
    the interface does not allow (:data:`CHECKS`), raise a :class:`PluginFailure` naming the plugin."""

    __slots__ = ("_component", "_kind", "_package", "_field")

    def __init__(self, component: Any, kind: str, package: str, field: str = ""):
        object.__setattr__(self, "_component", component)
        object.__setattr__(self, "_kind", kind)
        object.__setattr__(self, "_package", package)
        object.__setattr__(self, "_field", field or f"scenario.{kind}")

    def __getattr__(self, name: str) -> Any:
        c = object.__getattribute__(self, "_component")
        kind = object.__getattribute__(self, "_kind")
        package = object.__getattribute__(self, "_package")
        field = object.__getattribute__(self, "_field")
        plugin = getattr(type(c), "name", type(c).__name__)
        try:
            value = call(plugin, package, name, getattr, c, name)
        except AttributeError:
            raise
        except ParameterError as e:
            raise ScenarioError(f"{field}.{e.field}: {e.message}") from None
        check = CHECKS.get((kind, name))
        if callable(value) and not isinstance(value, type):
            def method(*args: Any, **kw: Any) -> Any:
                try:
                    out = call(plugin, package, name, value, *args, **kw)
                except ParameterError as e:  # a parameter that does not fit this trial (3 variances, 4 points)
                    raise ScenarioError(f"{field}.{e.field}: {e.message}") from None
                why = check(out, args) if check is not None else None
                if why is not None:
                    raise PluginFailure.of(plugin, package, name, why)
                return out
            return method
        if check is not None:
            why = check(value, ())
            if why is not None:
                raise PluginFailure.of(plugin, package, name, why)
        return value

    def __reduce__(self) -> Any:  # a guarded component pickles as the component itself
        return (_identity, (object.__getattribute__(self, "_component"),))

    def __repr__(self) -> str:
        return f"Guarded({object.__getattribute__(self, '_component')!r})"


def _identity(x: Any) -> Any:
    return x


def guard(component: Any, kind: str, packages: Mapping[str, str], field: str = "") -> Any:
    """``component`` behind the boundary (its package looked up by kind and registered name); a
    :class:`~sensorsched.errors.ParameterError` it raises names the spec ``field`` (default
    ``scenario.KIND``)."""
    if isinstance(component, Guarded):
        return component
    return Guarded(component, kind, package_of(component, kind, packages), field)


def package_of(component: Any, kind: str, packages: Mapping[str, str]) -> str:
    """The package that registered ``component`` (by kind and registered name), as ``packages`` says."""
    return packages.get(f"{kind}:{getattr(type(component), 'name', '')}", "unknown package")


def unwrap(x: Any) -> Any:
    """The component behind a :class:`Guarded`, or ``x``."""
    return object.__getattribute__(x, "_component") if isinstance(x, Guarded) else x


def probe_path(path: Any) -> None:
    """Try a guarded path once: its length, and positions and headings along it (raises PluginFailure)."""
    L = float(path.length)
    path.resolution  # noqa: B018 - read for its check
    theta = np.linspace(0.0, L, 65)[:-1]
    path.position(theta)
    path.heading(theta)


def probe_footprint(footprint: Any) -> None:
    """Try a guarded footprint once: its reach, resolution, and the shape of ``contains``."""
    r = float(footprint.reach)
    footprint.resolution  # noqa: B018 - read for its check
    offset = np.array([[0.0, 0.0], [0.5 * r, 0.0], [0.0, -0.5 * r], [2.0 * r, 2.0 * r]])
    footprint.contains(offset, np.array([0.0, 1.0, 2.0, 3.0]))


def probe_objective(objective: Any, package: str) -> None:
    """Try an objective once on three diagonal and three full covariances: its values must be numbers
    (+-inf allowed) of shape (3,)."""
    plugin = objective.name
    var = np.array([[1.0, 2.0, 3.0], [0.5, 0.25, 4.0], [10.0, 1.0, 0.1]])
    cov = np.stack([np.diag(v) for v in var]) + 0.1 * np.ones((3, 3, 3)) * np.eye(3)[None]
    for hook, x in (("of_diagonal", var), ("of_matrix", cov)):
        out = call(plugin, package, hook, getattr(objective, hook), x)
        a = _numbers(out)
        if a is None:
            raise PluginFailure.of(plugin, package, hook, f"returned {type(out).__name__}, not numbers")
        if a.shape != (3,):
            raise PluginFailure.of(plugin, package, hook, f"returned shape {a.shape} for 3 covariances "
                                   "(expected (3,), one value each)")
        if np.any(np.isnan(a)):
            raise PluginFailure.of(plugin, package, hook, "returned nan for a positive definite covariance")


# --- what a scheduler and an evaluator return ------------------------------------------------------
def plan_failure(entry: PlannedScheduler, reason: str) -> PluginFailure:
    return PluginFailure.of(entry.plugin, entry.package, "plan", reason)


def check_schedule(schedule: object, entry: PlannedScheduler, problem: Problem,
                    objectives: Sequence[Objective] = ()) -> Schedule:
    """The boundary check of a plugin's schedule: a Schedule, one plan per vehicle (a VelocityProfile and,
    if any, a Trajectory: the framework's own types, not other Motion objects), J finite inverse speeds
    within each vehicle's limits, for each vehicle's path; trajectories within the limits, or else (a
    vehicle limit: a_max, turn caps, j_max) the plans flown through :func:`sensorsched.flying.fly`; bounds
    that are numbers >= 0 (any number for a logarithmic objective) or +inf, one point bound per point; dwell counts
    whole and >= 0; diagnostics JSON data. A violation is a :class:`PluginFailure` naming the plugin."""
    if not isinstance(schedule, Schedule):
        raise plan_failure(entry, f"returned {type(schedule).__name__}, not a Schedule")
    plans = schedule.plans()
    if len(plans) != problem.team_size:
        raise plan_failure(entry, f"planned {len(plans)} vehicle(s) for a team of {problem.team_size}")
    limited = []
    for v, (plan, vehicle) in enumerate(zip(plans, problem.vehicles, strict=True)):
        who = f"vehicle {v}: " if problem.team_size > 1 else ""
        if not isinstance(plan.profile, VelocityProfile):
            raise plan_failure(entry, f"{who}returned a profile of type {type(plan.profile).__name__}, not a "
                                      "sensorsched.profile.VelocityProfile")
        if plan.trajectory is not None and not isinstance(plan.trajectory, Trajectory):
            raise plan_failure(entry, f"{who}returned a trajectory of type {type(plan.trajectory).__name__}, not "
                                      "a sensorsched.trajectory.Trajectory (knots: Trajectory.from_knots)")
        a = plan.profile.alpha
        if a.size != entry.scheduler.segments:
            raise plan_failure(entry, f"{who}returned {a.size} inverse speeds for {entry.scheduler.segments} "
                                      "segments")
        lo, hi = 1.0 / vehicle.v_max, 1.0 / vehicle.v_min
        # min and max are NaN when any entry is, and then neither comparison holds
        if not (a.min() >= lo * (1 - 1e-9) and a.max() <= hi * (1 + 1e-9)):
            j = int(np.flatnonzero(~np.isfinite(a) | (a < lo * (1 - 1e-9)) | (a > hi * (1 + 1e-9)))[0])
            raise plan_failure(entry, f"{who}returned the inverse speed {float(a[j])!r} s/m on segment {j}, "
                                      f"outside [1/v_max, 1/v_min] = [{lo:.6g}, {hi:.6g}] s/m (tolerance 1e-9 "
                                      "relative)")
        if abs(plan.profile.length - vehicle.length) > 1e-9 * vehicle.length:
            raise plan_failure(entry, f"{who}planned for a path of {plan.profile.length!r} m, not the "
                                      f"{vehicle.length!r} m path")
        if not (np.isfinite(plan.start)):
            raise plan_failure(entry, f"{who}returned a start that is not a finite arc length")
        if plan.trajectory is not None:
            if abs(plan.trajectory.length - vehicle.length) > 1e-9 * vehicle.length:
                raise plan_failure(entry, f"{who}returned a trajectory for a path of another length")
            why = flown_limits_broken(plan.trajectory, vehicle)
            if why is not None:
                raise plan_failure(entry, f"{who}returned a trajectory outside the vehicle's limits: {why}")
        limited.append(plan.trajectory is None and not flies_as_planned(vehicle))
    why = claims_problem(schedule, entry, problem, objectives)
    if why is not None:
        raise plan_failure(entry, why)
    if any(limited):
        schedule = fly_schedule(schedule, problem)
    return schedule


def _lowest(objective: str, known: Mapping[str, Any]) -> float:
    """The least value of the objective named ``objective`` (its class attribute ``lowest``; -inf for a
    logarithmic one), asked of the planned or evaluated objectives ``known`` or else of the registry; 0
    for a name none has."""
    found: Any = known.get(objective)
    if found is None:
        from .registry import get_registry

        try:
            found = get_registry().get("objective", objective)
        except Exception:  # an objective nobody registered: no exemption
            return 0.0
    # an objective of an older plugin that says it is logarithmic but not its least value: any number
    return -math.inf if getattr(found, "logarithmic", False) else float(getattr(found, "lowest", 0.0))


def claims_problem(schedule: Schedule, entry: PlannedScheduler, problem: Problem,
                    objectives: Sequence[Objective] = ()) -> str | None:
    """What is wrong with a schedule's bounds, point bounds, dwell counts and diagnostics, or None. A bound
    may be below 0 only on an objective whose least value (``Objective.lowest``) is: one planned for or
    evaluated, or a registered one (a scheduler may bound objectives it did not plan for, as knockdown
    bounds log-det)."""
    known = {o.name: o for o in [*objectives, *entry.objectives]}
    for attr in ("bounds", "bounds_planned"):
        for name, b in getattr(schedule, attr).items():
            lowest = _lowest(name, known)
            if math.isnan(b) or b < lowest or (b == -math.inf and lowest > -math.inf):
                what = "its bound" if attr == "bounds" else "its planned bound"
                return (f"{what} on {name} is {b!r}: a bound must be a number >= 0 (any number for a logarithmic "
                        "objective) or +inf")
    n = problem.N
    if schedule.point_bounds is not None:
        try:
            pb = np.asarray(schedule.point_bounds, dtype=float)
        except (TypeError, ValueError):
            return f"its point bounds are {type(schedule.point_bounds).__name__}, not numbers"
        if pb.shape != (n,):
            return f"returned point bounds of shape {pb.shape} for {n} points (one per point)"
        if pb.size and not pb.min() >= 0:  # NaN fails it too
            i = int(np.flatnonzero(np.isnan(pb) | (pb < 0))[0])
            return f"its bound on point {i}'s variance is {float(pb[i])!r}: a variance bound must be >= 0 or +inf"
    if schedule.dwell is not None:
        try:
            d = np.asarray(schedule.dwell, dtype=float)
        except (TypeError, ValueError):
            return f"its dwell counts are {type(schedule.dwell).__name__}, not numbers"
        if d.ndim != 1 or (d.size and not (d.min() >= 0 and d.max() < math.inf and (d == np.round(d)).all())):
            return "its dwell counts are not a list of whole numbers >= 0"
    if not isinstance(schedule.diagnostics, Mapping):
        return f"its diagnostics are {type(schedule.diagnostics).__name__}, not a mapping of names to JSON data"
    where = _not_json(schedule.diagnostics, "diagnostics")
    if where is not None:
        return where
    return None


def _not_json(x: Any, where: str, depth: int = 0) -> str | None:
    """Where ``x`` holds something that is not JSON data (numbers, strings, booleans, null, lists,
    mappings with string keys; numpy scalars and arrays count as their numbers), or None."""
    if depth > 32:
        return f"{where} nests deeper than 32 levels"
    if x is None or isinstance(x, (str, bool, int, float, np.integer, np.floating, np.bool_)):
        return None
    if isinstance(x, np.ndarray):
        return None if x.dtype.kind in "biuf" else f"{where} is an array of {x.dtype}, not numbers"
    if isinstance(x, Mapping):
        for k, v in x.items():
            if not isinstance(k, str):
                return f"{where} has the key {k!r}, not a string"
            got = _not_json(v, f"{where}[{k!r}]", depth + 1)
            if got is not None:
                return got
        return None
    if isinstance(x, (list, tuple)):
        for k, v in enumerate(x):
            got = _not_json(v, f"{where}[{k}]", depth + 1)
            if got is not None:
                return got
        return None
    return f"{where} is of type {type(x).__name__}, not JSON data (numbers, strings, lists and mappings)"


def evaluation_problem(ev: object, objectives: Sequence[Objective]) -> str | None:
    """What is wrong with an evaluator's output for one case, or None: an Evaluation whose values each
    name one of the objectives and hold a number (+inf for unbounded; -inf only for a logarithmic
    objective, the log-det of a singular covariance), never NaN."""
    if not isinstance(ev, Evaluation):
        return f"returned {type(ev).__name__}, not an Evaluation"
    for v in ev.values:
        if not isinstance(v, Value):
            return f"returned a value of type {type(v).__name__}, not a Value"
        if not (isinstance(v.objective, (int, np.integer)) and 0 <= v.objective < len(objectives)):
            return f"returned a value for objective number {v.objective!r} of {len(objectives)}"
        x, obj = v.value, objectives[int(v.objective)]
        try:
            x = float(x)
        except (TypeError, ValueError):
            return f"returned {type(v.value).__name__} as the value of {obj.name}, not a number"
        if math.isnan(x) or (x == -math.inf and not getattr(obj, "logarithmic", False)):
            return (f"the value of objective {obj.name!r} is {x!r}: values must be numbers or +inf "
                    "(-inf only for a logarithmic objective)")
    return None


#: relative tolerance of the check of a schedule's claimed bound against its own steady state
BOUND_RTOL = 1e-9


def exceeds(value: float, bound: float) -> bool:
    """Whether ``value`` is above ``bound`` by more than :data:`BOUND_RTOL` relative."""
    return bool(value > bound + BOUND_RTOL * max(abs(bound), 1e-300))


def bound_broken(problem: Any, schedule: Any, objective: Any, bound: float | None, P0: Any,
                 values: Any) -> float | None:
    """The steady-state value of ``objective`` when ``schedule`` claims a ``bound`` below it, else None.

    Cheap for an honest schedule: only when some evaluated ``values`` exceed the bound is the exact
    periodic steady state (worst case over the sampling phase) computed, since a simulated run may
    exceed a steady-state bound in its transient; the claim is broken when the steady state itself
    exceeds it (by more than :data:`BOUND_RTOL` relative). None too when the steady state cannot be found.
    """
    if bound is None or not np.isfinite(bound):
        return None
    if not any(exceeds(float(v), bound) for v in values if not np.isnan(v)):
        return None
    from ..evaluate import steady_state

    try:
        res = steady_state(problem, schedule, [objective], initial_covariance=P0)
        steady = float(res.values[0])
    except Exception:  # pragma: no cover - an evaluator's limit: nothing can be confirmed
        return None
    return steady if exceeds(steady, bound) else None
