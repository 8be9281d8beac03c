"""The proportional scheduler: the sensorsched contract, its requirements met, and its refusals."""

import numpy as np
import pytest
from sensorsched import ParameterError, PlanningError
from sensorsched.lp import region_times
from sensorsched.testing import check_scheduler, tiny_scenario

from sensorsched_proportional import Proportional, required_times


def test_contract():
    check_scheduler(Proportional(segments=100, budget=12.0))


def test_every_region_gets_its_share_and_no_more_time_than_needed():
    sc = tiny_scenario()
    s = Proportional(segments=200, budget=30.0).plan(sc, objective=None)
    need = required_times(sc, 30.0, 1)
    got = region_times(sc.segment_overlaps(200), s.alpha)
    assert np.all(got >= need)
    W = sc.W_diag
    share = 30.0 * W / W.sum()
    dwelling = need > sc.region_lengths / sc.v_max + 1e-9  # points that ask for more than a pass at v_max
    assert np.allclose(need[dwelling], np.maximum(share, 1 / sc.rate)[dwelling])
    # the fastest such profile: the extra time over a v_max lap is exactly the extra dwell
    extra = s.cycle_time - sc.length / sc.v_max
    assert extra == pytest.approx(np.sum(need - sc.region_lengths / sc.v_max), rel=1e-6)


def test_a_larger_share_means_a_longer_stay():
    sc = tiny_scenario(W=(0.9, 0.2, 0.5, 0.05))
    s = Proportional(segments=200, budget=40.0).plan(sc, objective=None)
    got = region_times(sc.segment_overlaps(200), s.alpha)
    assert list(np.argsort(got)) == list(np.argsort(sc.W_diag))


def test_refusals():
    with pytest.raises(PlanningError):  # a region of 30 m cannot hold 1000 s even at v_min = 0.1 m/s
        Proportional(budget=4000.0).plan(tiny_scenario(), objective=None)
    with pytest.raises(ParameterError) as e:
        Proportional(budget=-1.0)
    assert e.value.field == "budget"
