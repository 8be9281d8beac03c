"""Every vehicle's flights for a search: the plan and the flown lap of each dwell vector, slowed to a whole
number of sampling periods, kept by key.

A candidate of the coordinated search gives every vehicle a dwell vector and a cycle. What a vehicle
flies for them depends on nothing else, so :class:`Fleet` computes it once per key and keeps it:

- per (vehicle, dwell vector): the robust LP's plan (:func:`sensorsched.lp.min_time_profile`) and the
  fastest motion within the vehicle's limits (:func:`sensorsched.flying.fly`: a_max, turn caps, j_max);
- per (vehicle, dwell vector, cycle in samples): that motion slowed to exactly the cycle on the
  stretches outside every region (:func:`sensorsched.trajectory.slow_to` for a trajectory,
  :func:`sensorsched.profile.pad_to` for a profile), and its :class:`~.worst_case.Passes` (when it is in
  each region).

Exact cycles. The exact evaluator takes a cycle whose T rate is within 1e-9 (relative) of a whole number
as that many sampling periods, and ``slow_to`` with a rate stops anywhere within that tolerance: a
trajectory of 19 s could fly 19 - 1.8e-8 s, so two vehicles planned on one 19 s period drift apart by
1.8e-8 s a lap, and the team is not periodic with the period its bound is computed for. Here every
slowed cycle is the target to rounding (a few ulp): the motion is slowed to just below the target
(1e-12 relative) and its speeds then scaled by T / target <= 1 (only ever slower, so every region's dwell
and every limit still hold; the acceleration scales by the square).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sensorsched import PlanningError, Problem, Schedule, VehiclePlan, VelocityProfile
from sensorsched.flying import flies_as_planned, flown_limits_broken, fly
from sensorsched.intervals import pieces
from sensorsched.lp import min_time_profile, region_capacity, region_times
from sensorsched.profile import ceil_samples, pad_to
from sensorsched.trajectory import Motion, Trajectory, free_stretches, slow_to

from .worst_case import Passes

__all__ = ["Fleet", "Flight", "exact_cycle", "fastest_samples"]

#: A flown cycle within this relative distance above n sampling periods counts as n (rounding noise).
_ROUNDING = 1e-12


@dataclass(frozen=True, eq=False)
class Flight:
    """What one vehicle flies for one dwell vector and cycle: the planned ``profile``, the ``motion`` (its
    trajectory under an acceleration limit, else the padded profile), the ``trajectory`` (None without a
    limit) and the :class:`~.worst_case.Passes`."""

    profile: VelocityProfile
    motion: Motion
    trajectory: Trajectory | None
    passes: Passes

    @property
    def samples(self) -> int:
        return self.passes.samples


def fastest_samples(cycle_time: float, rate: float) -> int:
    """The fewest whole sampling periods a lap of ``cycle_time`` s fits in (rounding noise of 1e-12
    relative above a whole number counts as that number)."""
    x = float(cycle_time) * rate
    return max(1, int(np.ceil(x * (1 - _ROUNDING))))


def exact_cycle(motion: Motion, target: float, free_traj: list[tuple[float, float]], free_seg: np.ndarray,
                v_min: float, a_max: float | None) -> Motion:
    """``motion`` slowed to the cycle ``target`` (s) to rounding, outside every region (see the module
    docstring). Raises ValueError when the free stretches cannot hold the extra time at v_min."""
    T = motion.cycle_time
    if isinstance(motion, Trajectory):
        if T < target * (1 - _ROUNDING):
            motion = slow_to(motion, target * (1 - _ROUNDING), free_traj, v_min, a_max)
        c = motion.cycle_time / target
        if c == 1.0:
            return motion
        return motion.scaled(1.0 / c)  # an S-curve by its own law: jerks / k^3 too
    assert isinstance(motion, VelocityProfile)
    if T < target:
        motion = pad_to(motion, target, free_seg, 1.0 / v_min, None)
    c = motion.cycle_time / target
    return motion if c == 1.0 else VelocityProfile(motion.alpha / c, motion.length)


class Fleet:
    """Flights of every vehicle of ``problem`` for J = ``segments`` (LP by ``lp`` / ``solver``), kept by key.

    ``dwell`` vectors are over the points each vehicle's path sees (``seen[v]``, team indices, in order):
    from ``floors`` (the observations flying the region at v_max guarantees, 0 for a region shorter than
    v_max / rate: nothing asked of the LP) to ``caps`` (the most its region holds at v_min).
    ``calls`` counts the LPs, ``slowed`` the slowed laps computed (cache misses)."""

    def __init__(self, problem: Problem, segments: int, lp: str, solver: str) -> None:
        self.problem, self.segments, self.lp, self.solver = problem, segments, lp, solver
        self.subs: list[Problem] = []
        self.seen: list[np.ndarray] = []
        self.caps: list[np.ndarray] = []
        self.floors: list[np.ndarray] = []
        self._free_traj: list[list[tuple[float, float]]] = []
        self._free_seg: list[np.ndarray] = []
        self._ivs: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        rate = problem.rate
        for v in range(problem.team_size):
            sub, idx = problem.for_vehicle(v)
            self.subs.append(sub)
            self.seen.append(idx)
            J = segments
            if sub.N:
                self.caps.append(np.floor(region_capacity(sub, J) * rate * (1 + 1e-12)).astype(np.int64))
                ov = sub.segment_overlaps(J)
                t = region_times(ov, np.full(J, 1.0 / sub.v_max)) * rate
                self.floors.append(np.floor(t * (1 - 1e-9)).astype(np.int64))  # what v_max gives (may be 0)
                self._free_seg.append(np.bincount(ov.indices[ov.data > 0], minlength=J) == 0)
                a, b, _ = pieces(sub.intervals, sub.length)
                self._free_traj.append(free_stretches([list(zip(a.tolist(), b.tolist(), strict=True))], sub.length))
            else:
                self.caps.append(np.zeros(0, dtype=np.int64))
                self.floors.append(np.zeros(0, dtype=np.int64))
                self._free_seg.append(np.ones(J, dtype=bool))
                self._free_traj.append([(0.0, sub.length)])
            ivs = problem.intervals_of(v)
            st = [iv.start for ivl in ivs for iv in ivl]
            en = [iv.end for ivl in ivs for iv in ivl]
            who = [i for i, ivl in enumerate(ivs) for _ in ivl]
            self._ivs.append((np.array(st, dtype=float), np.array(en, dtype=float), np.array(who, dtype=np.int64)))
        # vehicles with the same path, intervals and limits share their flights: the first such one's index
        self.group = [next(u for u in range(v + 1) if problem.vehicles[u] == problem.vehicles[v]
                           and problem.intervals_of(u) == problem.intervals_of(v)) for v in range(problem.team_size)]
        self._planned: dict[tuple[int, tuple[int, ...]], tuple[VelocityProfile, Motion] | None] = {}
        self._flights: dict[tuple[int, tuple[int, ...], int], Flight | None] = {}
        self.calls = 0
        self.slowed = 0

    @property
    def size(self) -> int:
        return len(self.subs)

    def whole_laps(self, schedule: Schedule) -> Schedule:
        """``schedule`` with every vehicle's motion slowed to exactly the next whole number of sampling
        periods (as the exact evaluator pads it, but to rounding), every start kept: what the exact
        evaluator evaluates is then what is flown. A lap already whole to the evaluator's 1e-9, or above a
        whole number by less, is kept as it is (making it exact would speed it up and shorten every dwell
        by as much). Raises ValueError when a lap cannot be padded."""
        plans = []
        for v, plan in enumerate(schedule.plans()):
            sub = self.subs[v]
            motion = plan.flown
            n = int(ceil_samples(motion.cycle_time, sub.rate))  # the exact evaluator's whole number
            if motion.cycle_time >= n / sub.rate:  # whole already, or above it within 1e-9: kept (faster
                plans.append(plan)  # would shorten a dwell by as much)
                continue
            new = exact_cycle(motion, n / sub.rate, self._free_traj[v], self._free_seg[v], sub.v_min, sub.a_max)
            if isinstance(new, Trajectory):
                plans.append(VehiclePlan(plan.profile, plan.start, new))
            else:
                plans.append(VehiclePlan(new, plan.start, None))  # type: ignore[arg-type]
        return Schedule.team(plans, dwell=schedule.dwell, diagnostics=schedule.diagnostics)

    def planned(self, v: int, dwell: tuple[int, ...]) -> tuple[VelocityProfile, Motion] | None:
        """The plan for ``dwell`` and its fastest flown motion, or None when the LP refuses it."""
        key = (self.group[v], dwell)
        if key not in self._planned:
            sub = self.subs[v]
            self.calls += 1
            try:
                alpha, _ = min_time_profile(sub, np.asarray(dwell, dtype=float) / sub.rate, self.segments,
                                            self.lp, self.solver)  # type: ignore[arg-type]
            except PlanningError:
                self._planned[key] = None
            else:
                plan = VelocityProfile(alpha, sub.length)
                self._planned[key] = (plan, plan if flies_as_planned(sub.vehicle) else fly(plan, sub.vehicle))
        return self._planned[key]

    def fastest(self, v: int, dwell: tuple[int, ...]) -> int | None:
        """The fewest whole sampling periods vehicle v's lap for ``dwell`` takes, or None (refused)."""
        got = self.planned(v, dwell)
        return None if got is None else fastest_samples(got[1].cycle_time, self.problem.rate)

    def flight(self, v: int, dwell: tuple[int, ...], samples: int) -> Flight | None:
        """Vehicle v's lap for ``dwell`` slowed to exactly ``samples`` sampling periods, or None (refused,
        the free stretches cannot hold the extra time, or the slowed trajectory breaks the limits)."""
        key = (self.group[v], dwell, samples)
        if key in self._flights:
            return self._flights[key]
        got = self.planned(v, dwell)
        out: Flight | None = None
        if got is not None:
            plan, flown = got
            sub = self.subs[v]
            self.slowed += 1
            try:
                motion = exact_cycle(flown, samples / sub.rate, self._free_traj[v], self._free_seg[v], sub.v_min,
                                     sub.a_max)
            except ValueError:
                motion = None
            if isinstance(motion, Trajectory) and flown_limits_broken(motion, sub.vehicle) is not None:
                motion = None  # a lap the run would refuse (the trajectory arithmetic's rounding): not flown
            if motion is not None:
                st, en, who = self._ivs[v]
                traj = motion if isinstance(motion, Trajectory) else None
                profile = plan if traj is not None else motion
                out = Flight(profile, motion, traj, Passes.of(motion, st, en, who, samples))  # type: ignore[arg-type]
        self._flights[key] = out
        return out
