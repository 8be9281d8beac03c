"""The proportional scheduler: the sensorsched contract, its requirements met, and its refusals."""

import numpy as np
import pytest
from sensorsched import ParameterError, PlanningError
from sensorsched.lp import region_times
from sensorsched.testing import check_scheduler, tiny_problem

from sensorsched_proportional import Proportional, required_times


def test_contract():
    check_scheduler(Proportional(segments=100, budget=12.0))


def test_every_region_gets_its_share_and_no_more_time_than_needed():
    problem = tiny_problem()
    s = Proportional(segments=200, budget=30.0).plan(problem, objective=None)
    need = required_times(problem, 30.0, 1)
    got = region_times(problem.segment_overlaps(200), s.alpha)
    assert np.all(got >= need)
    W = problem.W_diag
    share = 30.0 * W / W.sum()
    dwelling = need > problem.region_lengths / problem.v_max + 1e-9  # points that ask for more than a pass at v_max
    assert np.allclose(need[dwelling], np.maximum(share, 1 / problem.rate)[dwelling])
    # the fastest such profile: the extra time over a v_max lap is exactly the extra dwell
    extra = s.cycle_time - problem.length / problem.v_max
    assert extra == pytest.approx(np.sum(need - problem.region_lengths / problem.v_max), rel=1e-6)


def test_a_larger_share_means_a_longer_stay():
    problem = tiny_problem(W=(0.9, 0.2, 0.5, 0.05))
    s = Proportional(segments=200, budget=40.0).plan(problem, objective=None)
    got = region_times(problem.segment_overlaps(200), s.alpha)
    assert list(np.argsort(got)) == list(np.argsort(problem.W_diag))


def test_refusals():
    with pytest.raises(PlanningError):  # a region of 30 m cannot hold 1000 s even at v_min = 0.1 m/s
        Proportional(budget=4000.0).plan(tiny_problem(), objective=None)
    with pytest.raises(ParameterError) as e:
        Proportional(budget=-1.0)
    assert e.value.field == "budget"
