"""``threshold-policy``: an event-driven dwell law on top of a knockdown plan.

The nominal plan (knockdown) gives every point i its dwell d_i and its guaranteed peak lambda_i. Each
visit of the plan leaves point i at its post-visit level p_i: lambda_i after d_i updates, with the growth
between them. The policy flies v_max between sensing regions and, in the region of a point whose
variance is still above p_i (a lost sample, a pass that came late), hovers at v_min and keeps sampling
until the variance is back at p_i: the plan's d_i samples always, then at most ``max_extra`` more in one
visit, each only while the point would otherwise be the worst of the next cycle: its variance now plus
W_i T (T the plan's cycle time) above (1 + ``slack``) times every other point's predicted variance on
reaching its next region (its variance now plus W_j times the plan's travel time there plus the step).
That is the greedy knockdown's rule (dwell where the worst peak is), applied to the estimate in flight.
Before a region the next step would jump over (at the speed factor the vehicle measured over its last
step), it slows so that the next sample falls mid-region.

It sees the covariance and the position at every sample, so it recovers from lost samples by dwelling
and from speed errors by reacting to where the vehicle actually is. It makes no guarantee (no bound).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from sensorsched import Controller, Objective, ParameterError, PlanningError, Policy, Problem, Schedule, Scheduler
from sensorsched.api import component
from sensorsched.discretise import step
from sensorsched.intervals import pieces

__all__ = ["ThresholdPolicy", "ThresholdLaw"]


@dataclass(frozen=True, kw_only=True)
class ThresholdPolicy(Scheduler):
    """Closed-loop dwell: a knockdown plan, with extra dwell where the estimate needs it.

    Parameters
    ----------
    segments : int
        J of the nominal knockdown plan.
    max_extra : int
        Most samples beyond the planned d_i in one visit (>= 0).
    slack : float
        Relative slack on the other points' planned peaks that an extra sample may use (>= 0).
    """

    name: ClassVar[str] = "threshold-policy"
    max_extra: int = 10
    slack: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (isinstance(self.max_extra, int) and self.max_extra >= 0):
            raise ParameterError("max_extra", f"must be a whole number >= 0, got {self.max_extra!r}")
        if not (np.isfinite(self.slack) and self.slack >= 0):
            raise ParameterError("slack", f"must be a finite number >= 0, got {self.slack!r}")

    def plan(self, problem: Problem, objective: Objective) -> Schedule:
        if problem.team_size > 1:
            raise PlanningError("threshold-policy flies one vehicle; a team needs a fixed schedule")
        nominal = component("scheduler", "knockdown", segments=self.segments).plan(problem, objective)  # type: ignore[attr-defined]
        lam = nominal.point_bounds
        if lam is None or nominal.dwell is None or not np.all(np.isfinite(lam)):
            raise PlanningError("the knockdown plan under the policy has no finite per-point bounds")
        d = np.asarray(nominal.dwell, dtype=int)
        W = np.asarray(problem.W_diag, dtype=float)
        V = np.asarray(problem.V, dtype=float)
        dt = 1.0 / problem.rate
        A = None if problem.A is None else np.asarray(problem.A_diag, dtype=float)
        st = step(A, W, dt)
        phi = np.diagonal(st.phi) if np.ndim(st.phi) == 2 else np.asarray(st.phi)
        q = np.diagonal(st.q) if np.ndim(st.q) == 2 else np.asarray(st.q)
        target = np.array(lam, dtype=float)
        for i in range(problem.N):
            p = target[i]
            for j in range(max(d[i], 1)):
                p = p * V[i] / (p + V[i])
                if j < d[i] - 1:
                    p = phi[i] * p * phi[i] + q[i]
            target[i] = p
        starts, ends, owner = pieces(problem.intervals, problem.length)
        flown = nominal.flown
        law = ThresholdLaw(
            target=target, peak=np.asarray(lam, dtype=float), dwell=d, W=W, starts=starts, ends=ends, owner=owner,
            entry_times=np.asarray(flown.time_at(starts), dtype=float), cycle_time=float(flown.cycle_time),
            length=problem.length, v_min=problem.v_min, v_max=problem.v_max, rate=problem.rate,
            max_extra=self.max_extra, slack=self.slack, nominal_times=flown)
        diagnostics = {"policy": "threshold", "nominal": "knockdown", "nominal_bound": nominal.bound,
                       "targets": target.tolist(), "max_extra": self.max_extra, "slack": self.slack}
        return Schedule(profile=nominal.profile, trajectory=nominal.trajectory, dwell=nominal.dwell,
                        diagnostics=diagnostics, policy=law)


@dataclass(frozen=True, eq=False)
class ThresholdLaw(Policy):
    """The tuned law (see the module docstring); arrays per point (N,) or per region piece (P,)."""

    target: np.ndarray
    peak: np.ndarray
    dwell: np.ndarray
    W: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    owner: np.ndarray
    entry_times: np.ndarray
    cycle_time: float
    length: float
    v_min: float
    v_max: float
    rate: float
    max_extra: int
    slack: float
    nominal_times: Any

    def controller(self, problem: Problem, runs: int) -> Controller:
        return _ThresholdController(self, runs)

    def describe(self) -> dict[str, Any]:
        return {"targets": self.target.tolist(), "max_extra": self.max_extra, "slack": self.slack}


class _ThresholdController(Controller):
    def __init__(self, law: ThresholdLaw, runs: int) -> None:
        self.law = law
        self.visit = np.full(runs, -1)  # the point each run is dwelling at, -1 none
        self.count = np.zeros(runs, dtype=int)  # samples taken in that visit
        n = law.target.size
        self.member = np.zeros((law.owner.size, n), dtype=bool)  # piece -> point
        self.member[np.arange(law.owner.size), law.owner] = True
        self.prev_theta: np.ndarray | None = None
        self.prev_u = np.zeros(runs)
        self.factor = np.ones(runs)  # measured ground speed / commanded speed over the last step

    def speed(self, k: int, theta: np.ndarray, cov: np.ndarray, v: np.ndarray) -> np.ndarray:
        law = self.law
        dt = 1.0 / law.rate
        if self.prev_theta is not None:  # how fast the vehicle really went: the position says it
            moved = np.mod(theta - self.prev_theta, law.length)
            cmd = self.prev_u * dt
            self.factor = np.where(cmd > 1e-9, moved / np.maximum(cmd, 1e-300), self.factor)
        var = cov if cov.ndim == 2 else np.diagonal(cov, axis1=-2, axis2=-1)
        th = theta[:, None]
        inside = (th >= law.starts) & (th < law.ends)  # (B, P)
        in_point = inside @ self.member  # (B, N) bool
        needy = in_point & (var > law.target * (1 + 1e-12))
        # the point to dwell at: the first needy one (one region at a time)
        want = needy.any(axis=1)
        point = np.where(want, np.argmax(needy, axis=1), -1)
        same = point == self.visit
        self.count = np.where(same, self.count + 1, np.where(want, 1, 0))
        self.visit = point
        limit = law.dwell[np.maximum(point, 0)] + law.max_extra
        # predicted variance of every other point on reaching its next region, one step later
        now = np.asarray(law.nominal_times.time_at(theta), dtype=float)
        wait = np.mod(law.entry_times[None, :] - now[:, None], law.cycle_time)  # (B, P)
        wait = np.where(inside, 0.0, wait)
        big = np.where(self.member[None, :, :], wait[:, :, None], np.inf).min(axis=1)  # (B, N)
        predicted = var + law.W * (big + dt)
        # an extra sample is worth it while the point would otherwise be the worst peak of the next cycle
        rows = np.arange(theta.size)
        own = var[rows, np.maximum(point, 0)] + law.W[np.maximum(point, 0)] * law.cycle_time
        others = np.where(in_point, -np.inf, predicted).max(axis=1)
        worth = own > others * (1 + law.slack)
        # count samples taken in this visit: dwelling now buys sample count + 1; the plan's own d_i samples
        # need no permission, the extra ones must be worth it
        planned = self.count < law.dwell[np.maximum(point, 0)]
        dwell = want & (self.count < limit) & (planned | worth)
        u = np.where(dwell, law.v_min, law.v_max)
        # do not jump over a region: the nearest piece ahead that the next step (at the measured speed
        # factor) would skip; aim mid-region
        ahead = np.mod(law.starts[None, :] - theta[:, None], law.length)
        span = law.ends - law.starts
        f = np.clip(self.factor, 0.5, 2.0)[:, None]
        skip = (~inside) & (ahead + span <= u[:, None] * f * dt)
        aim = np.where(skip, (ahead + 0.5 * span) / (f * dt), np.inf).min(axis=1)
        u = np.minimum(u, np.maximum(aim, law.v_min))
        self.prev_theta, self.prev_u = theta.copy(), u.copy()
        return u
