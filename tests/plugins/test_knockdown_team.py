"""Team knockdown is never worse than the baselines it can build (constant speed and its single-vehicle plan
flown by the team), on the objective it plans for as the exact evaluator measures it; a kept baseline says
so, flies whole laps and is bounded by its exact worst case; a single vehicle's plan is the paper's,
untouched."""

from __future__ import annotations

import numpy as np
import pytest
from _teams import as_run, one_path, two_paths

from sensorsched.evaluate import steady_state
from sensorsched_constant import Constant
from sensorsched_knockdown import Knockdown

J = 60




def _exact(problem, schedule, obj):
    return float(steady_state(problem, schedule, [obj]).values[0])


def _forgetful(seed, limits, low, high):
    p = one_path(seed, limits)
    return p.replace(A=-1.0 / np.random.default_rng(seed).uniform(low, high, p.N))


@pytest.mark.parametrize("objective", ["spectral-radius", "trace", "log-det"])
@pytest.mark.parametrize("case", range(4))
def test_team_knockdown_is_never_worse_than_constant_or_its_single_vehicle_plan(registry, objective, case):
    obj = registry.get("objective", objective)()
    p = [one_path(0, (None, None)), _forgetful(1, (2.0,) * 3, 1.0, 10.0), two_paths(2, (None, 1.0)),
         _forgetful(0, (None,) * 4, 1.0, 10.0)][case]
    s = Knockdown(segments=J).plan(p, obj)
    value = _exact(p, s, obj)
    for other in (as_run(p, lambda q: Constant(segments=J).plan(q, obj)),
                  as_run(p, lambda q: Knockdown(segments=J).plan(q, obj))):
        assert value <= _exact(p, other, obj) * (1 + 1e-9) + 1e-12
    d = s.diagnostics
    assert set(d["candidates"]) >= {"constant"} and d["chosen"] in d["candidates"]
    if "kept" in d:
        assert d["kept"] == d["chosen"] != ("team-knockdown" if p.identical_vehicles else "knockdown")
        every = float(steady_state(p, s, [obj], patterns="all").values[0])
        assert value <= every * (1 + 1e-12) and s.bounds[obj.name] == pytest.approx(every, rel=1e-12)


def test_a_kept_constant_speed_is_said_flies_whole_laps_and_is_bounded_by_what_is_flown(registry):
    """Points that forget within a second are worth no dwell: the greedy's plan is constant speed with the
    lap padded to whole pass periods, and constant speed itself is lower."""
    obj = registry.get("objective", "trace")()
    p = _forgetful(1, (2.0,) * 3, 0.2, 1.0)
    s = Knockdown(segments=J).plan(p, obj)
    d = s.diagnostics
    assert d["kept"] == "constant" and d["chosen"] == "constant"
    assert d["candidates"]["constant"] < d["candidates"]["team-knockdown"]
    res = steady_state(p, s, [obj])
    assert not res.padded  # whole laps: what is flown is what the exact evaluator evaluated
    assert float(res.values[0]) == pytest.approx(s.bounds[obj.name], rel=1e-12)
    assert float(res.values[0]) < d["candidates"]["team-knockdown"]
    for plan in s.plans():
        x = plan.flown.cycle_time * p.rate
        assert abs(x - round(x)) <= 1e-12 * x


def test_knockdowns_own_team_plan_keeps_its_bound_and_reports_its_padding(registry):
    obj = registry.get("objective", "spectral-radius")()
    p = one_path(0, (None, None))
    s = Knockdown(segments=J).plan(p, obj)
    d = s.diagnostics
    assert d["chosen"] == "team-knockdown" and "kept" not in d
    assert s.bounds[obj.name] == pytest.approx(_exact(p, s, obj), rel=1e-9)  # the tight Lemma 3 bound
    K = p.team_size
    # the lap is K whole pass periods over the time-optimal one, less than K sampling periods more
    assert 0 <= d["cycle_time"] - d["cycle_time_fastest"] < K / p.rate
    passes = d["cycle_time"] * p.rate / K
    assert abs(passes - round(passes)) < 1e-9


def test_a_single_vehicle_plan_is_not_compared(registry, tiny_problem):
    obj = registry.get("objective", "trace")()
    s = Knockdown(segments=J).plan(tiny_problem, obj)
    assert not {"candidates", "kept", "cycle_time_fastest"} & set(s.diagnostics)
