"""The ``coordinated`` scheduler: every vehicle's dwell counts, laps and starts, searched together against
the team's exact objective.

Planned vehicle by vehicle, a team flies plans that know nothing of each other: on one path the vehicles
are spread T / K apart; on different paths each flies its own lap and the passes over the points both
see drift against each other from lap to lap. This scheduler searches, for the planning objective as
the exact evaluator measures it (the worst case over the team's common sampling phase,
:func:`sensorsched.evaluate.steady_state`; :mod:`.search` gives the details):

- every vehicle's dwell counts (observations per lap of each point its path sees, from what v_max gives
  to what its region holds at v_min),
- every vehicle's lap in whole sampling periods, at least the fastest its dwell counts allow: locked at
  a ratio of small whole numbers (1 : 1 : ... : 1 for identical vehicles; for two vehicles on different
  paths also 1 : 2, 2 : 3, 3 : 4 and their inverses: the cycle ratios) or free, the team repeating after
  the least common multiple of the laps, and
- every vehicle's start relative to the first vehicle's, in 1 / ``resolution`` sampling periods (about
  the even spacing for identical vehicles on equal laps).

What is flown. Each vehicle flies the robust LP's plan (Eq. 19) for its dwell counts as the fastest
trajectory within its acceleration limit (:func:`sensorsched.trajectory.limit`), slowed on the stretches
outside every region to exactly its lap (``slow_to``, or ``pad_to`` without a limit): the fastest lap
of its dwell counts rounded up to the next whole sampling period (less than one sampling period of
padding), or a longer lap where the search found one better (``diagnostics["padding"]``: each vehicle's
lap over its fastest whole lap, in sampling periods). A kept fallback flies its laps padded to the next
whole sampling period, as the exact evaluator pads them.

How it searches and why it stops. A local search from every warm start, best first: every vehicle's
single-vehicle knockdown dwell counts (on equal laps for identical vehicles; free laps, and locked at
each ratio with the best of ``start_steps`` starts, for different paths), knockdown's team plan
(identical vehicles: its dwell counts on its padded lap) and constant speed (the counts v_max gives). It
takes the first single move that improves the value (or, at an equal value, the sum of the points' worst
peaks): one observation more or fewer for one vehicle or for every vehicle that sees the point, an
observation traded between two points or moved between two vehicles, a start moved, a lap or the lock
changed. It stops at a local optimum (no single move improves) or after ``max_evaluations`` distinct
candidates shared by every warm start (``diagnostics["stopped"]``). Candidates are scored by
:func:`.worst_case.team_worst_case` (diagonal W and drift; the exact evaluator's numbers to rounding,
from each vehicle's region entry and exit times) or, for a full W, by ``steady_state`` itself.

Never worse than what it could fall back on. The plans a run flies for the single-vehicle schedulers
(constant speed and knockdown, :mod:`.baselines`) and, for identical vehicles, knockdown's team plan are
scored by ``steady_state`` on the planning objective, and so is the search's best; the lowest is
returned (``diagnostics["chosen"]``; ``"kept"`` names a fallback nothing beat by 1e-12 relative). The
bound is the returned schedule's exact worst case on the planning objective, and the point bounds its
points' exact worst peaks (diagonal W). They hold at every sampling phase of the team as flown because
every lap is a whole number of sampling periods to rounding (:mod:`.flights`), so the team repeats
exactly with the period they are computed for: a lap that is whole only to ``ceil_samples``' 1e-9 (what
``slow_to`` with a rate gives) drifts against the others by up to 1e-9 of a lap per lap, and a fallback
flown unpadded is not periodic at all, either way not the team the exact evaluator solved.

A single vehicle gets knockdown's plan, or constant speed (its lap padded to a whole number of sampling
periods) where that is lower on the planning objective as the exact evaluator measures it.

Cost of one candidate, for N points, K vehicles, J segments and knots per lap: a cache hit costs
nothing. A new (vehicle, dwell vector) costs one LP (closed form O(J), or HiGHS) and one ``limit``, and
each new lap length of it one ``slow_to`` (O(knots) with closed-form trajectory arithmetic, bisection
over ``cap_speed`` before that) and one ``time_at`` of its 2 M_v interval ends (M_v intervals on its
path); identical vehicles share these. The exact score costs O(P O log(P O)) for P <= 2 sum_v M_v
phases and O observations per phase in the team period (sum_i d_i times the passes per period), plus
O(P n N) for a trace or log-det objective (n samples in the team period). A dwell move changes one
vehicle's (or, for a point, every vehicle's) flight; a start or lap move changes no flight or one lap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

from sensorsched import (
    EvaluationError,
    Objective,
    ParameterError,
    PlanningError,
    PluginError,
    Problem,
    Schedule,
    Scheduler,
    ceil_samples,
    get_registry,
)
from sensorsched.evaluate import steady_state
from sensorsched.flying import flown_trajectory

from .baselines import baselines, constant_plan
from .flights import Fleet, fastest_samples
from .search import Candidate, Scored, Search, ratios

__all__ = ["Coordinated"]


@dataclass(frozen=True, kw_only=True)
class Coordinated(Scheduler):
    """Every vehicle's dwell counts, laps and starts, chosen together against the team's exact objective
    (see the module docstring).

    Parameters
    ----------
    segments : int
        J, equal segments of each vehicle's profile.
    lp, solver : str
        How each vehicle's robust LP is solved (:func:`sensorsched.lp.min_time_profile`).
    max_evaluations : int
        Most distinct candidates scored, over every warm start (the search stops earlier at a local optimum).
    start_steps : int
        The coarse start move: 1 / start_steps of the vehicle's lap.
    resolution : int
        Starts are searched in 1 / resolution sampling periods.
    max_team_samples : int
        Candidates whose team repeats after more sampling periods are not considered.
    """

    name: ClassVar[str] = "coordinated"
    teams: ClassVar[bool] = True
    lp: Literal["auto", "closed-form", "pulp"] = "auto"
    solver: Literal["highs", "cbc"] = "highs"
    max_evaluations: int = 300
    start_steps: int = 8
    resolution: int = 4
    max_team_samples: int = 2000

    def __post_init__(self) -> None:
        super().__post_init__()
        for name, low in (("max_evaluations", 1), ("start_steps", 1), ("resolution", 1), ("max_team_samples", 1)):
            x = getattr(self, name)
            if not (isinstance(x, int) and not isinstance(x, bool) and x >= low):
                raise ParameterError(name, f"must be a whole number >= {low}, got {x!r}")

    def _knockdown(self) -> Scheduler | None:
        try:
            cls = get_registry().get("scheduler", "knockdown")
        except PluginError:
            return None
        return cls(segments=self.segments, lp=self.lp, solver=self.solver)  # type: ignore[call-arg,return-value]

    def plan(self, problem: Problem, objective: Objective) -> Schedule:
        kd = self._knockdown()
        if problem.team_size == 1:
            if kd is None:
                raise PlanningError("coordinated plans a single vehicle with knockdown, but the knockdown "
                                    "scheduler is not registered (is the plugin disabled?)")
            return self._one(problem, objective, kd)
        fleet = Fleet(problem, self.segments, self.lp, self.solver)
        for v in range(problem.team_size):
            if fleet.subs[v].N == 0:
                raise PlanningError(f"coordinated: vehicle {v} sees no point from its path")
        fallbacks = [(name, s, _exact(problem, s, objective)[0])
                     for name, s in baselines(problem, objective, self.segments, kd)]
        search = Search(problem, objective, fleet, resolution=self.resolution,
                        max_team_samples=self.max_team_samples, max_evaluations=self.max_evaluations,
                        start_steps=self.start_steps)
        starts = self._warm_starts(problem, fleet, fallbacks)
        scored = sorted(((search.scan(c) if scan else search.score(c), name) for name, c, scan in starts),
                        key=lambda x: (x[0].value, x[0].tie))
        best: Scored | None = None
        best_from = ""
        stopped = "local optimum"
        for first, name in scored:
            if search.exhausted:
                stopped = "budget"
                break
            if not math.isfinite(first.value):
                continue
            got = search.descend(first)
            if best is None or got.better_than(best):
                best, best_from = got, name
        if search.exhausted:
            stopped = "budget"
        diagnostics: dict[str, Any] = {
            "objective": objective.name, "evaluations": search.evaluations, "stopped": stopped,
            "lps": fleet.calls, "laps_slowed": fleet.slowed,
            "baselines": {name: _finite(v) for name, _, v in fallbacks},
        }
        ind = next((v for name, _, v in fallbacks if name == "knockdown"), math.inf)
        diagnostics["independent_value"] = _finite(ind)
        tk = next((v for name, _, v in fallbacks if name == "team-knockdown"), None)
        if tk is not None:
            diagnostics["team_knockdown_value"] = _finite(tk)
        found: tuple[Schedule, float, np.ndarray | None] | None = None
        if best is not None and best.flights is not None:
            sched = best.schedule()
            found = (sched, *_exact(problem, sched, objective))
        name, chosen, value = min(fallbacks, key=lambda f: f[2])
        peaks: np.ndarray | None = None
        if found is not None and found[1] < value * (1 - 1e-12) - 1e-300:
            assert best is not None and best.flights is not None
            chosen, value, peaks = found
            laps = [f.samples for f in best.flights]
            fastest = [fastest_samples(fleet.planned(v, d)[1].cycle_time, problem.rate)  # type: ignore[index]
                       for v, d in enumerate(best.candidate.dwell)]
            diagnostics.update(
                chosen="coordinated", warm_start=best_from, value=value,
                dwell=[list(d) for d in best.candidate.dwell], laps=laps, team_samples=math.lcm(*laps),
                padding=[int(a - b) for a, b in zip(laps, fastest, strict=True)],
                lock=list(best.candidate.ratio), starts=list(best.starts), start_shifts=list(best.candidate.shift),
                cycle_time=chosen.cycle_time)
        else:
            # a fallback flies laps that are not whole numbers of sampling periods (a run flies a
            # single-vehicle plan unpadded): such a team is not periodic, and the exact evaluator's worst
            # case is that of the laps padded to whole ones. Fly those padded laps, so that the bound is
            # the worst case of what is flown.
            try:
                chosen = fleet.whole_laps(chosen)
            except ValueError:
                value = math.nan
            else:
                value, peaks = _exact(problem, chosen, objective)
            diagnostics.update(chosen=name, kept=name, kept_as="its laps padded to whole sampling periods",
                               value=_finite(value), search_value=_finite(found[1]) if found is not None else None)
        # the bound: the worst case over every observation pattern of what is flown
        bound, peaks = _exact(problem, chosen, objective, every=True) if math.isfinite(value) else (value, None)
        bounds = {objective.name: bound} if math.isfinite(bound) else {}
        point_bounds = None
        if problem.diagonal and math.isfinite(bound) and peaks is not None and np.all(np.isfinite(peaks)):
            point_bounds = np.asarray(peaks, dtype=float)
        return Schedule.team(chosen.plans(), dwell=None, bounds=bounds, point_bounds=point_bounds,
                             diagnostics=diagnostics)

    def _one(self, problem: Problem, objective: Objective, kd: Scheduler) -> Schedule:
        """A single vehicle: knockdown's plan, or constant speed (its lap padded to a whole number of sampling
        periods) where that is lower on ``objective`` as the exact evaluator measures it."""
        own = kd.plan(problem, objective)
        mine, c = _exact(problem, own, objective)[0], constant_plan(problem, self.segments)
        traj = flown_trajectory(c.profile, problem.vehicle)
        if traj is not None:
            c = Schedule(profile=c.profile, trajectory=traj, diagnostics=c.diagnostics)
        other = _exact(problem, c, objective)[0]
        if not other < mine * (1 - 1e-12) - 1e-300:
            return own
        try:
            team = Fleet(problem, self.segments, self.lp, self.solver).whole_laps(c)
        except ValueError:
            return own
        plan = team.plans()[0]
        flown = Schedule(profile=plan.profile, trajectory=plan.trajectory)
        value, peaks = _exact(problem, flown, objective)
        if not value < mine * (1 - 1e-12) - 1e-300:
            return own
        return Schedule(profile=plan.profile, trajectory=plan.trajectory, bounds={objective.name: value},
                        point_bounds=peaks if problem.diagonal and peaks is not None and np.all(np.isfinite(peaks))
                        else None,
                        diagnostics={"objective": objective.name, "chosen": "constant", "kept": "constant",
                                     "kept_as": "its lap padded to a whole number of sampling periods",
                                     "baselines": {"knockdown": _finite(mine), "constant": _finite(other)},
                                     "value": value})

    def _warm_starts(self, problem: Problem, fleet: Fleet,
                     fallbacks: list[tuple[str, Schedule, float]]) -> list[tuple[str, Candidate, bool]]:
        """Candidates from the fallbacks' dwell counts (see the module docstring), clipped to what each
        vehicle's regions allow, each with whether its starts are scanned first."""
        K = fleet.size
        ones = (1,) * K
        out: list[tuple[str, Candidate, bool]] = []

        def clip(v: int, d: Any) -> tuple[int, ...]:
            d = np.asarray(d, dtype=np.int64)
            return tuple(int(x) for x in np.minimum(np.maximum(d, np.minimum(fleet.floors[v], fleet.caps[v])),
                                                    fleet.caps[v]))

        dwells = [("constant", [clip(v, fleet.floors[v]) for v in range(K)])]
        by_name = {name: s for name, s, _ in fallbacks}
        kd = by_name.get("knockdown")
        if kd is not None:
            dw = self._dwell_of(kd, problem, fleet)
            if dw is not None:
                dwells.append(("knockdown", [clip(v, d) for v, d in enumerate(dw)]))
        if problem.identical_vehicles:
            out += [(name, Candidate.locked(d, ones), False) for name, d in dwells]
            team = by_name.get("team-knockdown")
            if team is not None and team.dwell is not None and "cycle_time" in team.diagnostics:
                lap = int(ceil_samples(float(team.diagnostics["cycle_time"]), problem.rate))
                d = clip(0, team.dwell)
                fast = fleet.fastest(0, d)
                if fast is not None:
                    out.append(("team-knockdown", Candidate.locked([d] * K, ones, max(0, lap - fast)), False))
        else:
            out += [(name, Candidate.free(d), False) for name, d in dwells]
            out += [(f"{name} {':'.join(map(str, r))}", Candidate.locked(d, r), True)
                    for name, d in dwells if name == "knockdown" for r in ratios(K)]
        return out

    @staticmethod
    def _dwell_of(schedule: Schedule, problem: Problem, fleet: Fleet) -> list[Any] | None:
        """Every vehicle's dwell counts of a single-vehicle knockdown plan flown by the team."""
        if schedule.dwell is not None and problem.identical_vehicles:
            return [schedule.dwell for _ in range(fleet.size)]
        per = schedule.diagnostics.get("vehicles")
        if isinstance(per, list) and len(per) == fleet.size and all("dwell" in p for p in per):
            return [p["dwell"] for p in per]
        return None


def _exact(problem: Problem, schedule: Schedule, objective: Objective,
           every: bool = False) -> tuple[float, np.ndarray | None]:
    """``objective``'s worst case over the team's common sampling phase and every point's worst peak
    (inf and None when the exact evaluator cannot evaluate the schedule). ``every``: over every distinct
    observation pattern (``patterns="all"``), for a bound: the default skips patterns a neighbour dominates,
    and a pattern in which two vehicles observe a point at one sample can be skipped wrongly there."""
    try:
        res = steady_state(problem, schedule, [objective], patterns="all" if every else "worst")
    except EvaluationError:
        return math.inf, None
    return float(res.values[0]), res.point_peaks


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)
