"""The observation patterns of a cycle over the sampling phases, and padding to whole sampling periods.

When the cycle time T is K sampling periods (K = T * rate whole), the sample positions repeat every
cycle: for a sampling phase phi (the time of the first sample after the vehicle passes theta = 0, in
[0, 1 / rate)) the observation pattern O_0, ..., O_{K-1} is the same in every cycle.

Patterns. A sample at time t observes point i iff t lies in [t(start), t(end)) of one of its intervals,
so the pattern changes only when phi crosses one of the phase events t(boundary) mod dt. Between
consecutive events it is constant, so the midpoints between consecutive (merged) events represent every
pattern. Events closer than 1e-9 dt are merged: patterns that exist only on narrower phase sets are
artefacts of rounding (for example a dwell of d / rate minus a few ulps). Patterns are kept sparse, as
the list of (sample, point) observations, never as a (P, K, N) array; the same phase pattern at several
phases is one distinct pattern.

Padding. A schedule whose T * rate is not whole is first padded to ceil(T * rate) / rate on segments
outside every region (:func:`pad_profile`); that leaves every dwell unchanged and, since Lemma 3's bound
depends on T only through ceil(T * rate), also the knockdown bound.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...errors import EvaluationError
from ...intervals import TIE_TOL, observation_mask, pieces
from ...problem import Problem
from ...profile import VelocityProfile, ceil_samples, is_whole, pad_to_whole
from ...schedule import Schedule, VehiclePlan
from ...team import MAX_TEAM_SAMPLES, team_samples
from ...trajectory import Motion, Trajectory, free_stretches, pad_trajectory

__all__ = ["pad_profile", "phase_patterns"]

#: Events closer than this fraction of a sampling period are merged: the tie rule of the time domain
#: (:data:`sensorsched.intervals.TIE_TOL`).
_EVENT_TOL = TIE_TOL


def pad_profile(problem: Problem, profile: Motion) -> tuple[Motion, bool]:
    """``profile`` padded to a whole number of sampling periods, outside every region.

    A planned profile is padded on its segments outside every region. When those segments cannot
    absorb the extra time within v_min (or there are none: every segment touches a region), they are
    slowed to v_min and the rest is spread uniformly over the other segments. That lengthens some
    dwells, so every dwell time the schedule guarantees still holds. A flown trajectory is capped in
    speed on the stretches outside every region, braking and accelerating within the vehicle's
    ``a_max`` (:func:`sensorsched.trajectory.pad_trajectory`).

    Raises
    ------
    EvaluationError
        When the whole path at v_min cannot absorb the extra time.
    """
    if is_whole(profile.cycle_time, problem.rate):
        return profile, False
    if isinstance(profile, Trajectory):
        a, b, _ = pieces(problem.intervals, problem.length)
        free = free_stretches([list(zip(a.tolist(), b.tolist(), strict=True))], problem.length)
        try:
            return pad_trajectory(profile, problem.rate, free, problem.v_min, problem.a_max)
        except ValueError as e:
            raise EvaluationError(f"exact evaluator: {e}") from None
    if not isinstance(profile, VelocityProfile):
        raise EvaluationError(f"exact evaluator: cannot pad a {type(profile).__name__}")
    ov = problem.segment_overlaps(profile.segments)
    free = np.bincount(ov.indices[ov.data > 0], minlength=profile.segments) == 0
    a_max = 1.0 / problem.v_min
    target = float(ceil_samples(profile.cycle_time, problem.rate)) / problem.rate
    room = float(np.sum(np.maximum(a_max - profile.alpha[free], 0.0))) * profile.segment_length
    try:
        if room >= (target - profile.cycle_time) * (1 + 1e-9):
            return pad_to_whole(profile, problem.rate, free, a_max)
        alpha = np.array(profile.alpha)
        alpha[free] = np.maximum(alpha[free], a_max)
        slowed = VelocityProfile(alpha, profile.length)
        if is_whole(slowed.cycle_time, problem.rate):
            return slowed, True
        out, _ = pad_to_whole(slowed, problem.rate, ~free, a_max)
        return out, True
    except ValueError as e:
        raise EvaluationError(f"exact evaluator: {e}") from None


def _samples(problem: Problem, profile: Motion) -> int:
    """K, the sampling periods of a cycle that must be a whole number of them."""
    if not is_whole(profile.cycle_time, problem.rate):
        raise EvaluationError(f"exact evaluator: a cycle of {profile.cycle_time:.12g} s is not a whole "
                              f"number of sampling periods at {problem.rate:g} Hz (pad it first)")
    return int(ceil_samples(profile.cycle_time, problem.rate))


def _phase_points(problem: Problem, profile: Motion, team: Sequence[VehiclePlan] | None = None) -> np.ndarray:
    """One phase (s, in [0, dt)) in every gap between consecutive merged phase events, in cyclic order.

    A team's events are every vehicle's: the times it crosses a boundary of its own intervals, from its
    start, modulo dt."""
    dt = 1.0 / problem.rate
    if team is None:
        bounds = [b for ivs in problem.intervals for iv in ivs for b in (iv.start, iv.end)]
        if not bounds:
            return np.array([0.5 * dt])
        times = profile.time_at(np.array(bounds, dtype=float))
    else:
        parts = []
        for v, plan in enumerate(team):
            b = [x for ivs in problem.intervals_of(v) for iv in ivs for x in (iv.start, iv.end)]
            if b:
                parts.append(plan.flown.time_at(np.array(b, dtype=float)) - plan.flown.time_at(plan.start))
        if not parts:
            return np.array([0.5 * dt])
        times = np.concatenate(parts)
    ev = np.sort(np.mod(times, dt))
    keep = np.concatenate([[True], np.diff(ev) > _EVENT_TOL * dt])
    ev = ev[keep]
    if ev.size > 1 and ev[0] + dt - ev[-1] <= _EVENT_TOL * dt:
        ev = ev[:-1]
    nxt = np.concatenate([ev[1:], [ev[0] + dt]])
    return np.mod(0.5 * (ev + nxt), dt)


@dataclass(frozen=True, eq=False)
class _Patterns:
    """Observations of every phase, sparse: phase p observes point ``pt[j]`` at sample ``k[j]`` for
    j in ptr[p]:ptr[p+1], sorted by (sample, point)."""

    phases: np.ndarray
    ptr: np.ndarray
    k: np.ndarray
    pt: np.ndarray
    K: int
    N: int

    def of(self, p: int) -> tuple[np.ndarray, np.ndarray]:
        a, b = self.ptr[p], self.ptr[p + 1]
        return self.k[a:b], self.pt[a:b]

    def codes(self, p: int) -> np.ndarray:
        k, pt = self.of(p)
        return k.astype(np.int64) * self.N + pt


def _pattern_set(problem: Problem, profile: Motion) -> _Patterns:
    """The observations at every representative phase (same membership test as ``observation_mask``)."""
    K = _samples(problem, profile)
    N = problem.N
    dt = 1.0 / problem.rate
    phases = _phase_points(problem, profile)
    a_s, b_s, w_s = pieces(problem.intervals, problem.length, sort=True)
    disjoint = a_s.size == 0 or bool(np.all(a_s[1:] >= b_s[:-1]))
    ks, pts, counts = [], [], np.zeros(phases.size, dtype=np.int64)
    chunk = max(1, int(2_000_000 // max(K * (1 if disjoint else N), 1)))
    steps = np.arange(K) * dt
    for c0 in range(0, phases.size, chunk):
        ph = phases[c0 : c0 + chunk]
        theta = profile.theta_at(ph[:, None] + steps[None, :])
        if a_s.size == 0:
            continue
        if disjoint:
            j = np.searchsorted(a_s, theta, side="right") - 1
            jj = np.maximum(j, 0)
            hit = (j >= 0) & (theta < b_s[jj])
            r, k = np.nonzero(hit)
            pt = w_s[jj[r, k]]
        else:
            mask = observation_mask(problem.intervals, problem.length, theta)
            r, k, pt = np.nonzero(mask)
        ks.append(k)
        pts.append(pt)
        counts[c0 : c0 + ph.size] = np.bincount(r, minlength=ph.size)
    ptr = np.concatenate([[0], np.cumsum(counts)])
    k_all = np.concatenate(ks).astype(np.int64) if ks else np.zeros(0, dtype=np.int64)
    pt_all = np.concatenate(pts).astype(np.int64) if pts else np.zeros(0, dtype=np.int64)
    return _Patterns(phases, ptr, k_all, pt_all, K, N)


def _team_pattern_set(problem: Problem, team: Sequence[VehiclePlan], K: int) -> _Patterns:
    """The observations of a team at every representative phase over its common cycle of K samples: at
    phase phi vehicle v is at theta_v(t_v(start_v) + phi + k dt); a point seen by several vehicles at
    one sample is listed once per vehicle.

    In closed form, from the times the vehicles pass their interval boundaries: vehicle v is inside a
    piece [a, b) of point i during the windows [t_v(a), t_v(b)) + m T_v (relative to its start, every lap
    m of its cycle T_v), so at phase phi it observes i at the samples k with phi + k dt in a window, the
    whole numbers in [(t_v(a) - phi) / dt, (t_v(b) - phi) / dt). No sample is within half the tie rule
    of a window's end (the phases lie between the merged events), so this is the membership test of
    ``observation_mask`` at every sample, decided without computing a position. Cost: the windows of
    every vehicle at every phase plus the observations themselves, O(P (W + O)) for P phases, W windows
    and O observations a phase, with no Python loop over phases or samples.
    """
    N = problem.N
    dt = 1.0 / problem.rate
    phases = _phase_points(problem, team[0].flown, team)
    P = phases.size
    span = K * dt
    lo_w, hi_w, who_w, veh_w = [], [], [], []
    for v, plan in enumerate(team):
        a, b, who = pieces(problem.intervals_of(v), problem.vehicles[v].length)
        live = b > a
        a, b, who = a[live], b[live], who[live]
        if not a.size:
            continue
        f = plan.flown
        T = float(f.cycle_time)
        ta = f.time_at(a)
        tb = np.where(b >= f.length, T, f.time_at(b))
        t0 = float(f.time_at(plan.start))
        s0 = np.mod(ta - t0, T)
        laps = np.arange(-1, int(np.ceil(span / T)) + 1)  # lap -1: a window that began before the start
        lo = (s0[None, :] + laps[:, None] * T).ravel()
        hi = lo + np.tile(tb - ta, laps.size)
        keep = (hi > 0) & (lo < span)
        lo_w.append(lo[keep])
        hi_w.append(hi[keep])
        who_w.append(np.tile(who, laps.size)[keep])
        veh_w.append(np.full(int(keep.sum()), v, dtype=np.int64))
    if not lo_w:
        z = np.zeros(0, dtype=np.int64)
        return _Patterns(phases, np.zeros(P + 1, dtype=np.int64), z, z, K, N)
    lo_a, hi_a = np.concatenate(lo_w), np.concatenate(hi_w)
    who_a, veh_a = np.concatenate(who_w), np.concatenate(veh_w)
    W = lo_a.size
    ph_parts, k_parts, pt_parts = [], [], []
    first = np.ceil((hi_a - phases[0]) / dt) - np.ceil((lo_a - phases[0]) / dt)
    per_phase = float(np.clip(first, 0, K).sum()) + 1.0  # observations at one phase, about
    chunk = max(1, int(min(2_000_000 // W, 4_000_000 // per_phase)))
    for c0 in range(0, P, chunk):
        ph = phases[c0 : c0 + chunk]
        k_lo = np.clip(np.ceil((lo_a[None, :] - ph[:, None]) / dt), 0, K).astype(np.int64)
        k_hi = np.clip(np.ceil((hi_a[None, :] - ph[:, None]) / dt), 0, K).astype(np.int64)
        n = np.maximum(k_hi - k_lo, 0).ravel()
        if not n.any():
            continue
        cell = np.repeat(np.arange(n.size), n)
        k = k_lo.ravel()[cell] + (np.arange(cell.size) - np.repeat(np.cumsum(n) - n, n))
        w = cell % W
        # sorted by (phase, sample, point, vehicle); one entry per vehicle, as a vehicle's pieces of one
        # point may meet (a wrapping interval's two pieces at the path's start)
        code = ((((cell // W) * K + k) * N + who_a[w]) * len(team) + veh_a[w]).astype(np.int64)
        code.sort()
        code = code[np.concatenate([[True], code[1:] != code[:-1]])]
        rest, _ = np.divmod(code, len(team))
        rest, pt = np.divmod(rest, N)
        p_loc, k = np.divmod(rest, K)
        ph_parts.append(p_loc + c0)
        k_parts.append(k)
        pt_parts.append(pt)
    if ph_parts:
        p_all = np.concatenate(ph_parts)
        k_arr, p_arr = np.concatenate(k_parts), np.concatenate(pt_parts)
    else:
        p_all = k_arr = p_arr = np.zeros(0, dtype=np.int64)
    ptr = np.concatenate([[0], np.cumsum(np.bincount(p_all, minlength=P))]).astype(np.int64)
    return _Patterns(phases, ptr, k_arr, p_arr, K, N)


def pad_team(problem: Problem, schedule: Schedule) -> tuple[list[VehiclePlan], int, bool]:
    """Every vehicle's motion padded to a whole number of sampling periods on its own free stretches, and
    the team's common cycle K (samples); refuses a team whose cycles have no common multiple below
    :data:`sensorsched.team.MAX_TEAM_SAMPLES`."""
    plans, padded = [], False
    for v, plan in enumerate(schedule.plans()):
        flown, did = pad_profile(problem.view(v), plan.flown)
        padded |= did
        if isinstance(flown, Trajectory):
            plans.append(VehiclePlan(plan.profile, plan.start, flown))
        else:
            plans.append(VehiclePlan(flown, plan.start, None))  # type: ignore[arg-type]
    cycles = [p.flown.cycle_time for p in plans]
    try:
        K = team_samples(cycles, problem.rate)
    except ValueError as e:
        raise EvaluationError(f"exact evaluator: {e}") from None
    if K is None:
        ks = [int(ceil_samples(c, problem.rate)) for c in cycles]
        raise EvaluationError(f"exact evaluator: the team is not periodic: its cycles of {ks} sampling periods "
                              f"have no common multiple below {MAX_TEAM_SAMPLES}")
    return plans, K, padded


def phase_patterns(problem: Problem, profile: Motion) -> tuple[np.ndarray, np.ndarray]:
    """Every distinct observation pattern of a cycle, with a representative phase (dense; small cases).

    ``profile.cycle_time * rate`` must be whole (K samples a cycle).

    Returns
    -------
    phases : (P,) s, in [0, 1 / rate)
    observed : (P, K, N) bool, point i observed at sample k = 0 .. K-1 (at time phase + k / rate)
    """
    pat = _pattern_set(problem, profile)
    ids, first = _distinct([pat.codes(p) for p in range(pat.phases.size)])
    out = np.zeros((len(first), pat.K, pat.N), dtype=bool)
    for q, p in enumerate(first):
        k, pt = pat.of(p)
        out[q, k, pt] = True
    return pat.phases[first], out


def _distinct(codes: list[np.ndarray]) -> tuple[np.ndarray, list[int]]:
    """Id of each entry's distinct value (in order of first occurrence) and the first occurrences."""
    seen: dict[bytes, int] = {}
    ids = np.empty(len(codes), dtype=np.int64)
    first: list[int] = []
    for p, c in enumerate(codes):
        key = c.tobytes()
        q = seen.get(key)
        if q is None:
            q = seen[key] = len(first)
            first.append(p)
        ids[p] = q
    return ids, first
