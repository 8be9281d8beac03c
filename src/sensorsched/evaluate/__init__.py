"""Evaluating a schedule on a problem: the time domain (:func:`simulate`; runs with faults or a
closed-loop policy: :func:`realise_runs`, :func:`simulate_runs`, :func:`simulate_policy`) and the exact
periodic steady state (:func:`steady_state`); a team that flies one-vehicle plans gets its own bounds from
it (:func:`bound_team`); a planning scheduler keeps the best of its own candidate and the baselines it
can build (:func:`baselines`, :func:`best_of`). The registered ``simulate`` and ``exact`` evaluators are built on these;
a scheduler may call them directly to score a candidate inside ``plan``."""

from .faulty import Run, realise_runs, simulate_policy, simulate_runs
from .periodic import PeriodicResult, Scored, baselines, best_of, pad_profile, point_separable, steady_state
from .simulate import (
           SimulationResult,
           WindowWarning,
           run_kernel,
           sample_instants,
           simulate,
           simulate_many,
           window_start,
)
from .team_bound import bound_team, team_bounds

__all__ = ["simulate", "simulate_many", "SimulationResult", "WindowWarning", "run_kernel", "sample_instants",
           "window_start", "steady_state", "PeriodicResult", "pad_profile", "Run", "realise_runs", "simulate_runs",
           "simulate_policy", "bound_team", "team_bounds", "Scored", "baselines", "best_of", "point_separable"]
