"""``threshold-policy``: fly the open-loop plan, and dwell where a lost sample left a point short.

The nominal plan is the better of the baselines the scheduler can build, constant speed and knockdown
(on the diagonal part of a drift that couples points), on the objective it plans for as the exact
evaluator measures it (:mod:`sensorsched.evaluate.periodic.choose`); the diagnostics say which
(``nominal``) and give both values (``candidates``).

In flight the controller tracks the plan in time: at every sample it commands the speed that brings the
vehicle to where the plan is one sampling period later (the distance over the period, divided by the
speed factor the vehicle measured over its last period, so that it also follows the plan through a
headwind or a gust). With nothing going wrong the vehicle is at the plan's positions at every sample
instant, takes the plan's samples and the run is the plan's run: the same values (to the rounding of
the positions, about 1e-13 m), so the policy never costs anything when there is no fault.

It sees the covariance after every sample, so it sees a lost sample: a point in view whose variance is
above what one received sample would leave (p V / (p + V) of its prediction p; exact for a diagonal W,
a conservative test for a full W, where a neighbour's sample also lowers it). For each visit it counts
the samples lost, and while a point in view is short of samples (more lost than replaced in this visit,
at most ``max_extra`` replaced) and is worth it, it hovers (v_min) for one more sample, then picks the
plan up again from where the vehicle is. A hover sample that is lost too (an outage) counts as one more
lost: the vehicle waits at the point while it stays worth it, which pays for outages of a few seconds to
a minute (docs/faults.md). Worth it: the point's variance now plus its growth over a cycle
(W_i T) is above (1 + ``slack``) times every other point's predicted variance on reaching its next region
(its variance now plus W_j times the plan's travel time there and the period spent hovering), the greedy
knockdown's rule (dwell where the worst peak is) applied to the estimate in flight.

With an acceleration limit the vehicle changes speed by ramps over each period, and one command per
period cannot retrace the plan's trajectory exactly: the controller then aims at the plan's next
position within the limit (the runs come close to the plan, not to 1e-9). It makes no guarantee (no
bound).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from sensorsched import Controller, Objective, ParameterError, PlanningError, Policy, Problem, Schedule, Scheduler
from sensorsched.discretise import step
from sensorsched.intervals import observation_mask, pieces

__all__ = ["ThresholdPolicy", "ThresholdLaw"]

#: A run more than this far (m) from where the plan's clock puts it picks the plan up from where it is.
_RESYNC = 1e-6


@dataclass(frozen=True, kw_only=True)
class ThresholdPolicy(Scheduler):
    """Closed loop: the best open-loop baseline, with extra dwell where a lost sample left a point short.

    Parameters
    ----------
    segments : int
        J of the nominal plans (constant speed and knockdown).
    max_extra : int
        Most samples replaced in one visit of a point (>= 0; 0 flies the plan whatever happens). The
        default, 60, lets the vehicle wait out a sensor outage of up to a minute at the point that needs
        it most (the worth rule stops it sooner when another point needs the vehicle more).
    slack : float
        Relative slack on the other points' predicted variances that an extra sample may use (>= 0).
    """

    name: ClassVar[str] = "threshold-policy"
    max_extra: int = 60
    slack: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (isinstance(self.max_extra, int) and self.max_extra >= 0):
            raise ParameterError("max_extra", f"must be a whole number >= 0, got {self.max_extra!r}")
        if not (np.isfinite(self.slack) and self.slack >= 0):
            raise ParameterError("slack", f"must be a finite number >= 0, got {self.slack!r}")

    def plan(self, problem: Problem, objective: Objective) -> Schedule:
        from sensorsched.evaluate import baselines, best_of
        from sensorsched_periodic.baselines import baseline_schedulers

        if problem.team_size > 1:
            raise PlanningError("threshold-policy flies one vehicle; a team needs a fixed schedule")
        options = baselines(problem, objective, baseline_schedulers(self.segments))
        if not options:
            raise PlanningError("threshold-policy: neither constant speed nor knockdown can plan this problem")
        chosen, scored = best_of(problem, objective, list(options.items()))
        nominal = chosen.schedule
        flown = nominal.flown
        dt = 1.0 / problem.rate
        st = step(problem.A, problem.W, dt)
        starts, ends, owner = pieces(problem.intervals, problem.length)
        law = ThresholdLaw(
            plan=flown, intervals=problem.intervals, W=np.asarray(problem.W_diag, dtype=float),
            V=np.asarray(problem.V, dtype=float), phi=np.asarray(st.phi), q=np.asarray(st.q), starts=starts,
            ends=ends, owner=owner, entry_times=np.asarray(flown.time_at(starts), dtype=float),
            cycle_time=float(flown.cycle_time), length=problem.length, v_min=problem.v_min, v_max=problem.v_max,
            a_max=problem.a_max, rate=problem.rate, max_extra=self.max_extra, slack=self.slack)
        targets = _post_visit(nominal, problem, st)
        law = _with_targets(law, targets)
        diagnostics = {"policy": "threshold", "nominal": chosen.name, "candidates": {c.name: c.value for c in scored},
                       "nominal_value": chosen.value, "objective": objective.name,
                       "nominal_bound": nominal.bound_on(objective, problem.diagonal),
                       "targets": targets, "max_extra": self.max_extra, "slack": self.slack}
        return Schedule(profile=nominal.profile, trajectory=nominal.trajectory, dwell=nominal.dwell,
                        diagnostics=diagnostics, policy=law)


def _post_visit(nominal: Schedule, problem: Problem, st: Any) -> list[float] | None:
    """The variance the plan leaves each point at after its visit in the worst case (its point bound after
    d_i updates, with the growth between them), for the record; None when the plan has no point bounds."""
    lam, d = nominal.point_bounds, nominal.dwell
    if lam is None or d is None or not np.all(np.isfinite(lam)):
        return None
    phi = np.diagonal(st.phi) if np.ndim(st.phi) == 2 else np.asarray(st.phi)
    q = np.diagonal(st.q) if np.ndim(st.q) == 2 else np.asarray(st.q)
    V = np.asarray(problem.V, dtype=float)
    out = np.array(lam, dtype=float)
    for i in range(problem.N):
        p = out[i]
        for j in range(max(int(d[i]), 1)):
            p = p * V[i] / (p + V[i])
            if j < int(d[i]) - 1:
                p = phi[i] * p * phi[i] + q[i]
        out[i] = p
    return [float(x) for x in out]


def _with_targets(law: ThresholdLaw, targets: list[float] | None) -> ThresholdLaw:
    from dataclasses import replace

    return replace(law, targets=targets)


@dataclass(frozen=True, eq=False)
class ThresholdLaw(Policy):
    """The tuned law (module docstring): the plan it tracks, the points' noise (``W`` the variances, (N,);
    ``phi``, ``q`` one sampling period's transition and noise, (N,) each or (N, N)), the region pieces
    (P,) with their owners and the plan's time at each piece's start."""

    plan: Any
    intervals: Any
    W: np.ndarray
    V: np.ndarray
    phi: np.ndarray
    q: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    owner: np.ndarray
    entry_times: np.ndarray
    cycle_time: float
    length: float
    v_min: float
    v_max: float
    a_max: float | None
    rate: float
    max_extra: int
    slack: float
    targets: list[float] | None = None  # recorded only: the levels the plan leaves the points at

    def controller(self, problem: Problem, runs: int) -> Controller:
        return _ThresholdController(self, runs)

    def describe(self) -> dict[str, Any]:
        return {"targets": self.targets, "max_extra": self.max_extra, "slack": self.slack,
                "tracks": "the nominal plan, in time"}

    def predicted(self, state: np.ndarray) -> np.ndarray:
        """Each run's predicted variances one sampling period after ``state`` (post-update variances (B, N)
        or covariances (B, N, N)); (B, N)."""
        if state.ndim == 2:
            phi = self.phi if self.phi.ndim == 1 else np.diagonal(self.phi)
            q = self.q if self.q.ndim == 1 else np.diagonal(self.q)
            return phi * phi * state + q
        phi = self.phi if self.phi.ndim == 2 else np.diag(self.phi)
        q = np.diagonal(self.q) if self.q.ndim == 2 else self.q
        return np.einsum("ij,bjk,ik->bi", phi, state, phi) + q


class _ThresholdController(Controller):
    def __init__(self, law: ThresholdLaw, runs: int) -> None:
        self.law = law
        n = law.W.size
        self.offset: np.ndarray | None = None  # plan time at sample 0 of each run: the plan's clock is offset + t_k
        self.lost = np.zeros((runs, n), dtype=np.int64)  # samples lost in the current visit of each point
        self.extra = np.zeros((runs, n), dtype=np.int64)  # samples added in the current visit
        self.member = np.zeros((law.owner.size, n), dtype=bool)  # piece -> point
        self.member[np.arange(law.owner.size), law.owner] = True
        self.prev_state: np.ndarray | None = None
        self.prev_theta: np.ndarray | None = None
        self.prev_u = np.zeros(runs)
        self.prev_v = np.zeros(runs)
        self.factor = np.ones(runs)  # measured ground speed / commanded speed over the last period

    def speed(self, k: int, theta: np.ndarray, cov: np.ndarray, v: np.ndarray) -> np.ndarray:
        law = self.law
        dt = 1.0 / law.rate
        L = law.length
        rows = np.arange(theta.size)
        if self.offset is None:
            self.offset = np.asarray(law.plan.time_at(theta), dtype=float)
        if self.prev_theta is not None:  # how fast the vehicle really went: the position says it
            moved = np.mod(theta - self.prev_theta, L)
            cmd = self.prev_u * dt if law.a_max is None else 0.5 * (self.prev_v + self.prev_u) * dt
            f = np.where(cmd > 1e-9, moved / np.maximum(cmd, 1e-300), self.factor)
            self.factor = np.where(np.abs(f - 1.0) <= 1e-9, 1.0, f)
        # the plan's clock: where the plan is now; a run that is elsewhere (it hovered, or a speed error
        # moved it) picks the plan up from where it is
        now = self.offset + k / law.rate
        gap = np.mod(theta - np.asarray(law.plan.theta_at(now), dtype=float) + 0.5 * L, L) - 0.5 * L
        off = np.abs(gap) > _RESYNC
        if off.any():
            self.offset = np.where(off, np.asarray(law.plan.time_at(theta), dtype=float) - k / law.rate, self.offset)
            now = self.offset + k / law.rate
        var = cov if cov.ndim == 2 else np.diagonal(cov, axis1=-2, axis2=-1)
        seen = observation_mask(law.intervals, L, theta)  # (B, N): points in view
        if self.prev_state is not None:
            p = law.predicted(self.prev_state)
            got = p * law.V / (p + law.V)  # what one received sample leaves, at most
            lost = seen & (var > got * (1 + 1e-9) + 1e-300)
        else:
            lost = np.zeros_like(seen)
        self.lost = np.where(seen, self.lost + lost, 0)
        self.extra = np.where(seen, self.extra, 0)
        # a point in view short of samples, and worth one more: hover for it
        short = seen & (self.lost > self.extra) & (self.extra < law.max_extra)
        f = np.clip(self.factor, 0.5, 2.0)
        hover = np.zeros(theta.size, dtype=bool)
        if short.any():
            point = np.argmax(np.where(short, var, -np.inf), axis=1)
            ahead = np.mod(theta + law.v_min * f * dt, L)
            still = observation_mask(law.intervals, L, ahead)[rows, point]  # the next sample sees it again
            wait = np.mod(law.entry_times[None, :] - np.mod(now, law.cycle_time)[:, None], law.cycle_time)
            inside = (theta[:, None] >= law.starts) & (theta[:, None] < law.ends)
            wait = np.where(inside, 0.0, wait)
            reach = np.where(self.member[None, :, :], wait[:, :, None], np.inf).min(axis=1)  # (B, N)
            others = np.where(seen, -np.inf, var + law.W * (reach + dt)).max(axis=1)
            own = var[rows, point] + law.W[point] * law.cycle_time
            hover = short.any(axis=1) & still & (own > others * (1 + law.slack))
            self.extra[rows[hover], point[hover]] += 1
        # the command: to where the plan is one period later (hovering: v_min, the clock waits)
        self.offset = np.where(hover, self.offset + dt, self.offset)
        target = np.asarray(law.plan.theta_at(self.offset + (k + 1) / law.rate), dtype=float)
        dist = np.mod(target - theta, L)
        if law.a_max is None:
            u = dist / (f * dt)
        else:
            u = 2.0 * dist / (f * dt) - v
            u = np.clip(u, np.maximum(v - law.a_max * dt, law.v_min), np.minimum(v + law.a_max * dt, law.v_max))
        u = np.where(hover, law.v_min, np.clip(u, law.v_min, law.v_max))

        self.prev_state = np.array(cov, dtype=float)
        self.prev_theta, self.prev_u, self.prev_v = theta.copy(), u.copy(), v.copy()
        return u
