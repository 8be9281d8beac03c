"""The ``rotorpy`` evaluator: schedules flown in RotorPy, the covariance evaluated where the vehicle was.

The reference handed to the controller is checked against finite differences of the planned positions;
the values against an independent Kalman recursion on the observations of the realised arc positions.
The flights need RotorPy (``pip install ".[flight]"``) and skip with the reason where it is absent.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from sensorsched import Case, EvaluationError, Scenario, get_registry, objective
from sensorsched.intervals import observation_mask
from sensorsched.problem import Vehicle
from sensorsched.trajectory import Trajectory, limit
from sensorsched_flight import RotorPyFlight, rotorpy_missing
from sensorsched_flight.reference import Reference, signed_curvature

WHY = rotorpy_missing()
needs_rotorpy = pytest.mark.skipif(WHY is not None, reason=WHY or "")


@pytest.fixture(scope="module")
def circle_case():
    sc = Scenario.from_points({"type": "circle", "perimeter": 300.0}, {"type": "camera-rectangle", "along": 20.0,
                                                                       "across": 12.0},
                              positions=[10.0, 90.0, 170.0, 250.0], W=[0.5, 0.9, 0.2, 0.7], v_max=8.0)
    problem = sc.problem.replace(vehicles=(Vehicle(length=300.0, v_min=0.5, v_max=8.0, a_max=2.0),))
    schedule = get_registry().get("scheduler", "knockdown")(segments=60).plan(problem, objective("spectral-radius"))
    assert schedule.trajectory is not None
    return sc, problem, schedule


@pytest.fixture(scope="module")
def circle_case_jerk(circle_case):
    """The same scenario flown within a jerk limit too: an S-curve."""
    sc, problem, _ = circle_case
    problem = problem.replace(vehicles=(Vehicle(length=300.0, v_min=0.5, v_max=8.0, a_max=2.0, j_max=1.0),))
    schedule = get_registry().get("scheduler", "knockdown")(segments=60).plan(problem, objective("spectral-radius"))
    assert schedule.trajectory is not None and schedule.trajectory.law == "jerk"
    return sc, problem, schedule


@pytest.mark.parametrize("case", ["circle_case", "circle_case_jerk"])
def test_the_reference_is_the_planned_motion_and_its_derivatives(request, case):
    sc, _, schedule = request.getfixturevalue(case)
    traj = schedule.trajectory
    ref = Reference(sc.path, traj, 37.0, 15.0)
    t = np.linspace(0.5, 60.0, 2000)
    tab = ref.table(t)
    th = traj.positions(np.array([37.0]), t)[0]
    xy = sc.path.position(th)
    assert np.allclose(tab["x"][:, :2], xy) and np.all(tab["x"][:, 2] == 15.0)
    # velocity and acceleration: central differences of the positions, away from the trajectory's knots
    h = 1e-4
    p = [ref.table(t + s)["x"] for s in (-h, 0.0, h)]
    vel = (p[2] - p[0]) / (2 * h)
    acc = (p[2] - 2 * p[1] + p[0]) / h ** 2
    knot_times = np.asarray([float(traj.time_between(37.0, k)) for k in traj.theta])
    T = traj.cycle_time
    gap = np.min(np.abs(np.mod(t[:, None] - knot_times[None, :] + T / 2, T) - T / 2), axis=1)
    smooth = gap > 1e-2
    assert smooth.sum() > 1000
    np.testing.assert_allclose(tab["x_dot"][smooth], vel[smooth], atol=1e-5)
    np.testing.assert_allclose(tab["x_ddot"][smooth], acc[smooth], atol=2e-3)
    np.testing.assert_allclose(np.linalg.norm(tab["x_dot"], axis=1), traj.speed_at(th), rtol=1e-12)
    # the yaw is the direction of travel, turning at v / r on the circle
    np.testing.assert_allclose(np.cos(tab["yaw"]), tab["x_dot"][:, 0] / np.linalg.norm(tab["x_dot"], axis=1),
                               atol=1e-12)
    np.testing.assert_allclose(tab["yaw_dot"], traj.speed_at(th) * 2 * np.pi / 300.0, rtol=1e-9)


def test_signed_curvature_turns_left_positive_and_ignores_corners(registry):
    square = registry.get("path", "polygon")(waypoints=((0, 0), (50, 0), (50, 50), (0, 50)))
    cw = registry.get("path", "polygon")(waypoints=((0, 0), (0, 50), (50, 50), (50, 0)))
    th = np.array([0.0, 10.0, 50.0, 75.0])
    assert np.all(signed_curvature(square, th) == 0)  # straight edges, corners at 0 and 50
    circle = registry.get("path", "circle")(perimeter=100.0)
    np.testing.assert_allclose(signed_curvature(circle, th), 2 * np.pi / 100.0, rtol=1e-12)
    spline = registry.get("path", "spline")(waypoints=((0, 0), (50, 0), (50, 50), (0, 50)))
    k = signed_curvature(spline, np.linspace(0, spline.length, 50))
    assert np.all(k > 0)  # counter-clockwise
    assert np.all(signed_curvature(cw, np.array([10.0, 60.0])) == 0)


def test_without_rotorpy_the_evaluator_says_why(monkeypatch, circle_case):
    sc, problem, schedule = circle_case
    monkeypatch.setitem(sys.modules, "rotorpy", None)
    why = rotorpy_missing()
    assert why is not None and "RotorPy is not installed" in why and "\n" not in why
    with pytest.raises(EvaluationError, match="RotorPy is not installed"):
        RotorPyFlight(duration=10.0, window=5.0).evaluate(Case(problem, schedule, problem.V, paths=(sc.path,)),
                                                          [objective("spectral-radius")])


def test_a_case_without_paths_cannot_be_flown(circle_case):
    _, problem, schedule = circle_case
    with pytest.raises(EvaluationError, match="needs the vehicles' paths"):
        RotorPyFlight(duration=10.0, window=5.0).flights(Case(problem, schedule, problem.V))


def _kalman_peak(problem, theta, duration, window):
    """Spectral radius peak over the window's pre-update instants, diagonal W and V, one point at a time."""
    rate = problem.rate
    times = np.arange(int(round(duration * rate)) + 1) / rate
    seen = observation_mask(problem.intervals_of(0), problem.length, theta)
    p = problem.V.copy()
    peak = 0.0
    in_window = times >= duration - window - 1e-9
    if np.any((problem.W_diag > 0) & ~seen[in_window].any(axis=0)):
        return np.inf  # a point unobserved in the window: the project's convention
    for k in range(times.size):
        if k > 0:
            p = p + problem.W_diag / rate
        if in_window[k]:
            peak = max(peak, float(p.max()))
        p = np.where(seen[k], p * problem.V / (p + problem.V), p)
    return peak


@needs_rotorpy
@pytest.mark.slow
def test_a_flight_tracks_its_plan_and_is_evaluated_where_it_was(circle_case):
    sc, problem, schedule = circle_case
    ev = RotorPyFlight(duration=100.0, window=50.0)
    case = Case(problem, schedule, problem.V, paths=(sc.path,))
    flights = ev.flights(case)
    (flight,), = flights
    assert flight.times.size == 101 and flight.planned[0] == 0.0
    assert np.max(np.abs(flight.along_track)) < 3.0 and np.max(flight.cross_track) < 0.5  # 8 m/s: tight tracking
    assert np.max(np.abs(flight.along_track)) > 1e-3  # but not exact: a real controller lags
    # the run trajectory is exact at the sample instants
    run = flight.run_trajectory()
    np.testing.assert_allclose(run.theta_at(flight.times[:-1]), flight.flown[:-1] - flight.flown[0], atol=1e-9)
    # the values: an independent Kalman recursion on the observations of the realised arc positions
    result = ev.evaluation(case, flights, [objective("spectral-radius")])
    (value,) = result.values
    want = _kalman_peak(problem, flight.theta, 100.0, 50.0)
    assert np.isfinite(want) and value.value == pytest.approx(want, rel=1e-12)
    assert value.columns["along_track_max_m"] == pytest.approx(np.max(np.abs(flight.along_track)))
    assert len(result.runs) == 1 and result.runs[0]["initial_position"] == 0.0
    # the flown speed follows the plan within a few tenths of a m/s once the start-up transient is over
    late = flight.t > 10.0
    assert np.median(np.abs(flight.flown_speed[late] - flight.planned_speed[late])) < 0.5


@needs_rotorpy
@pytest.mark.slow
def test_wind_pushes_the_vehicle_off_its_path(circle_case):
    sc, problem, schedule = circle_case
    case = Case(problem, schedule, problem.V, paths=(sc.path,))
    calm = RotorPyFlight(duration=20.0, window=10.0).flights(case)[0][0]
    windy = RotorPyFlight(duration=20.0, window=10.0, wind="sinusoid", wind_mean=(4.0, 0.0, 0.0),
                          wind_sigma=(2.0, 2.0, 0.0), wind_frequency=(0.2, 0.1, 0.1)).flights(case)[0][0]
    assert np.max(windy.cross_track) > 2 * np.max(calm.cross_track)
    again = RotorPyFlight(duration=20.0, window=10.0, wind="sinusoid", wind_mean=(4.0, 0.0, 0.0),
                          wind_sigma=(2.0, 2.0, 0.0), wind_frequency=(0.2, 0.1, 0.1)).flights(case)[0][0]
    assert np.array_equal(windy.flown, again.flown)  # deterministic


@needs_rotorpy
def test_a_team_flies_every_vehicle_from_its_start(registry):
    sc = Scenario.from_points({"type": "circle", "perimeter": 300.0}, {"type": "disk", "radius": 10.0},
                              positions=[20.0, 160.0], W=[0.5, 0.5], v_max=6.0)
    problem = sc.problem
    one = get_registry().get("scheduler", "constant")(segments=20).plan(problem, objective("spectral-radius"))
    from sensorsched.team import spread

    team_problem = problem.replace(vehicles=problem.vehicles * 2,
                                   points=tuple(type(p)(p.xy, p.position, p.intervals, p.V,
                                                        (p.intervals, p.intervals)) for p in problem.points))
    team = spread(one, 2)
    flights = RotorPyFlight(duration=10.0, window=5.0).flights(Case(team_problem, team, team_problem.V,
                                                                   paths=(sc.path, sc.path)))
    (a, b), = flights
    start_b = team.vehicles[1].start
    assert start_b == pytest.approx(150.0)
    # vehicle b flies the same plan half a lap ahead: its realised arc is half a lap from a's
    gap = np.mod(b.theta - a.theta, 300.0)
    assert np.allclose(gap, 150.0, atol=0.5)


@needs_rotorpy
def test_dryden_without_pytorch_is_refused_in_one_line(circle_case, monkeypatch):
    sc, problem, schedule = circle_case
    monkeypatch.setitem(sys.modules, "rotorpy.wind.dryden_winds", None)
    with pytest.raises(EvaluationError, match="Dryden wind cannot be loaded"):
        RotorPyFlight(duration=2.0, window=1.0, wind="dryden").flights(Case(problem, schedule, problem.V,
                                                                            paths=(sc.path,)))


def test_the_profile_is_flown_as_planned_speeds(circle_case):
    """Without an acceleration limit the reference is the profile: its speed jumps between segments."""
    sc, problem, schedule = circle_case
    ref = Reference(sc.path, schedule.profile, 0.0, 15.0)
    tab = ref.table(np.linspace(0, schedule.profile.cycle_time, 500, endpoint=False))
    speeds = np.linalg.norm(tab["x_dot"], axis=1)
    assert set(np.round(speeds, 9)) <= set(np.round(1 / schedule.profile.alpha, 9))
    assert isinstance(limit(schedule.profile, 2.0), Trajectory)
