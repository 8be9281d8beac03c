"""The coordinated search's evaluator and flights: team_worst_case gives the exact evaluator's numbers
(steady_state, an independent computation from the flown motions) on random teams, and every slowed lap
is exactly its whole number of sampling periods, only slower than the fastest, within the limits."""

from __future__ import annotations

import numpy as np
import pytest
from _teams import one_path, two_paths

from sensorsched.evaluate import steady_state
from sensorsched.schedule import Schedule, VehiclePlan
from sensorsched_coordinated.flights import Fleet
from sensorsched_coordinated.worst_case import team_worst_case


def _random_team(seed: int):
    kind = seed % 4
    if kind == 0:
        p = one_path(seed, (None, None))
    elif kind == 1:
        p = one_path(seed, (1.0, None, 2.0))
    elif kind == 2:
        p = two_paths(seed, (None, 1.0))
    else:
        p = two_paths(seed).replace(A=-1 / np.random.default_rng(seed).uniform(10, 200, 6))
    if seed % 3 == 0:  # a noiseless point
        W = np.array(p.W)
        W[0] = 0.0
        p = p.replace(W=W)
    return p


def _flights(p, seed: int):
    r = np.random.default_rng(1000 + seed)
    fleet = Fleet(p, 60, "auto", "highs")
    dwell, laps = [], []
    for v in range(p.team_size):
        hi = np.minimum(fleet.caps[v], fleet.floors[v] + 4)
        d = tuple(int(r.integers(f, c + 1)) for f, c in zip(fleet.floors[v], hi, strict=True))
        dwell.append(d)
        laps.append(fleet.fastest(v, d))
    if p.identical_vehicles or p.team_size == 3:
        laps = [max(laps) + int(r.integers(0, 3))] * len(laps)
    flights = [fleet.flight(v, d, n) for v, (d, n) in enumerate(zip(dwell, laps, strict=True))]
    assert all(f is not None for f in flights)
    taus = [0.0] + [float(r.uniform(0, f.motion.cycle_time)) for f in flights[1:]]
    plans = [VehiclePlan(f.profile, float(f.motion.theta_at(t)), f.trajectory) for f, t in zip(flights, taus,
                                                                                                 strict=True)]
    return fleet, flights, Schedule.team(plans), dwell


@pytest.mark.parametrize("seed", range(8))
def test_team_worst_case_is_the_exact_evaluators(registry, seed):
    objs = [registry.get("objective", n)() for n in ("spectral-radius", "trace", "log-det")]
    p = _random_team(seed)
    _, flights, s, _ = _flights(p, seed)
    ref = steady_state(p, s, objs)
    starts = [float(f.motion.time_at(pl.start)) for f, pl in zip(flights, s.plans(), strict=True)]
    got = team_worst_case(p, [f.passes for f in flights], starts, objs)
    assert got.samples == ref.samples
    np.testing.assert_allclose(got.values, ref.values, rtol=1e-12, atol=0)
    np.testing.assert_allclose(got.point_peaks, ref.point_peaks, rtol=1e-12, atol=0)


@pytest.mark.parametrize("seed", range(8))
def test_slowed_laps_are_exactly_whole_and_only_slower(seed):
    p = _random_team(seed)
    fleet, flights, _, dwell = _flights(p, seed)
    for v, f in enumerate(flights):
        n = f.samples
        # the lap is n sampling periods to rounding, not merely within ceil_samples' 1e-9
        assert abs(f.motion.cycle_time * p.rate - n) <= 1e-12 * n
        vehicle = p.vehicles[v]
        if f.trajectory is not None:
            assert f.trajectory.within(vehicle.v_min, vehicle.v_max, vehicle.a_max) is None
        # every sensing interval takes at least as long as in the fastest flight of the same plan, which
        # holds the planned dwell: no dwell is shortened by the slowing
        _, fastest = fleet.planned(v, dwell[v])
        T = f.motion.cycle_time
        inside = np.mod(f.passes.leave - f.passes.enter, T)
        ref = np.mod(fastest.time_at(_ends(p, v)) - fastest.time_at(_starts(p, v)), fastest.cycle_time)
        assert np.all(inside >= ref * (1 - 1e-12))


def _starts(p, v):
    return np.array([iv.start for ivs in p.intervals_of(v) for iv in ivs])


def _ends(p, v):
    return np.array([iv.end for ivs in p.intervals_of(v) for iv in ivs])



def test_two_vehicles_at_one_sample_every_pattern_counts(registry):
    """Two vehicles 0.3 s apart observe points at the same samples. The exact evaluator's default leaves out
    a pattern that a neighbouring one dominates; it compared their observations as sets, so a pattern with
    one observation of a point at a sample looked as if it held every observation of one with two (both
    vehicles') there, was left out though it may be the worse, and the default's worst case on the trace
    and log-det came out lower than over every pattern (now compared as multisets). team_worst_case, which
    solves every phase, gives the worst over every pattern, and so does the default now."""
    objs = [registry.get("objective", n)() for n in ("trace", "log-det")]
    p = one_path(32, (None, None))
    fleet = Fleet(p, 60, "auto", "highs")
    r = np.random.default_rng(32)
    d = tuple(int(r.integers(f, min(c, f + 3) + 1)) for f, c in zip(fleet.floors[0], fleet.caps[0], strict=True))
    f = fleet.flight(0, d, fleet.fastest(0, d))
    plans = [VehiclePlan(f.profile, 0.0, f.trajectory), VehiclePlan(f.profile, float(f.motion.theta_at(0.3)),
                                                                     f.trajectory)]
    s = Schedule.team(plans)
    every = steady_state(p, s, objs, patterns="all")
    got = team_worst_case(p, [f.passes, f.passes], [float(f.motion.time_at(pl.start)) for pl in plans], objs)
    np.testing.assert_allclose(got.values, np.max(every.phase_values, axis=0), rtol=1e-12)
    np.testing.assert_allclose(steady_state(p, s, objs).values, got.values, rtol=1e-12)
