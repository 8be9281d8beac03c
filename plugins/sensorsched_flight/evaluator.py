"""The ``rotorpy`` evaluator: every vehicle flies its schedule in RotorPy, and the covariance is evaluated
on the sensing instants of where it really was.

Each vehicle of the case flies its planned motion (its trajectory under an acceleration limit, else its
profile) from the run's initial position, at ``altitude`` m, as the reference of RotorPy's SE(3)
geometric controller (:class:`rotorpy.controllers.quadrotor_control.SE3Control`) driving RotorPy's
multirotor dynamics (:class:`rotorpy.vehicles.multirotor.Multirotor`, the parameters of ``airframe``,
aerodynamic drag on), one control update every ``step`` s, under an optional wind from RotorPy's wind
models. The vehicle starts at its reference position and velocity, level, facing along the path.

At every sample instant t_k = k / rate the realised position is projected onto the path (the nearest
point within ``search`` m of the planned one): that arc position decides which points the vehicle
observes, through the problem's own sensing intervals, exactly as the time-domain evaluator does for the
plan; the cross-track error is reported but does not move the footprint. The realised progress along
the path becomes a run trajectory (:class:`sensorsched.evaluate.Run`, knots in distance from the start,
one constant speed per sampling period, so it is exact at every sample instant) and the values come from
the same kernel as every time-domain row (:func:`sensorsched.evaluate.simulate_runs`); each run is kept
in the evaluation's ``runs`` (what re-computes its rows without flying again).

RotorPy is an optional extra: ``pip install "sensorsched[flight]"``. The geometry comes with the case
(:attr:`sensorsched.Case.paths`); a case rebuilt from the problem alone cannot be flown.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

from sensorsched import Case, Evaluation, EvaluationError, Evaluator, Objective, ParameterError, Path, Value
from sensorsched.evaluate import Run, sample_instants, simulate_runs
from sensorsched.trajectory import Motion, Trajectory

from .reference import Reference, flat_at, speed_along

__all__ = ["RotorPyFlight", "Flight", "rotorpy_missing"]

#: RotorPy's airframes this evaluator can fly, by name: (module, attribute) of the parameter dictionary
AIRFRAMES = {"hummingbird": ("rotorpy.vehicles.hummingbird_params", "quad_params"),
             "crazyflie": ("rotorpy.vehicles.crazyflie_params", "quad_params")}


def rotorpy_missing() -> str | None:
    """Why RotorPy cannot be used here (one line), or None when it can."""
    try:
        import rotorpy.controllers.quadrotor_control  # noqa: F401
        import rotorpy.vehicles.multirotor  # noqa: F401
    except Exception as e:  # ImportError, or a dependency of it failing to load
        return f"RotorPy is not installed ({type(e).__name__}: {e}); pip install \"sensorsched[flight]\""
    return None


@dataclass(frozen=True, eq=False)
class Flight:
    """One vehicle's flight: at the sample instants ``times`` (K,) s its planned and realised distance
    along the path from its start (m, unwrapped), the realised arc position (m) and cross-track error (m);
    on the control grid ``t`` (S,) s the planned and the realised speed along the path (m/s)."""

    times: np.ndarray
    planned: np.ndarray
    flown: np.ndarray
    theta: np.ndarray
    cross_track: np.ndarray
    t: np.ndarray
    planned_speed: np.ndarray
    flown_speed: np.ndarray

    @property
    def along_track(self) -> np.ndarray:
        """Realised minus planned distance at the sample instants (m; < 0: behind the plan)."""
        return self.flown - self.planned  # type: ignore[no-any-return]

    def run_trajectory(self) -> Trajectory:
        """The realised progress as knots in distance from the start: one constant speed per sampling
        period, so the distance is exact at every sample instant (a period without progress gets 1e-9 m)."""
        d = np.maximum.accumulate(np.concatenate([[0.0], self.flown[1:]]))
        step = np.maximum(np.diff(d), 1e-9)
        d = np.concatenate([[0.0], np.cumsum(step)])
        dt = np.diff(self.times)
        u = step / dt
        theta = np.repeat(d, 2)[1:-1]
        v = np.repeat(u, 2)
        return Trajectory(theta, v, float(d[-1]))


@dataclass(frozen=True, kw_only=True)
class RotorPyFlight(Evaluator):
    """Every vehicle flown in the RotorPy multirotor simulator; the covariance on its realised arc positions.

    Parameters
    ----------
    duration, window, initial_positions
        As for ``simulate``: the run (s), its steady-state window (s) and theta(0) of each run (m).
    altitude : float
        Flight altitude, m.
    step : float
        Control and integration period, s (rounded so that a sampling period holds a whole number).
    airframe : {"hummingbird", "crazyflie"}
        RotorPy's vehicle parameters.
    wind : {"none", "constant", "sinusoid", "dryden"}
        RotorPy's wind models: none; a constant ``wind_mean`` (m/s, east, north, up); ``wind_mean`` plus
        RotorPy's sinusoidal wind of amplitudes ``wind_sigma`` (m/s), frequencies ``wind_frequency`` (Hz)
        and phases ``wind_phase`` (s) on the three axes; or RotorPy's Dryden gusts about ``wind_mean`` with
        intensities ``wind_sigma`` (m/s), drawn from ``seed`` (RotorPy's Dryden model needs PyTorch).
    search : float
        How far (m) along the path from the planned position the realised one is looked for.
    """

    name: ClassVar[str] = "rotorpy"
    from_record: ClassVar[bool] = False  # it flies the paths themselves, which a trial record does not hold
    duration: float = 600.0
    window: float = 150.0
    initial_positions: tuple[float, ...] = (0.0,)
    altitude: float = 15.0
    step: float = 0.01
    airframe: Literal["hummingbird", "crazyflie"] = "hummingbird"
    wind: Literal["none", "constant", "sinusoid", "dryden"] = "none"
    wind_mean: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wind_sigma: tuple[float, float, float] = (1.0, 1.0, 1.0)
    wind_frequency: tuple[float, float, float] = (0.1, 0.1, 0.1)
    wind_phase: tuple[float, float, float] = (0.0, 0.0, 0.0)
    seed: int = 0
    search: float = 50.0

    def __post_init__(self) -> None:
        if not (self.duration > 0 and math.isfinite(self.duration)):
            raise ParameterError("duration", f"must be a positive finite time in s, got {self.duration}")
        if not 0 <= self.window <= self.duration:
            raise ParameterError("window", f"must lie within the run of {self.duration} s, got {self.window}")
        if not self.initial_positions:
            raise ParameterError("initial_positions", "needs at least one initial position")
        for name in ("altitude", "step", "search"):
            x = getattr(self, name)
            if not (isinstance(x, (int, float)) and math.isfinite(x) and x > 0):
                raise ParameterError(name, f"must be a positive number, got {x!r}")
        if self.airframe not in AIRFRAMES:
            raise ParameterError("airframe", f"must be one of {', '.join(AIRFRAMES)}, got {self.airframe!r}")

    # --- one vehicle ----------------------------------------------------------------------------------
    def fly(self, path: Path, motion: Motion, start: float, rate: float) -> Flight:
        """Fly ``motion`` on ``path`` from arc ``start`` (m) for ``duration`` s; sample instants at ``rate`` Hz."""
        why = rotorpy_missing()
        if why is not None:
            raise EvaluationError(why)
        import importlib

        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.vehicles.multirotor import Multirotor

        module, attr = AIRFRAMES[self.airframe]
        params = dict(getattr(importlib.import_module(module), attr))
        per = max(1, round((1.0 / rate) / self.step))  # control steps per sampling period
        dt = (1.0 / rate) / per
        times = sample_instants(self.duration, rate)
        n_steps = int(round(times[-1] / dt))
        ref = Reference(path, motion, float(start), float(self.altitude))
        t_grid = np.arange(n_steps + 1) * dt
        table = ref.table(t_grid)
        f0 = flat_at(table, 0)
        yaw0 = float(f0["yaw"])
        hover = math.sqrt(params["mass"] * 9.81 / (params["num_rotors"] * params["k_eta"]))
        state = {"x": np.asarray(f0["x"], dtype=float), "v": np.asarray(f0["x_dot"], dtype=float),
                 "q": np.array([0.0, 0.0, math.sin(yaw0 / 2), math.cos(yaw0 / 2)]), "w": np.zeros(3),
                 "wind": np.zeros(3), "rotor_speeds": np.full(params["num_rotors"], hover)}
        # RK23 from a first step of one control period: the initial-step search would cost a third of the time
        vehicle = Multirotor(params, initial_state=state, integrator_kwargs={"method": "RK23", "first_step": dt})
        controller = SE3Control(params)
        wind = self._wind(dt)
        xy = np.empty((n_steps + 1, 2))
        vel = np.empty((n_steps + 1, 2))
        xy[0], vel[0] = state["x"][:2], state["v"][:2]
        for s in range(n_steps):
            t = s * dt
            state["wind"] = wind(t, state["x"])
            control = controller.update(t, state, flat_at(table, s))
            state = vehicle.step(state, control, dt)
            if not np.all(np.isfinite(state["x"])):
                raise EvaluationError(f"the RotorPy flight diverged at t = {t:.3g} s")
            xy[s + 1], vel[s + 1] = state["x"][:2], state["v"][:2]
        planned_d = ref.distance(t_grid)
        theta_plan = np.mod(start + planned_d, path.length)
        theta_real, cross = self._project(path, xy, theta_plan)
        dd = np.angle(np.exp(2j * np.pi * (theta_real - theta_plan) / path.length)) * path.length / (2 * np.pi)
        flown_d = planned_d + dd
        h = np.asarray(path.heading(theta_real), dtype=float)
        flown_speed = vel[:, 0] * np.cos(h) + vel[:, 1] * np.sin(h)
        planned_speed = speed_along(motion, theta_plan)[0]
        k = np.arange(times.size) * per
        return Flight(times, planned_d[k], flown_d[k], theta_real[k], cross[k], t_grid, planned_speed, flown_speed)

    def _wind(self, dt: float) -> Any:
        if self.wind == "none":
            return lambda t, x: np.zeros(3)
        if self.wind == "constant":
            w = np.asarray(self.wind_mean, dtype=float)
            return lambda t, x: w.copy()
        if self.wind == "sinusoid":
            from rotorpy.wind.default_winds import SinusoidWind

            mean = np.asarray(self.wind_mean, dtype=float)
            wave = SinusoidWind(amplitudes=np.asarray(self.wind_sigma, dtype=float),
                                frequencies=np.asarray(self.wind_frequency, dtype=float),
                                phase=np.asarray(self.wind_phase, dtype=float))
            return lambda t, x: mean + np.asarray(wave.update(t, x), dtype=float)
        try:
            from rotorpy.wind.dryden_winds import DrydenGust
        except ImportError as e:
            raise EvaluationError(f"rotorpy: RotorPy's Dryden wind cannot be loaded ({e}); use wind: sinusoid "
                                  "or install PyTorch") from None

        # the Dryden model draws from numpy's global generator: seed it for this flight, and put it back
        saved = np.random.get_state()
        np.random.seed(self.seed)
        gust = DrydenGust(dt=dt, avg_wind=np.asarray(self.wind_mean, dtype=float),
                          sig_wind=np.asarray(self.wind_sigma, dtype=float), altitude=self.altitude)
        state = np.random.get_state()
        np.random.set_state(saved)

        def draw(t: float, x: np.ndarray) -> np.ndarray:
            nonlocal state
            outer = np.random.get_state()
            np.random.set_state(state)
            w = np.asarray(gust.update(t, x), dtype=float)
            state = np.random.get_state()
            np.random.set_state(outer)
            return w

        return draw

    def _project(self, path: Path, xy: np.ndarray, near: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The arc position of the path nearest each of ``xy`` (S, 2) within ``search`` m of ``near`` (S,) and
        the distance to it (m): a grid of 0.5 m (or the path's resolution), then golden-section refinement."""
        L = float(path.length)
        h = min(0.5, float(path.resolution))
        offs = np.arange(-self.search, self.search + h / 2, h)
        out_theta = np.empty(near.size)
        out_dist = np.empty(near.size)
        for a in range(0, near.size, 2000):  # in blocks: the grid is (block, offsets)
            b = min(near.size, a + 2000)
            cand = near[a:b, None] + offs[None, :]
            d = np.linalg.norm(np.asarray(path.position(np.mod(cand, L))) - xy[a:b, None, :], axis=-1)
            j = np.argmin(d, axis=1)
            lo = cand[np.arange(b - a), np.maximum(j - 1, 0)]
            hi = cand[np.arange(b - a), np.minimum(j + 1, offs.size - 1)]
            g = (math.sqrt(5) - 1) / 2
            for _ in range(40):
                c1, c2 = hi - g * (hi - lo), lo + g * (hi - lo)
                d1 = np.linalg.norm(np.asarray(path.position(np.mod(c1, L))) - xy[a:b], axis=-1)
                d2 = np.linalg.norm(np.asarray(path.position(np.mod(c2, L))) - xy[a:b], axis=-1)
                left = d1 <= d2
                hi, lo = np.where(left, c2, hi), np.where(left, lo, c1)
            best = 0.5 * (lo + hi)
            out_theta[a:b] = np.mod(best, L)
            out_dist[a:b] = np.linalg.norm(np.asarray(path.position(out_theta[a:b])) - xy[a:b], axis=-1)
        return out_theta, out_dist

    # --- the evaluator ------------------------------------------------------------------------------------
    def flights(self, case: Case) -> list[list[Flight]]:
        """Every vehicle's flight from every initial position: [initial position][vehicle]."""
        if case.paths is None:
            raise EvaluationError("rotorpy needs the vehicles' paths (Case.paths): a case rebuilt from a trial "
                                  "record alone cannot be flown")
        plans = case.schedule.plans()
        if len(case.paths) != len(plans):
            raise EvaluationError(f"rotorpy: {len(case.paths)} path(s) for a schedule of {len(plans)} vehicle(s)")
        if case.schedule.policy is not None:
            raise EvaluationError("rotorpy flies fixed schedules only, not a closed-loop policy")
        out = []
        for theta0 in self.initial_positions:
            row = []
            for path, plan, veh in zip(case.paths, plans, case.problem.vehicles, strict=True):
                if abs(float(path.length) - veh.length) > 1e-9 * max(1.0, veh.length):
                    raise EvaluationError(f"rotorpy: a path of {path.length!r} m for a vehicle of {veh.length!r} m")
                start = float(np.mod(theta0 + plan.start, veh.length))
                row.append(self.fly(path, plan.flown, start, case.problem.rate))
            out.append(row)
        return out

    def evaluate(self, case: Case, objectives: Sequence[Objective]) -> Evaluation:
        return self.evaluation(case, self.flights(case), objectives)

    def evaluation(self, case: Case, flights: Sequence[Sequence[Flight]], objectives: Sequence[Objective]
                   ) -> Evaluation:
        """The values of flights already flown (:meth:`flights` of ``case``): the evaluation of the case."""
        K = flights[0][0].times.size
        runs = [Run(float(theta0), np.zeros((len(row), K), dtype=bool), tuple(f.run_trajectory() for f in row))
                for theta0, row in zip(self.initial_positions, flights, strict=True)]
        res, seen = simulate_runs(case.problem, case.schedule, case.P0, runs, duration=self.duration,
                                  window=self.window, objectives=objectives)
        avg = res.time_average if res.time_average is not None else res.mean_values
        values = []
        for b, (theta0, row) in enumerate(zip(self.initial_positions, flights, strict=True)):
            lag = max(float(np.max(np.abs(f.along_track))) for f in row)
            cross = max(float(np.max(f.cross_track)) for f in row)
            values += [Value(m, float(res.values[b, m]), float(theta0),
                             {"time_average": float(avg[b, m]), "along_track_max_m": lag,
                              "cross_track_max_m": cross}) for m in range(len(objectives))]
        return Evaluation(tuple(values), res.point_peaks.max(axis=0),
                          runs=tuple(r.record(s) for r, s in zip(runs, seen, strict=True)))
