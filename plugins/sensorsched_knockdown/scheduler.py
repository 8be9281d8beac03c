"""The ``knockdown`` scheduler: Greedy Knockdown dwell counts, then the robust LP (Eq. 19)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np

from sensorsched import Objective, ParameterError, PlanningError, Problem, Schedule, Scheduler
from sensorsched.lp import min_time_profile, region_capacity

from .bound import PeakOracle, Peaks
from .cycle import CycleModel, samples_per_cycle
from .gap import gap_convention
from .greedy import GreedyResult, Rule, greedy_knockdown, v_min_capacity

__all__ = ["Knockdown"]


def _bounds_of(peaks: np.ndarray) -> dict[str, float]:
    with np.errstate(divide="ignore"):
        return {"spectral-radius": float(np.max(peaks)), "trace": float(np.sum(peaks)),
                "log-det": float(np.sum(np.log(peaks)))}


@dataclass(frozen=True, kw_only=True)
class Knockdown(Scheduler):
    """The paper's method: Greedy Knockdown dwell counts, then the fastest profile that guarantees them.

    The greedy (Algorithm 1) picks d_i, the observations per cycle of each point, minimising the
    objective of the worst-case peaks (Lemma 3 / Eq. 17, corrected) under the Eq. 18 cycle time; the
    robust LP (Eq. 19) then finds the fastest inverse-speed profile that spends d_i / rate seconds in
    every sensing region. The bound is recomputed from the cycle time the profile actually has.

    Parameters
    ----------
    segments : int
        J, equal segments of the profile.
    lp : {"auto", "closed-form", "pulp"}
        How the robust LP is solved (:func:`sensorsched.lp.min_time_profile`).
    solver : {"highs", "cbc"}
        PuLP solver for the ``pulp`` path.
    gap : {"corrected", "published-2019"}
        Gap convention of the bound: ``corrected`` (tight and valid, the default) or the authors' 2019
        code (growth ceil(T rate) / rate after a series, W_i per observation within it; loose).
    max_depth : int or None
        None (default): the provably safe end condition. An integer reproduces the authors' code, which
        stops as soon as the next observation would bring some d_i to it (6 in their code) without
        evaluating that state, so d_i <= max_depth - 1.
    accelerate : bool
        True (default): the greedy runs on the accelerator (:mod:`sensorsched_knockdown.accel`); False: on
        the readable implementation of Algorithm 1 and Eq. 17 (:mod:`sensorsched_knockdown.greedy`,
        :mod:`sensorsched_knockdown.bound`), much slower. Both give the same schedule, bit for bit.

    Points whose sensing region is not a single interval are refused: the bound assumes one series of
    observations per cycle. With a full W the plan uses its diagonal; ``point_bounds`` then bound the
    diagonal entries only, and no bound on the objectives is reported.
    """

    name: ClassVar[str] = "knockdown"
    lp: Literal["auto", "closed-form", "pulp"] = "auto"
    solver: Literal["highs", "cbc"] = "highs"
    gap: Literal["corrected", "published-2019"] = "corrected"
    max_depth: int | None = None
    accelerate: bool = True

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.lp not in ("auto", "closed-form", "pulp"):
            raise ParameterError("lp", f"must be auto, closed-form or pulp, got {self.lp!r}")
        if self.solver not in ("highs", "cbc"):
            raise ParameterError("solver", f"must be highs or cbc, got {self.solver!r}")
        if self.gap not in ("corrected", "published-2019"):
            raise ParameterError("gap", f"must be corrected or published-2019, got {self.gap!r}")
        if self.max_depth is not None and not (isinstance(self.max_depth, int) and self.max_depth >= 1):
            raise ParameterError("max_depth", f"must be a whole number >= 1 or null, got {self.max_depth!r}")
        if not isinstance(self.accelerate, bool):
            raise ParameterError("accelerate", f"must be true or false, got {self.accelerate!r}")

    # --- pieces, public so that tests and studies can reuse them ---------------------------------------
    def check(self, problem: Problem) -> None:
        """Refuse problems outside the method: a point with no or several sensing intervals."""
        for i, p in enumerate(problem.points):
            if len(p.intervals) == 0:
                raise PlanningError(f"knockdown: point {i} is never inside the footprint")
            if len(p.intervals) > 1:
                raise PlanningError(f"knockdown: point {i} has {len(p.intervals)} sensing intervals; the "
                                    "bound assumes a single series of observations per cycle (one interval "
                                    "per point)")

    def capacity(self, problem: Problem) -> np.ndarray:
        """v_min capacity of every point: the most d_i with d_i / rate within its region at v_min; (N,)."""
        cap = v_min_capacity(region_capacity(problem, self.segments), problem.rate)
        short = np.flatnonzero(cap < 1)
        if short.size:
            i = int(short[0])
            raise PlanningError(f"knockdown: point {i} cannot get one observation per cycle: its region "
                                f"takes less than one sampling period even at v_min = {problem.v_min:g} m/s")
        return cap

    def dwell(self, problem: Problem, objective: Objective) -> GreedyResult:
        """Greedy Knockdown dwell counts for ``objective``."""
        rule: Rule
        if objective.name == "spectral-radius":
            rule, reduce = "max", None
        elif objective.monotone:
            rule, reduce = "decrease", objective.of_diagonal
        else:
            raise PlanningError(f"knockdown: objective {objective.name!r} is not monotone; the greedy needs "
                                "a monotone objective of the per-point peaks")
        return greedy_knockdown(problem.W_diag, problem.V, CycleModel.of(problem), self.capacity(problem),
                                rule=rule, reduce=reduce, gap=self.gap, max_depth=self.max_depth,
                                accelerate=self.accelerate)

    def point_bounds(self, problem: Problem, dwell: np.ndarray, cycle_time: float,
                     oracle: PeakOracle | None = None) -> np.ndarray:
        """Worst-case peak of every point for ``dwell`` and the realised ``cycle_time`` (s); (N,).

        ``oracle``: the greedy's peaks of these points (:attr:`GreedyResult.oracle`), if at hand: the same
        numbers, faster; it must cover ``dwell`` (the greedy's covers the dwell counts it returns).
        """
        gap = gap_convention(self.gap)
        if oracle is None or oracle.gap != gap:
            oracle = Peaks(problem.W_diag, problem.V, problem.rate, gap)
        return oracle(np.asarray(dwell), samples_per_cycle(float(cycle_time), problem.rate))

    # --- the Scheduler interface -------------------------------------------------------------------
    def plan(self, problem: Problem, objective: Objective) -> Schedule:
        self.check(problem)
        g = self.dwell(problem, objective)
        alpha, info = min_time_profile(problem, g.dwell / problem.rate, self.segments, self.lp, self.solver)
        sched = Schedule.from_alpha(alpha, problem.length)
        T = sched.cycle_time
        samples = samples_per_cycle(T, problem.rate)
        if samples == samples_per_cycle(g.cycle_time, problem.rate):
            peaks = g.peaks.copy()  # the greedy's peaks of this dwell at this sample count: the same numbers
        else:
            peaks = self.point_bounds(problem, g.dwell, T, g.oracle)
        diag = problem.diagonal
        bounds = _bounds_of(peaks) if diag else {}
        diagnostics: dict[str, Any] = {
            "dwell": g.dwell.tolist(),
            "cycle_time": T,
            "cycle_time_eq18": g.cycle_time,
            "samples_per_cycle": samples,
            "bounds": bounds,
            "bound_planned": g.value,
            "lp": info["lp"],
            "solver": info["solver"],
            "lp_nudges": info["nudges"],
            "greedy": {"rule": "max" if objective.name == "spectral-radius" else "decrease",
                       "objective": objective.name, "steps": g.steps, "best_step": g.best_step,
                       "stopped": g.stopped},
            "gap": self.gap,
            "max_depth": self.max_depth,
        }
        if not diag:
            diagnostics["note"] = "full W: the plan uses diag(W); point_bounds bound diagonal entries only"
        return Schedule(profile=sched.profile, dwell=g.dwell.copy(), bounds=bounds, point_bounds=peaks,
                        diagnostics=diagnostics)
