"""Exact periodic steady state of the Kalman filter for a schedule with a whole number of samples a cycle.

When the cycle time T is K sampling periods (K = T * rate whole), the sample positions repeat every
cycle, so for each sampling phase the observation pattern is the same in every cycle and the filter's
covariance converges to a K-periodic sequence. This package computes that sequence exactly, and its
worst case over every sampling phase (:func:`steady_state`). One concept a module:

- :mod:`.phases`: padding to whole sampling periods, phase events, the sparse observation patterns;
- :mod:`.dominance`: which distinct patterns need solving (a pattern with more observations is never
  worse), and the worst case over them;
- :mod:`.rules`: how an objective acts on a block-diagonal covariance (max, sum or neither), probed on
  random matrices;
- :mod:`.lifted`: the lifted DARE of a cycle with a full W, solved by doubling, and the covariances at
  any instant of the cycle;
- :mod:`.blocks`: the full-W path, block by block of correlated points;
- :mod:`.diagonal`: the diagonal-W path, closed-form Mobius fixed points per (pattern, point);
- :mod:`.steady`: :class:`PeriodicResult` and :func:`steady_state`, which put them together;
- :mod:`.choose`: the baselines a scheduler can build (constant speed, knockdown) and the best of
  several schedules as :func:`steady_state` measures them.

The registered ``exact`` evaluator (built-in plugin ``sensorsched_evaluators``) is built on
:func:`steady_state`.
"""

from __future__ import annotations

from .choose import Scored, baselines, best_of
from .lifted import COND_LIMIT, cycle_covariances, lifted_dare, solve_lifted
from .phases import pad_profile, phase_patterns
from .steady import PeriodicResult, point_separable, steady_state

__all__ = ["PeriodicResult", "phase_patterns", "pad_profile", "steady_state", "cycle_covariances",
           "lifted_dare", "solve_lifted", "COND_LIMIT", "Scored", "baselines", "best_of",
           "point_separable"]
