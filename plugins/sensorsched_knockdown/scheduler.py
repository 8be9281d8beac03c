"""The ``knockdown`` scheduler: Greedy Knockdown dwell counts, then the robust LP (Eq. 19)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, ClassVar, Literal

import numpy as np

from sensorsched import (
    EvaluationError,
    Objective,
    ParameterError,
    PlanningError,
    Problem,
    Schedule,
    Scheduler,
    VehiclePlan,
    VelocityProfile,
)
from sensorsched import objective as objective_named
from sensorsched.evaluate import bound_team, steady_state
from sensorsched.flying import flies_as_planned, flown_trajectory, fly
from sensorsched.intervals import TIE_TOL, pieces
from sensorsched.lp import min_time_profile, region_capacity
from sensorsched.profile import ceil_samples, pad_to
from sensorsched.team import independent, spread
from sensorsched.trajectory import Trajectory, free_stretches, slow_to

from . import accel
from .bound import PeakOracle, Peaks
from .cycle import BrakingCycle, CycleModel, MarginCycle, PassCycle, TurnCycle, samples_per_cycle
from .gap import gap_convention
from .greedy import GreedyResult, Rule, greedy_knockdown, v_min_capacity

__all__ = ["Knockdown"]


#: the objectives a plan records its bounds on, whatever it planned for: each bound is asked of the objective,
#: its value of the per-point peaks (Lemma 3 bounds every point, and these objectives are monotone)
BOUNDED = ("spectral-radius", "trace", "log-det")


def _bounds_of(peaks: np.ndarray) -> dict[str, float]:
    return {o.name: float(o.of_diagonal(peaks)) for o in map(objective_named, BOUNDED)}


def _passes_apart(problem: Problem, team: Schedule, objective: Objective) -> Schedule:
    """Team knockdown's plan with its closed-form bound where that is the team's, else the exact team bound.

    Lemma 3 with the pass period P = T / K needs every point's passes apart in time: a vehicle's time in
    the point's region at most P (up to the tie rule's 1e-9 sampling periods), so that no two vehicles see
    it at once. Where a dwell is longer than P the passes overlap, two vehicles observe the point at the
    same instants, and the closed form is no bound (a point dwelt 21 s with P = 20 s: 2.68 against its exact
    3.66): the team records its exact worst case instead (:func:`sensorsched.evaluate.bound_team`)."""
    flown = team.plans()[0].flown
    P = flown.cycle_time / problem.team_size
    slack = TIE_TOL / problem.rate
    T = flown.cycle_time

    def inside(start: float, end: float) -> float:  # time from start to end, going forward
        d = float(flown.time_at(end) - flown.time_at(start))
        return d + T if d < 0 else d

    late = [i for i, pt in enumerate(problem.points)
            if sum(inside(iv.start, iv.end) for iv in pt.intervals) > P + slack]
    if not late:
        return team
    i = late[0]
    reason = (f"point {i} is in its region longer than the pass period of {P:.6g} s: the passes overlap, and "
              "Lemma 3 with the pass period does not bound the team")
    bare = Schedule.team(team.plans(), dwell=team.dwell,
                         diagnostics={**team.diagnostics, "closed_form_bound": f"none: {reason}"})
    return bound_team(problem, bare, [team], [objective])


@dataclass(frozen=True, kw_only=True)
class Knockdown(Scheduler):
    """The paper's method: Greedy Knockdown dwell counts, then the fastest profile that guarantees them.

    The greedy (Algorithm 1) picks d_i, the observations per cycle of each point, minimising the
    objective of the worst-case peaks (Lemma 3 / Eq. 17, corrected) under the Eq. 18 cycle time; the
    robust LP (Eq. 19) then finds the fastest inverse-speed profile that spends d_i / rate seconds in
    every sensing region. The bound is recomputed from the cycle time the profile actually has.

    Parameters
    ----------
    segments : int
        J, equal segments of the profile.
    lp : {"auto", "closed-form", "pulp"}
        How the robust LP is solved (:func:`sensorsched.lp.min_time_profile`).
    solver : {"highs", "cbc"}
        PuLP solver for the ``pulp`` path.
    gap : {"corrected", "published-2019"}
        Gap convention of the bound: ``corrected`` (tight and valid, the default) or the authors' 2019
        code (growth ceil(T rate) / rate after a series, W_i per observation within it; loose).
    max_depth : int or None
        None (default): the provably safe end condition. An integer reproduces the authors' code, which
        stops as soon as the next observation would bring some d_i to it (6 in their code) without
        evaluating that state, so d_i <= max_depth - 1.
    accelerate : bool
        True (default): the greedy runs on the accelerator (:mod:`sensorsched_knockdown.accel`); False: on
        the readable implementation of Algorithm 1 and Eq. 17 (:mod:`sensorsched_knockdown.greedy`,
        :mod:`sensorsched_knockdown.bound`), much slower. Both give the same schedule, bit for bit.
    plan_limits : bool
        With an acceleration limit (``vehicle.a_max``): True (default) plans with the braking into and out
        of every dwell in the greedy's cycle time (:class:`~sensorsched_knockdown.cycle.BrakingCycle`),
        and with turn caps (``vehicle.a_lat``) or a jerk limit (``vehicle.j_max``) with the speed the turns
        leave and the S-curves' longer speed changes too (:class:`~sensorsched_knockdown.cycle.TurnCycle`);
        False plans as without the limits. Either way the plan is flown as the fastest trajectory within
        the limits (:func:`sensorsched.flying.fly`), and the bound is recomputed for its longer cycle
        (``bound``; the plan's own is ``bound_planned``).
    margin : int
        m >= 0 extra samples per pass: every point dwells d_i + m samples and the bound counts d_i, so it
        holds whenever at most m samples of each pass are lost (:class:`~sensorsched_knockdown.cycle.
        MarginCycle`); ``dwell`` records d_i + m. 0 (default): the paper's plan.

    A drift (a diagonal A: points that forget, x_i' = a_i x_i + w_i) enters the bound through each point's
    growth p -> e^{2 a s} p + W s exprel(2 a s) (:mod:`sensorsched_knockdown.bound`).

    Teams, and what they fly. K identical vehicles on one path are planned for the pass period T / K
    (:class:`~sensorsched_knockdown.cycle.PassCycle`): every vehicle flies the plan as the fastest
    trajectory within its limit, slowed on the stretches outside every region to a lap of K whole pass
    periods, K ceil(T_f rate / K) / rate for the time-optimal lap T_f (padded by less than K sampling
    periods a lap: ``diagnostics["cycle_time"]`` against ``["cycle_time_fastest"]``), the vehicles T / K
    apart, where the bound is tight. Vehicles on different paths (or with different limits) get one plan
    each, on the points their own path sees, flown time-optimally and unpadded from their own theta = 0.
    Either plan is then compared with what the team could fly instead, on the planning objective as the
    exact evaluator measures it (the worst case over the team's common sampling phase,
    :func:`sensorsched.evaluate.steady_state`): constant speed and, for identical vehicles, the
    single-vehicle knockdown plan, both spread T / K apart as a run flies a single-vehicle plan. One that
    is lower by more than 1e-12 (relative) is returned instead (``diagnostics["kept"]`` names it), its laps
    padded to whole sampling periods so that its bound, the exact worst case, is that of what is flown;
    ``diagnostics["candidates"]`` gives each candidate's exact value. A single vehicle's plan is never
    compared (the paper's method, unchanged).

    Points whose sensing region is not a single interval are refused: the bound assumes one series of
    observations per cycle. With a full W the plan uses its diagonal; ``point_bounds`` then bound the
    diagonal entries only, and no bound on the objectives is reported.
    """

    name: ClassVar[str] = "knockdown"
    lp: Literal["auto", "closed-form", "pulp"] = "auto"
    solver: Literal["highs", "cbc"] = "highs"
    gap: Literal["corrected", "published-2019"] = "corrected"
    max_depth: int | None = None
    accelerate: bool = True
    plan_limits: bool = True
    margin: int = 0
    teams: ClassVar[bool] = True

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.lp not in ("auto", "closed-form", "pulp"):
            raise ParameterError("lp", f"must be auto, closed-form or pulp, got {self.lp!r}")
        if self.solver not in ("highs", "cbc"):
            raise ParameterError("solver", f"must be highs or cbc, got {self.solver!r}")
        if self.gap not in ("corrected", "published-2019"):
            raise ParameterError("gap", f"must be corrected or published-2019, got {self.gap!r}")
        if self.max_depth is not None and not (isinstance(self.max_depth, int) and self.max_depth >= 1):
            raise ParameterError("max_depth", f"must be a whole number >= 1 or null, got {self.max_depth!r}")
        if not isinstance(self.accelerate, bool):
            raise ParameterError("accelerate", f"must be true or false, got {self.accelerate!r}")
        if not isinstance(self.plan_limits, bool):
            raise ParameterError("plan_limits", f"must be true or false, got {self.plan_limits!r}")
        if not (isinstance(self.margin, int) and not isinstance(self.margin, bool) and 0 <= self.margin <= 1000):
            raise ParameterError("margin", f"must be a whole number of samples in [0, 1000], got {self.margin!r}")

    # --- pieces, public so that tests and studies can reuse them ---------------------------------------
    def check(self, problem: Problem) -> None:
        """Refuse problems outside the method: no point at all, a point with no or several sensing intervals."""
        if problem.N == 0:
            raise PlanningError("knockdown: no point is seen from the path (nothing to dwell on)")
        for i, p in enumerate(problem.points):
            if len(p.intervals) == 0:
                raise PlanningError(f"knockdown: point {i} is never inside the footprint")
            if len(p.intervals) > 1:
                raise PlanningError(f"knockdown: point {i} has {len(p.intervals)} sensing intervals; the "
                                    "bound assumes a single series of observations per cycle (one interval "
                                    "per point)")

    def capacity(self, problem: Problem) -> np.ndarray:
        """v_min capacity of every point: the most d_i with d_i / rate within its region at v_min; (N,)."""
        cap = v_min_capacity(region_capacity(problem, self.segments), problem.rate)
        short = np.flatnonzero(cap < 1)
        if short.size:
            i = int(short[0])
            raise PlanningError(f"knockdown: point {i} cannot get one observation per cycle: its region "
                                f"takes less than one sampling period even at v_min = {problem.v_min:g} m/s")
        return cap

    def drift(self, problem: Problem) -> np.ndarray | None:
        """The points' own drift (a diagonal A, per second), None for the random walk; refuses what the
        bound does not cover (a drift that couples points, or a drift with a published gap)."""
        if problem.random_walk:
            return None
        if not problem.drift_diagonal:
            raise PlanningError("knockdown: the drift A couples points (it is not diagonal); the bound needs each "
                                "point's own dynamics: use periodic-riccati, which plans on the coupled drift "
                                "(from knockdown on its diagonal part), or constant")
        if self.gap != "corrected":
            raise PlanningError(f"knockdown: the {self.gap} gap convention is the random walk's; with a drift "
                                "use gap: corrected")
        return problem.A_diag

    def cycle_model(self, problem: Problem, vehicles: int = 1) -> CycleModel:
        """The greedy's cycle time: Eq. 18, with the braking of every dwell under an acceleration limit and
        the turn caps and jerk limit of the vehicle (``plan_limits``: :class:`~.cycle.BrakingCycle`,
        :class:`~.cycle.TurnCycle`), and for a team of identical vehicles the time between passes."""
        a_max, vehicle = problem.a_max, problem.vehicle
        base: CycleModel
        if self.plan_limits and (vehicle.speed_caps or vehicle.j_max is not None):
            base = TurnCycle.turns(problem)
        elif a_max is not None and self.plan_limits:
            base = BrakingCycle.braking(problem, a_max)
        else:
            base = CycleModel.of(problem)
        model = base if vehicles == 1 else PassCycle.of_team(base, vehicles)
        return model if self.margin == 0 else MarginCycle.of_margin(model, self.margin)

    def dwell(self, problem: Problem, objective: Objective, vehicles: int = 1) -> GreedyResult:
        """Greedy Knockdown dwell counts for ``objective`` (for a team of ``vehicles`` identical ones)."""
        rule: Rule
        if objective.name == "spectral-radius":
            rule, reduce = "max", None
        elif objective.monotone:
            rule, reduce = "decrease", objective.of_diagonal
        else:
            raise PlanningError(f"knockdown: objective {objective.name!r} is not monotone; the greedy needs "
                                "a monotone objective of the per-point peaks")
        capacity = self.capacity(problem) - self.margin
        if np.any(capacity < 1):
            i = int(np.argmax(capacity < 1))
            raise PlanningError(f"knockdown: point {i} cannot take 1 + margin = {1 + self.margin} samples per "
                                f"cycle: its region holds {capacity[i] + self.margin} at v_min")
        search = accel.greedy_knockdown if self.accelerate else greedy_knockdown  # the same result, bit for bit
        return search(problem.W_diag, problem.V, self.cycle_model(problem, vehicles), capacity, rule=rule,
                      reduce=reduce, gap=self.gap, max_depth=self.max_depth, drift=self.drift(problem))

    def point_bounds(self, problem: Problem, dwell: np.ndarray, cycle_time: float,
                     oracle: PeakOracle | None = None) -> np.ndarray:
        """Worst-case peak of every point for ``dwell`` and the realised ``cycle_time`` (s; for a team the
        time between passes); (N,).

        ``oracle``: the greedy's peaks of these points (:attr:`GreedyResult.oracle`), if at hand: the same
        numbers, faster; it must cover ``dwell`` (the greedy's covers the dwell counts it returns).
        """
        gap = gap_convention(self.gap)
        if oracle is None or oracle.gap != gap:
            oracle = Peaks(problem.W_diag, problem.V, problem.rate, gap, self.drift(problem))
        return oracle(np.asarray(dwell), samples_per_cycle(float(cycle_time), problem.rate))

    # --- the Scheduler interface -------------------------------------------------------------------
    def plan(self, problem: Problem, objective: Objective) -> Schedule:
        if problem.team_size == 1:
            return self._plan(problem, objective)
        return self._plan_team(problem, objective)

    def _plan_team(self, problem: Problem, objective: Objective) -> Schedule:
        """A team's plan: knockdown's own (the pass period T / K for identical vehicles, else one plan per
        vehicle on the points its path sees), or the best of the baselines it can build when one of them
        is lower on ``objective`` as the exact evaluator measures it (the class docstring)."""
        if problem.identical_vehicles:  # the pass period T / K (the docstring of .cycle.PassCycle)
            own = _passes_apart(problem, self._plan(problem.for_vehicle(0)[0], objective, problem.team_size),
                                objective)
            own_name = "team-knockdown"
        else:
            subs = [problem.for_vehicle(v) for v in range(problem.team_size)]
            plans = []
            for v, (sub, _) in enumerate(subs):
                try:
                    plans.append(self._plan(sub, objective))
                except PlanningError as e:
                    raise PlanningError(f"knockdown (vehicle {v}): {e}") from None
            # the team's own bound, not each vehicle's
            own = bound_team(problem, independent(problem, plans, [idx for _, idx in subs]), plans, [objective])
            own_name = "knockdown"
        candidates: list[tuple[str, Schedule]] = [(own_name, own)]
        if problem.identical_vehicles:
            try:
                candidates.append(("knockdown", spread(self._plan(problem.for_vehicle(0)[0], objective),
                                                       problem.team_size)))
            except PlanningError:
                pass
        candidates.append(("constant", _constant_team(problem, self.segments)))
        values = [_exact_value(problem, s, objective) for _, s in candidates]
        k = int(np.argmin(values))
        if not values[k] < values[0] * (1 - 1e-12):
            k = 0
        name, chosen = candidates[k]
        report = {"candidates": {n: (v if np.isfinite(v) else None) for (n, _), v in zip(candidates, values,
                                                                                         strict=True)},
                  "chosen": name}
        if k == 0:
            return replace(chosen, diagnostics={**chosen.diagnostics, **report})
        # a baseline flies laps that are not whole numbers of sampling periods, so the team is not periodic and
        # the exact evaluator's worst case is that of the laps padded to whole ones: fly those padded laps
        try:
            chosen = _whole_laps(problem, chosen, self.segments)
        except ValueError:
            return own
        value = _exact_value(problem, chosen, objective)
        if not value < values[0] * (1 - 1e-12):
            return replace(own, diagnostics={**own.diagnostics, **report, "chosen": own_name})
        bound, peaks = _exact(problem, chosen, objective, every=True)  # the bound: over every pattern
        return Schedule.team(chosen.plans(), dwell=chosen.dwell, bounds={objective.name: bound},
                             point_bounds=peaks if problem.diagonal else None,
                             diagnostics={**chosen.diagnostics, **report, "kept": name,
                                          "kept_as": "its laps padded to whole sampling periods",
                                          "bound": "the exact worst case over the team's common sampling phase"})

    def _plan(self, problem: Problem, objective: Objective, vehicles: int = 1) -> Schedule:
        """One vehicle's plan, or with ``vehicles`` > 1 the plan every vehicle of an identical team flies,
        spaced T / K apart (the cycle padded so that the passes are whole sampling periods apart)."""
        self.check(problem)
        g = self.dwell(problem, objective, vehicles)
        flown_dwell = g.dwell + self.margin
        alpha, info = min_time_profile(problem, flown_dwell / problem.rate, self.segments, self.lp, self.solver)
        sched = Schedule.from_alpha(alpha, problem.length)
        if flies_as_planned(problem.vehicle) and vehicles == 1 and self.margin == 0:
            return self._schedule(problem, objective, g, sched, info)
        profile = sched.profile
        flown: Any = fly(profile, problem.vehicle)
        fastest = flown.cycle_time
        if vehicles > 1:  # whole sampling periods between passes, where the bound is tight
            passes = float(np.ceil(flown.cycle_time * problem.rate / vehicles * (1 - 1e-12)))
            flown = _pad(problem, flown, vehicles * passes / problem.rate, self.segments)
            if not isinstance(flown, Trajectory):
                profile = flown
        T = flown.cycle_time
        lost = self.margin / problem.rate  # the margin's bound: m sample counts more (MarginCycle)
        peaks = self.point_bounds(problem, g.dwell, T / vehicles + lost, g.oracle)
        planned = self.point_bounds(problem, g.dwell, sched.cycle_time / vehicles + lost, g.oracle)
        diag = problem.diagonal
        bounds = _bounds_of(peaks) if diag else {}
        diagnostics: dict[str, Any] = {
            "dwell": flown_dwell.tolist(), "cycle_time": T, "cycle_time_planned": sched.cycle_time,
            "cycle_time_model": g.cycle_time * vehicles, "samples_per_cycle": samples_per_cycle(T, problem.rate),
            "bounds": bounds, "bound_planned": float(np.max(planned)), "lp": info["lp"], "solver": info["solver"],
            "lp_nudges": info["nudges"], "plan_limits": self.plan_limits, "a_max": problem.a_max,
            "vehicles": vehicles,
            "greedy": {"rule": "max" if objective.name == "spectral-radius" else "decrease",
                       "objective": objective.name, "steps": g.steps, "best_step": g.best_step,
                       "stopped": g.stopped},
            "gap": self.gap, "max_depth": self.max_depth,
        }
        if vehicles > 1:  # the time-optimal lap below the padded one
            diagnostics["cycle_time_fastest"] = fastest
        if self.margin:
            diagnostics["margin"] = self.margin
            diagnostics["bound_assumes"] = (f"at most {self.margin} lost sample(s) per pass: {self.margin} extra "
                                            "samples dwelt per point, the bound counts the others")
            diagnostics["dwell_counted"] = g.dwell.tolist()
        if not diag:
            diagnostics["note"] = "full W: the plan uses diag(W); point_bounds bound diagonal entries only"
        traj = flown if isinstance(flown, Trajectory) else None
        one = Schedule(profile=profile, trajectory=traj, dwell=flown_dwell.copy(), bounds=bounds, point_bounds=peaks,
                       diagnostics=diagnostics, bounds_planned=_bounds_of(planned) if diag and traj is not None else {})
        return one if vehicles == 1 else spread(one, vehicles, keep_bounds=True)  # bounds of the pass period

    def _schedule(self, problem: Problem, objective: Objective, g: GreedyResult, sched: Schedule,
                  info: dict[str, Any]) -> Schedule:
        """The paper's case (one vehicle, no acceleration limit): the plan is flown as planned."""
        T = sched.cycle_time
        samples = samples_per_cycle(T, problem.rate)
        if samples == samples_per_cycle(g.cycle_time, problem.rate):
            peaks = g.peaks.copy()  # the greedy's peaks of this dwell at this sample count: the same numbers
        else:
            peaks = self.point_bounds(problem, g.dwell, T, g.oracle)
        diag = problem.diagonal
        bounds = _bounds_of(peaks) if diag else {}
        diagnostics: dict[str, Any] = {
            "dwell": g.dwell.tolist(),
            "cycle_time": T,
            "cycle_time_eq18": g.cycle_time,
            "samples_per_cycle": samples,
            "bounds": bounds,
            "bound_planned": g.value,
            "lp": info["lp"],
            "solver": info["solver"],
            "lp_nudges": info["nudges"],
            "greedy": {"rule": "max" if objective.name == "spectral-radius" else "decrease",
                       "objective": objective.name, "steps": g.steps, "best_step": g.best_step,
                       "stopped": g.stopped},
            "gap": self.gap,
            "max_depth": self.max_depth,
        }
        if not diag:
            diagnostics["note"] = "full W: the plan uses diag(W); point_bounds bound diagonal entries only"
        return Schedule(profile=sched.profile, dwell=g.dwell.copy(), bounds=bounds, point_bounds=peaks,
                        diagnostics=diagnostics)


def _pad(problem: Problem, flown: Any, target: float, segments: int, exact: bool = False) -> Any:
    """``flown`` (a profile or a trajectory) slowed to ``target`` s outside every region (``exact``: to
    1e-12 relative, raising ValueError, else until T rate is whole)."""
    rate = None if exact else problem.rate
    try:
        if isinstance(flown, Trajectory):
            a, b, _ = pieces(problem.intervals, problem.length)
            free = free_stretches([list(zip(a.tolist(), b.tolist(), strict=True))], problem.length)
            return slow_to(flown, target, free, problem.v_min, problem.a_max, rate)
        ov = problem.segment_overlaps(segments)
        free_seg = np.bincount(ov.indices[ov.data > 0], minlength=segments) == 0
        return pad_to(flown, target, free_seg, 1.0 / problem.v_min, rate)
    except ValueError as e:
        if exact:
            raise
        raise PlanningError(f"knockdown: cannot space the team's passes by whole sampling periods: {e}") from None


def _constant_team(problem: Problem, segments: int) -> Schedule:
    """Constant speed as a run flies it for the team: every vehicle at v_max (the ``constant`` scheduler's
    plan), spread T / K apart over identical vehicles, else each from its own theta = 0, flown within its
    limits (:func:`sensorsched.flying.fly`)."""
    def one(p: Problem) -> Schedule:
        return Schedule.from_alpha(np.full(segments, 1.0 / p.v_max), p.length, diagnostics={"speed": p.v_max})

    if problem.identical_vehicles:
        team = spread(one(problem.for_vehicle(0)[0]), problem.team_size)
    else:
        subs = [problem.for_vehicle(v) for v in range(problem.team_size)]
        team = independent(problem, [one(sub) for sub, _ in subs], [idx for _, idx in subs])
    plans = [VehiclePlan(p.profile, p.start, p.trajectory if p.trajectory is not None
                         else flown_trajectory(p.profile, vehicle))
             for p, vehicle in zip(team.plans(), problem.vehicles, strict=True)]
    return Schedule.team(plans, diagnostics={"team": team.diagnostics.get("team"), "speed": problem.v_max})


def _exact(problem: Problem, schedule: Schedule, objective: Objective,
           every: bool = False) -> tuple[float, np.ndarray | None]:
    """``objective``'s worst case over the team's common sampling phase (inf when it cannot be evaluated)
    and every point's worst peak (None unless all are finite); ``every``: over every distinct observation
    pattern (``patterns="all"``, for a bound: the default skips patterns a neighbour dominates, and a
    pattern in which two vehicles observe a point at one sample can be skipped wrongly there)."""
    try:
        res = steady_state(problem, schedule, [objective], patterns="all" if every else "worst")
    except EvaluationError:
        return float("inf"), None
    pk = np.asarray(res.point_peaks, dtype=float)
    return float(res.values[0]), (pk if np.all(np.isfinite(pk)) else None)


def _exact_value(problem: Problem, schedule: Schedule, objective: Objective) -> float:
    return _exact(problem, schedule, objective)[0]


def _whole_laps(problem: Problem, schedule: Schedule, segments: int) -> Schedule:
    """``schedule`` with every vehicle's motion slowed outside every region to exactly the next whole number
    of sampling periods (the exact evaluator's padding, to rounding: slowed to just below it, then every
    speed scaled by T / target <= 1); starts kept; a lap whole to the evaluator's 1e-9 already is kept.
    Raises ValueError when a lap cannot be padded."""
    plans = []
    for v, plan in enumerate(schedule.plans()):
        sub = problem.view(v)
        motion = plan.flown
        target = float(ceil_samples(motion.cycle_time, problem.rate)) / problem.rate  # the exact evaluator's
        if motion.cycle_time >= target:  # whole, or above a whole number within 1e-9: kept (faster would
            plans.append(plan)  # shorten every dwell as much)
            continue
        slowed: Any
        if isinstance(motion, Trajectory):
            slowed = motion
            if motion.cycle_time < target * (1 - 1e-12):
                slowed = _pad(sub, motion, target * (1 - 1e-12), segments, exact=True)
            c = slowed.cycle_time / target
            plans.append(VehiclePlan(plan.profile, plan.start,
                                     slowed if c == 1.0 else slowed.scaled(1.0 / c)))
        else:
            slowed = _pad(sub, motion, target, segments, exact=True) if motion.cycle_time < target else motion
            c = slowed.cycle_time / target
            plans.append(VehiclePlan(slowed if c == 1.0 else VelocityProfile(slowed.alpha / c, slowed.length),
                                     plan.start, None))
    return Schedule.team(plans, dwell=schedule.dwell, diagnostics=schedule.diagnostics)
