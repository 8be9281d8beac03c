"""Every component of sensorsched-hello passes the sensorsched contract checks."""

from sensorsched.testing import check_footprint, check_objective, check_path, check_process, check_scheduler

from sensorsched_hello import Ellipse, Hotspot, MeanVariance, SlowInRegions, Stadium


def test_scheduler():
    check_scheduler(SlowInRegions(segments=50, speed=4.0))


def test_path():
    check_path(Stadium(straight=120.0, radius=30.0))


def test_footprint():
    check_footprint(Ellipse(along=12.0, across=5.0))


def test_objective():
    check_objective(MeanVariance())


def test_process():
    check_process(Hotspot(center=(30.0, 0.0)))
