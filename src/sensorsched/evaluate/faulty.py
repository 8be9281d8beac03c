"""Runs that do not go as planned: faults (lost samples, speed errors) and closed-loop policies.

A :class:`Run` is one realised run: its initial position, the instants each vehicle lost and, when the
motion differs from the plan, each vehicle's realised run trajectory (:mod:`sensorsched.faults`). Its
values come from the same kernel as every time-domain row (:func:`~sensorsched.evaluate.run_kernel`),
on observations re-computed from the run alone, so a row re-computes from what the record stores.

:func:`fly_policy` runs a closed-loop policy step by step over a batch of runs: at each instant the
covariance is updated with what the vehicle sees (minus lost samples), the policy's controller sets the
commanded speed for the next sampling period (limited to [v_min, v_max] and, with an acceleration limit,
to a_max / rate of change), and the vehicle covers the period at that speed times the run's speed factor.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..faults import Realisation, as_trajectory, lost_where_seen, run_positions, warp
from ..interfaces import FaultModel, Objective
from ..intervals import observation_mask, tie_shift
from ..kalman import update_diagonal, update_matrix
from ..problem import Problem
from ..schedule import Schedule
from ..scurve import as_scurve
from ..team import DEFAULT_TEAM_START, start_positions
from ..trajectory import Trajectory
from .simulate import SimulationResult, _Flow, _inputs, _kind, run_kernel, sample_instants, window_start

__all__ = ["Run", "realise_runs", "run_observations", "simulate_runs", "fly_policy", "simulate_policy"]


@dataclass(frozen=True, eq=False)
class Run:
    """One realised run of a schedule.

    ``lost`` is (V, K) bool over the sample instants; ``motion`` one run trajectory per vehicle (knots in
    unwrapped distance from the vehicle's start) or None when every vehicle flies its plan.
    """

    initial_position: float
    lost: np.ndarray
    motion: tuple[Trajectory, ...] | None = None
    fault: str = ""
    repeat: int | None = None

    def record(self, seen: np.ndarray) -> dict[str, Any]:
        """The record's entry (without scheduler and plan objective): ``dropped`` as the lost instants at
        which the vehicle saw a point (one list per vehicle for a team), ``trajectory`` the realised knots."""
        dropped = [lost_where_seen(self.lost[v], seen[v]) for v in range(self.lost.shape[0])]
        out: dict[str, Any] = {"fault": self.fault, "initial_position": float(self.initial_position),
                               "repeat": self.repeat, "dropped": dropped[0] if len(dropped) == 1 else dropped}
        if self.motion is not None:
            jerk = any(m.law == "jerk" for m in self.motion)  # S-curve runs: the knots of their own law
            knots = [(as_scurve(m) if jerk else m).knots() for m in self.motion]
            out["scurve" if jerk else "trajectory"] = knots[0] if len(knots) == 1 else knots
        return out


def vehicle_positions(problem: Problem, schedule: Schedule, run: Run, times: np.ndarray,
                      team_start: str = DEFAULT_TEAM_START) -> list[np.ndarray]:
    """Each vehicle's arc positions (K,) at ``times`` in the run; a team's vehicles start where
    ``team_start`` puts them (:func:`sensorsched.team.start_positions`)."""
    out = []
    starts = start_positions(problem, schedule, run.initial_position, team_start)
    for v, plan in enumerate(schedule.plans()):
        L = problem.vehicles[v].length
        start = float(starts[v][0])
        if run.motion is None:
            out.append(plan.flown.positions(np.array([start]), times)[0])
        else:
            out.append(run_positions(run.motion[v], start, L, times))
    return out


def run_observations(problem: Problem, schedule: Schedule, run: Run, times: np.ndarray,
                     team_start: str = DEFAULT_TEAM_START) -> tuple[np.ndarray, ...]:
    """(K, N) observations of the run at the sample instants ``times`` (bool for one vehicle, counts for a
    team) and each vehicle's (K, N) sightings before losses; each sample is decided by the tie rule (the
    position at t_k + :func:`sensorsched.intervals.tie_shift`)."""
    seen = []
    at = times + tie_shift(problem.rate)
    for v, theta in enumerate(vehicle_positions(problem, schedule, run, at, team_start)):
        seen.append(observation_mask(problem.intervals_of(v), problem.vehicles[v].length, theta))
    if len(seen) == 1:
        return seen[0] & ~run.lost[0][:, None], np.stack(seen)
    obs = sum((s & ~run.lost[v][:, None]).astype(np.int64) for v, s in enumerate(seen))
    return obs, np.stack(seen)


def simulate_runs(problem: Problem, schedule: Schedule, P0: np.ndarray, runs: Sequence[Run], *, duration: float,
                  window: float, objectives: Sequence[Objective], series: bool = False,
                  team_start: str = DEFAULT_TEAM_START) -> tuple[SimulationResult, list[np.ndarray]]:
    """The time-domain values of each run (a batch over ``runs``) and each run's sightings (V, K, N); a
    team's vehicles start where ``team_start`` puts them (:func:`sensorsched.team.start_positions`)."""
    times = sample_instants(duration, problem.rate)
    k0 = window_start(duration, window, problem.rate)
    obs, seen = zip(*(run_observations(problem, schedule, r, times, team_start) for r in runs), strict=True)
    kind = _kind(problem, P0)
    W, V, P, A = _inputs(problem, P0, kind, len(runs))
    res = run_kernel(W, V, P, np.stack(obs), problem.rate, k0, objectives, span=(duration - window, duration), A=A,
                     series=series)
    return res, list(seen)


def simulate_policy(problem: Problem, schedule: Schedule, *, initial_positions: Sequence[float] | np.ndarray,
                    duration: float, window: float, objectives: Sequence[Objective],
                    initial_covariance: np.ndarray | None = None, series: bool = False
                    ) -> tuple[SimulationResult, list[Run]]:
    """:func:`~sensorsched.evaluate.simulate` for a closed-loop schedule, fault-free: the batch over the
    initial positions and each run (its realised trajectory)."""
    P0 = problem.V if initial_covariance is None else np.asarray(initial_covariance, dtype=float)
    theta0 = np.atleast_1d(np.asarray(initial_positions, dtype=float))
    runs = realise_runs(problem, schedule, P0, None, [(float(t), None, None) for t in theta0], duration)
    res = simulate_runs(problem, schedule, P0, runs, duration=duration, window=window, objectives=objectives,
                        series=series)[0]
    return res, runs


def realise_runs(problem: Problem, schedule: Schedule, P0: np.ndarray, fault: FaultModel | None,
                 draws: Sequence[tuple[float, int | None, np.random.Generator | None]], duration: float,
                 team_start: str = DEFAULT_TEAM_START) -> list[Run]:
    """One run per (initial position, repeat, generator) under ``fault`` (None: fault-free, only for a
    policy); a policy is flown in closed loop, a fixed schedule flies its plan, warped by any speed error
    (a team's vehicles from where ``team_start`` puts them: :func:`sensorsched.team.start_positions`)."""
    times = sample_instants(duration, problem.rate)
    K = times.size
    n_veh = len(schedule.plans())
    reals = []
    for _theta0, _r, rng in draws:
        if fault is None:
            reals.append(Realisation.none(n_veh, K))
        else:
            assert rng is not None
            real = fault.realise(times, n_veh, rng)
            if real.lost.shape != (n_veh, K) or (real.factor is not None and real.factor.shape != (n_veh, K)):
                raise ValueError(f"fault {fault.name!r} returned a realisation of the wrong shape")
            if real.factor is not None and not (np.all(np.isfinite(real.factor)) and np.all(real.factor > 0)):
                raise ValueError(f"fault {fault.name!r} returned a speed factor that is not positive and finite")
            reals.append(real)
    label = "" if fault is None else fault.display
    if schedule.policy is not None:
        theta0 = np.array([d[0] for d in draws], dtype=float)
        lost = np.stack([r.lost[0] for r in reals])
        factor = None if all(r.factor is None for r in reals) else np.stack(
            [r.factor[0] if r.factor is not None else np.ones(K) for r in reals])
        motions = fly_policy(problem, schedule, theta0, P0, lost, factor, K)
        return [Run(d[0], r.lost, (m,), label, d[1]) for d, r, m in zip(draws, reals, motions, strict=True)]
    runs = []
    for (start, repeat, _), real in zip(draws, reals, strict=True):
        motion = None
        if real.factor is not None:
            starts = start_positions(problem, schedule, start, team_start)
            motion = tuple(warp(plan.flown, float(starts[v][0]), real.factor[v], problem.rate)
                           for v, plan in enumerate(schedule.plans()))
        runs.append(Run(start, real.lost, motion, label, repeat))
    return runs


def fly_policy(problem: Problem, schedule: Schedule, theta0: np.ndarray, P0: np.ndarray, lost: np.ndarray,
               factor: np.ndarray | None, samples: int) -> list[Trajectory]:
    """Fly ``schedule.policy`` over B runs from arc positions ``theta0`` (B,) for ``samples`` sampling
    periods; ``lost`` (B, K) the lost instants, ``factor`` (B, K) the speed factors or None. Returns each
    run's realised run trajectory."""
    policy = schedule.policy
    if policy is None:
        raise ValueError("the schedule has no policy")
    if len(schedule.plans()) > 1:
        raise ValueError("a closed-loop policy flies one vehicle")
    B, K, dt = theta0.size, samples, 1.0 / problem.rate
    shift = tie_shift(problem.rate)
    veh = problem.vehicle
    L, v_min, v_max, a_max = veh.length, veh.v_min, veh.v_max, veh.a_max
    full, drift = _kind(problem, P0)
    W, V, P, A = _inputs(problem, P0, (full, drift), B)
    flow = None if A is None else _Flow(W, A, full)
    if full:
        cov = np.array(P, dtype=float)
        step = W * dt
    else:
        var = np.array(P, dtype=float)  # (B, N) here: the controller sees runs along axis 0
        step = W * dt
    controller = policy.controller(problem, B)
    theta = np.array(theta0, dtype=float)
    x = np.zeros(B)
    v = np.asarray(as_trajectory(schedule.flown).speed_at(theta), dtype=float)
    f = np.ones((B, K)) if factor is None else factor
    xs = np.empty((K + 1, B))
    v0s = np.empty((K, B))
    v1s = np.empty((K, B))
    for k in range(K):
        if k:
            if flow is not None:
                if full:
                    cov = flow.advance(cov, dt)
                else:
                    var = flow.advance(var.T, dt).T
            elif full:
                cov = cov + step
            else:
                var = var + step
        # the tie rule: the position a tie_shift later, at the speed the period starts with (without an
        # acceleration limit the commanded speed may jump at t_k; the recorded run decides the rows)
        ahead = np.mod(theta + f[:, k] * v * shift, L)
        obs = observation_mask(problem.intervals, L, ahead) & ~lost[:, k, None]
        if full:
            update_matrix(cov, V, obs)
            state = cov
        else:
            var = update_diagonal(var, V, obs)
            state = var
        u = np.asarray(controller.speed(k, theta.copy(), state.copy(), v.copy()), dtype=float)
        if u.shape != (B,) or not np.all(np.isfinite(u)):
            raise ValueError("the policy's controller returned speeds that are not B finite numbers")
        u = np.clip(u, v_min, v_max)
        if a_max is not None:
            u = np.clip(u, np.maximum(v - a_max * dt, v_min), np.minimum(v + a_max * dt, v_max))
            start_v = v
        else:
            start_v = u
        xs[k] = x
        v0s[k], v1s[k] = f[:, k] * start_v, f[:, k] * u
        x = x + 0.5 * (v0s[k] + v1s[k]) * dt
        theta = np.mod(theta0 + x, L)
        v = u
    xs[K] = x
    return [_knots(xs[:, b], v0s[:, b], v1s[:, b]) for b in range(B)]


def _knots(x: np.ndarray, v0: np.ndarray, v1: np.ndarray) -> Trajectory:
    """A run trajectory from each period's start distance and start and end speeds (constant acceleration),
    without the knots that only continue a constant speed."""
    K = v0.size
    th = np.empty(2 * K)
    vv = np.empty(2 * K)
    th[0::2], th[1::2] = x[:-1], x[1:]
    vv[0::2], vv[1::2] = v0, v1
    keep = np.ones(th.size, dtype=bool)
    keep[1:] = (np.diff(th) != 0) | (np.diff(vv) != 0)  # repeated knots
    th, vv = th[keep], vv[keep]
    # an interior knot with the same speed on both sides of constant-speed pieces adds nothing
    mid = np.ones(th.size, dtype=bool)
    mid[1:-1] = ~((vv[1:-1] == vv[:-2]) & (vv[1:-1] == vv[2:]))
    th, vv = th[mid], vv[mid]
    th = np.maximum.accumulate(th)
    return Trajectory(th - th[0], vv, float(th[-1]))
