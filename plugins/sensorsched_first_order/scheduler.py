"""The ``first-order`` scheduler: Smith, Schwager and Rus (2012) linear accumulation, paper's Eq. 20.

Formulation (docs/baselines.md has the derivation and the tests that pin it down). With J segments of
length s = L / J, inverse speeds alpha_j (s/m), tau_i = sum_j alpha_j |seg_j ∩ F_i| the time in region i
and T = s sum_j alpha_j the cycle time:

- p_i = W_i, c_i = T_0 W_i f_s (``noise="W"``) or T_0 V_i f_s (``noise="V"``, Eq. 20 as printed), with
  T_0 = (length outside every region) / v_max + sum_i max(|F_i| / v_max, 1 / f_s);
- stability c_i tau_i >= p_i T; steady-state peak p_i (T - tau_i);
- ``form="corrected"``: minimise B s.t. p_i (T - tau_i) <= B, stability, 1/v_max <= alpha_j <= 1/v_min;
  then, with B <= B* (1 + 1e-7) + 1e-10, minimise T. Canonical: closed form when no segment is shared by two
  regions, else the LP over groups of equivalent segments (HiGHS through highspy directly, the same
  model PuLP would pass it; CBC through PuLP);
- ``form="published"``: the authors' rows p_i T - c_i tau_i <= B, B >= 0, one stage, PuLP only. Every
  feasible point has B = 0 there, so the profile is whatever vertex the solver returns (default CBC,
  as the authors used): not canonical, kept to reproduce their figures.

With ``noise="W"`` the stability row reads tau_i >= T / (T_0 f_s): about one sampling period in every
region. The corrected program flies at v_max everywhere whenever every region is at least v_max / f_s
long, and otherwise slows down only on the segments of the short regions.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar, Literal

import numpy as np

from sensorsched import Objective, ParameterError, PlanningError, Problem, Schedule, Scheduler

from .closed_form import separable, solve_closed_form
from .model import accumulation_model

__all__ = ["FirstOrder"]


@dataclass(frozen=True, kw_only=True)
class FirstOrder(Scheduler):
    """Smith et al. first-order LP velocity controller.

    Parameters
    ----------
    segments : int
        J, the number of equal segments (default 200).
    form : {"corrected", "published"}
        The lexicographic LP with peak rows p_i (T - tau_i) (default), or the authors' published rows
        p_i T - c_i tau_i (solver-dependent result).
    noise : {"W", "V"}
        Which variance Eq. 20's c_i uses: W_i (the notes' reading, default) or V_i (as printed).
    method : {"auto", "closed-form", "pulp"}
        LP path: ``auto`` takes the closed form when no segment is shared by two regions, else PuLP.
    solver : {"highs", "cbc"} or None
        PuLP solver; default HiGHS (in-process) for the corrected form and CBC for the published form.
    margin : float
        Extra time in every region, in sampling periods per pass (>= 0): the stability rows become
        tau_i >= kappa_i T + margin / rate, so a region that the LP would give exactly one sampling period
        gets 1 + margin, and with margin m >= 1 it still holds a sample when floor(m) samples of the pass
        are lost or the vehicle is late by up to m sampling periods. 0 (default): Smith et al.'s plan,
        where a short region gets exactly one sampling period and a timing error of a nanosecond loses it.
        The first-order plan has no bound; ``diagnostics.margin`` states the margin.

    Under a drift (x' = A x + w) the accumulation model means its first-order expansion at zero
    uncertainty: a point's variance grows at d Sigma_ii / dt = 2 A_ii Sigma_ii + W_ii, which is W_i at
    Sigma_ii = 0 whatever A is, so p_i = W_i and the plan is that of the random walk with the same W (the
    model has no saturation; it ignores that a point which forgets needs less dwell). With an
    acceleration limit the plan is flown as the fastest trajectory within it (its LP has no room for the
    braking: the stability rows only get more slack when the vehicle is slower).
    """

    name: ClassVar[str] = "first-order"
    form: Literal["corrected", "published"] = "corrected"
    noise: Literal["W", "V"] = "W"
    method: Literal["auto", "closed-form", "pulp"] = "auto"
    solver: Literal["highs", "cbc"] | None = None
    margin: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (isinstance(self.margin, (int, float)) and np.isfinite(self.margin) and 0 <= self.margin <= 1000):
            raise ParameterError("margin", f"must be a number of sampling periods in [0, 1000], got {self.margin!r}")
        if self.form == "published" and self.method == "closed-form":
            raise ParameterError("method", "the published form has no closed form; use auto or pulp")

    def plan(self, problem: Problem, objective: Objective) -> Schedule:
        if problem.N == 0:  # nothing accumulates anywhere: the LP's optimum is v_max everywhere
            return Schedule.from_alpha(np.full(self.segments, 1.0 / problem.v_max), problem.length,
                                       diagnostics={"points": 0})
        model = accumulation_model(problem, self.segments, self.noise)
        if self.margin:
            extra = np.where(model.kappa > 0, self.margin / problem.rate, 0.0)
            model = dataclasses.replace(model, extra=extra)
        sep = separable(model)
        solver_name = self.solver or ("cbc" if self.form == "published" else "highs")
        path = self.method
        if path == "auto":
            path = "closed-form" if (sep and self.form == "corrected") else "pulp"
        if path == "closed-form":
            if not sep:
                raise PlanningError("first-order: the closed form needs every segment to touch at most one "
                                    "region; use method: pulp (or auto)")
            alpha = solve_closed_form(model)
            used_solver = None
        else:
            # the corrected form is solved over groups of equivalent segments: canonical as it comes
            from .program import solve_pulp  # PuLP is imported when an LP is solved, not when plugins load

            alpha, _ = solve_pulp(model, form=self.form, solver_name=solver_name)
            alpha = np.clip(alpha, model.a_min, model.a_max)
            used_solver = solver_name
        m = model.overlaps
        T = float(model.seg * alpha.sum())
        tau = m @ alpha
        peaks = model.p * (T - tau)
        diagnostics = {
            "form": self.form,
            "noise": self.noise,
            "lp_path": path,
            "solver": used_solver,
            "canonical": self.form == "corrected",
            "T0": model.T0,
            "cycle_time": T,
            "accumulation_peak": float(peaks.max()) if peaks.size else 0.0,
            "time_in_region": tau.tolist(),
            "slowed_segments": int(np.count_nonzero(alpha > model.a_min * (1 + 1e-12))),
        }
        if self.margin:
            diagnostics["margin"] = self.margin
        return Schedule.from_alpha(alpha, problem.length, diagnostics=diagnostics)
