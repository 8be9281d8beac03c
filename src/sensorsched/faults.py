"""What a fault does to one run, and how a run's realised motion is written down.

A fault model (:class:`~sensorsched.interfaces.FaultModel`, plugins ``dropout``, ``outage``,
``speed-error``) draws a :class:`Realisation` for one run: which sample instants t_k = k / rate each
vehicle loses, and by what factor each vehicle's ground speed differs from the commanded one over each
sampling period [t_k, t_k+1). Everything the evaluators need follows from the realisation alone, and the
trial record keeps exactly what re-computes a row without the random generator: the lost instants and,
when the motion differs from the plan, the realised knots.

A realised run is a :class:`~sensorsched.trajectory.Trajectory` over the whole run rather than one
cycle: knots ``[distance, v]`` in unwrapped arc length from the run's start (0 at t = 0), v^2 linear in
distance between knots, ending beyond the last sample instant. Vehicle v is at
``(s_v + distance(t)) mod L_v``, s_v its start in the run (:func:`sensorsched.team.start_positions`: under the
default ``formation`` the lead at theta0 and the others at the plan's spacing in time; under ``arc-offset``
theta0 + start_v).

Every fault draw is seeded from the trial: :func:`fault_rng` spawns (trial, fault, initial position,
repeat) children of the spec's seed, so each fault realisation is the same for every schedule of a
trial (common random numbers: schedules are compared on the same lost frames and gusts).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .trajectory import Motion, Trajectory

__all__ = ["Realisation", "fault_rng", "warp", "as_trajectory", "stack_dropped", "run_positions", "run_trajectory",
           "lost_where_seen"]

#: the SeedSequence child of a trial that drives its faults (children 0 and 1 draw points and W)
FAULT_STREAM = 2


@dataclass(frozen=True, eq=False)
class Realisation:
    """One draw of a fault for one run.

    Attributes
    ----------
    lost : (V, K) bool
        Sample instants t_k each of the V vehicles loses (its sensor takes no observation then).
    factor : (V, K) float or None
        Ground speed over [t_k, t_k+1) divided by the commanded speed, > 0; None when the vehicles fly as
        commanded.
    """

    lost: np.ndarray
    factor: np.ndarray | None = None

    @classmethod
    def none(cls, vehicles: int, samples: int) -> Realisation:
        """Nothing goes wrong."""
        return cls(np.zeros((vehicles, samples), dtype=bool))

    def combined(self, other: Realisation) -> Realisation:
        """Both faults at once: an instant lost to either, speed factors multiplied."""
        if self.factor is None or other.factor is None:
            factor = self.factor if other.factor is None else other.factor
        else:
            factor = self.factor * other.factor
        return Realisation(self.lost | other.lost, factor)


def fault_rng(seed: int, trial: int, fault: int, position: int, repeat: int) -> np.random.Generator:
    """The generator of fault ``fault`` (its index in ``evaluation.faults``) for initial position index
    ``position`` and Monte-Carlo repeat ``repeat`` of ``trial``: a child of the spec's seed that no other
    draw of the experiment uses, and the same for every schedule of the trial."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(trial, FAULT_STREAM, fault, position,
                                                                          repeat)))


def as_trajectory(motion: Motion) -> Trajectory:
    """``motion`` as knots (a profile: constant speed per segment, a jump at each boundary)."""
    if isinstance(motion, Trajectory):
        return motion
    return Trajectory.from_profile(motion)  # type: ignore[arg-type]


def warp(motion: Motion, start: float, factor: np.ndarray, rate: float) -> Trajectory:
    """The realised run of a vehicle that flies ``motion`` (one cycle) from arc ``start`` (m) at ``factor``
    (K,) times the commanded speed over each sampling period [t_k, t_k+1), k = 0 .. K-1.

    The commanded clock runs at ``factor``: after t seconds the vehicle is where the plan puts it after
    tau(t) = sum of factor * dt seconds, at ``factor`` times the planned speed. Scaling the speed of a
    constant-acceleration stretch keeps v^2 linear in distance, so the realised run is exact as knots:
    the plan's own knots (speed scaled) and a speed jump at every instant the factor changes. Returns a
    run trajectory over K sampling periods (see the module docstring).
    """
    cmd = as_trajectory(motion)
    if cmd.law == "jerk":  # an S-curve: the same law with time scaled
        from .scurve import warp_scurve

        return warp_scurve(cmd, start, factor, rate)  # type: ignore[arg-type]
    f = np.asarray(factor, dtype=float)
    if f.ndim != 1 or not f.size or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ValueError("speed factors must be positive and finite")
    dt = 1.0 / rate
    # commanded time at each instant where the factor may change, and where the run ends
    tau = np.concatenate([[0.0], np.cumsum(f * dt)])
    T, L = cmd.cycle_time, cmd.length
    t_start = float(cmd.time_at(start))
    # the plan's knots, unwrapped over the cycles the run needs, in commanded time from the start
    cycles = int(np.floor((t_start + tau[-1]) / T)) + 1
    kt = np.concatenate([cmd.knot_times + c * T for c in range(cycles + 1)]) - t_start
    kx = np.concatenate([cmd.theta + c * L for c in range(cycles + 1)]) - start
    kv = np.tile(cmd.v, cycles + 1)
    inside = (kt > 0) & (kt < tau[-1])
    kt, kx, kv = kt[inside], kx[inside], kv[inside]
    # which sampling period each plan knot falls in (its speed is scaled by that period's factor)
    period = np.clip(np.searchsorted(tau, kt, side="right") - 1, 0, f.size - 1)
    # the factor's change points: position and planned speed there
    x_tau = _commanded_distance(cmd, t_start, tau)
    v_tau = cmd.speed_at(np.mod(start + x_tau, L))
    # assemble (time order; at a factor change the speed before, then after)
    parts_t = [kt, tau[1:-1], tau[1:-1], [0.0], [tau[-1]]]
    parts_x = [kx, x_tau[1:-1], x_tau[1:-1], [0.0], [x_tau[-1]]]
    parts_v = [kv * f[period], v_tau[1:-1] * f[:-1], v_tau[1:-1] * f[1:], [v_tau[0] * f[0]], [v_tau[-1] * f[-1]]]
    order_key: list[np.ndarray] = [np.zeros(kt.size), np.full(f.size - 1, 0.25), np.full(f.size - 1, 0.75),
                                   np.zeros(1), np.ones(1)]
    t = np.concatenate(parts_t)
    x = np.concatenate(parts_x)
    v = np.concatenate(parts_v)
    key = np.concatenate(order_key)
    # within equal times keep the plan's knot order (stable) and put 'before' ahead of 'after'
    idx = np.lexsort((key, t))
    x, v = x[idx], v[idx]
    keep = np.ones(x.size, dtype=bool)  # drop knots that repeat their neighbour exactly
    keep[1:] = (np.diff(x) != 0) | (np.diff(v) != 0)
    x, v = np.maximum.accumulate(x[keep]), v[keep]
    x, v = _merge_constant(x, v)
    return Trajectory(x - x[0], v, float(x[-1]))


def _merge_constant(x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop interior knots inside a stretch of one constant speed (equal to 1e-12 relative on both
    sides, positive length on both sides): they carry nothing and would make a long run's record
    thousands of knots long."""
    if x.size < 3:
        return x, v
    tol = 1e-12 * np.abs(v[1:-1])
    mid = ((np.abs(v[1:-1] - v[:-2]) <= tol) & (np.abs(v[2:] - v[1:-1]) <= tol)
           & (x[1:-1] > x[:-2]) & (x[2:] > x[1:-1]))
    keep = np.concatenate([[True], ~mid, [True]])
    return x[keep], v[keep]


def _commanded_distance(cmd: Trajectory, t_start: float, tau: np.ndarray) -> np.ndarray:
    """Unwrapped distance (m) the plan covers in commanded time ``tau`` from the time ``t_start`` of its start."""
    T, L = cmd.cycle_time, cmd.length
    t = t_start + tau
    laps = np.floor(t / T)
    theta = cmd.theta_at(t - laps * T)
    start = cmd.theta_at(np.array([t_start]))[0]
    return theta + laps * L - start


def run_trajectory(motion: Motion, start: float, samples: int, rate: float) -> Trajectory:
    """The run of a vehicle flying ``motion`` as commanded, for ``samples`` sampling periods, as a run
    trajectory (the form :func:`warp` returns, factor 1)."""
    return warp(motion, start, np.ones(samples), rate)


def run_positions(run: Trajectory, start: float, length: float, times: np.ndarray) -> np.ndarray:
    """Arc positions (m, in [0, L)) at ``times`` (s, within the run) of the vehicle whose realised
    ``run`` began at arc ``start`` of a path of ``length`` m; shape of ``times``."""
    d = run.theta_at(np.minimum(np.asarray(times, dtype=float), run.cycle_time * (1 - 1e-15)))
    return np.mod(start + d, length)


def lost_where_seen(lost: np.ndarray, seen: np.ndarray) -> list[int]:
    """The lost instants k (sorted) at which the vehicle saw some point: the ones that change anything
    (the record stores these). ``lost`` (K,) bool, ``seen`` (K, N) bool or counts."""
    return np.flatnonzero(lost & np.asarray(seen).any(axis=-1)).tolist()


def stack_dropped(dropped: Sequence[Sequence[int]], samples: int) -> np.ndarray:
    """(V, K) bool mask of lost instants from one list of instants per vehicle."""
    out = np.zeros((len(dropped), samples), dtype=bool)
    for v, ks in enumerate(dropped):
        out[v, np.asarray(ks, dtype=np.int64)] = True
    return out
