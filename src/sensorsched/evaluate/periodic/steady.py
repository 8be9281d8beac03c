"""The exact periodic steady state of one schedule: worst case over every sampling phase.

The schedule is padded to a whole number K of sampling periods (:func:`.phases.pad_profile`), its
distinct observation patterns over the sampling phases are found (:mod:`.phases`), those that no
neighbour dominates are solved (:mod:`.dominance`), by closed-form Mobius fixed points for a diagonal W
(:mod:`.diagonal`) or by the lifted DARE per block of correlated points (:mod:`.blocks`,
:mod:`.lifted`), and each objective's worst case over the phases is reported (:class:`PeriodicResult`).

A point with W_i > 0 that a pattern never observes makes that pattern's objectives infinite (its
variance grows without bound); the other points keep their finite steady state (the marginal filter
of the observed points). A point with W_i = 0 is 0 in the steady state once observed, else keeps its
initial variance. A padded schedule says so (``padded``, ``cycle_time``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ...errors import EvaluationError
from ...interfaces import Objective
from ...problem import Problem
from ...schedule import Schedule
from ...trajectory import Motion
from .blocks import _dare_values
from .diagonal import _mobius_values
from .dominance import _Context, _undominated
from .drift import _drift_values
from .lifted import _one_blas_thread
from .phases import _distinct, _pattern_set, _team_pattern_set, pad_profile, pad_team
from .rules import _rule

__all__ = ["PeriodicResult", "steady_state", "point_separable"]

#: A diagonal drift is solved block by block (:mod:`.blocks`) while 2 max|a_i| T stays below this (the
#: gains of that form grow like e^{|a| T}); beyond it, by the general lifted path (:mod:`.drift`).
_DRIFT_SPAN = 600.0


@dataclass(frozen=True, eq=False)
class PeriodicResult:
    """The exact periodic steady state of one schedule, worst case over all sampling phases.

    Attributes
    ----------
    values : (M,)
        Worst case over phases of the maximum over the cycle's pre-update instants, per objective.
    point_peaks : (N,)
        Worst case over phases of each point's largest pre-update variance over the cycle (inf for a
        point with W_i > 0 that some phase never observes).
    unobserved : (N,) bool
        Points with W_i > 0 that some phase never observes.
    samples : int
        K, sampling periods per cycle.
    cycle_time : float
        T in s (the padded one when ``padded``).
    padded : bool
        Whether the schedule was padded to a whole number of sampling periods.
    method : str
        ``"mobius"`` (diagonal W), ``"dare"`` (lifted DARE, solved by doubling) or ``"drift-dare"`` (a drift A
        with a full W or A: the lifted periodic Riccati equation through control.dare).
    worst_phases : (M,)
        A sampling phase (s, in [0, 1 / rate)) that attains each objective's worst case.
    patterns : int
        Number of distinct observation patterns over the phases.
    solved : int
        Number of (block, pattern) steady states computed (fewer than patterns x blocks thanks to
        dominance and blocks).
    phases, phase_values, phase_peaks : (P,), (P, M), (P, N) or None
        With ``patterns="all"``: a representative phase of each distinct pattern, its values and its
        points' peaks. None otherwise.
    """

    values: np.ndarray
    point_peaks: np.ndarray
    unobserved: np.ndarray
    samples: int
    cycle_time: float
    padded: bool
    method: str
    worst_phases: np.ndarray
    patterns: int
    solved: int
    phases: np.ndarray | None = None
    phase_values: np.ndarray | None = None
    phase_peaks: np.ndarray | None = None


def steady_state(
    problem: Problem,
    profile: Motion | Schedule,
    objectives: Sequence[Objective],
    *,
    initial_covariance: np.ndarray | None = None,
    method: Literal["auto", "mobius", "dare"] = "auto",
    patterns: Literal["worst", "all"] = "worst",
) -> PeriodicResult:
    """Exact periodic steady state of ``profile`` on ``problem``, worst case over every sampling phase.

    Parameters
    ----------
    problem : Problem
    profile : VelocityProfile, Trajectory or Schedule
        Padded to a whole number of sampling periods first when needed. A team's schedule: every vehicle
        is padded on its own, and the team's cycle is the least common multiple of theirs (refused above
        :data:`sensorsched.team.MAX_TEAM_SAMPLES` samples); the worst case is over the common phase.
    objectives : M objectives
        Each is evaluated at the cycle's pre-update instants (those with an observation, for a monotone
        objective); the figure is the maximum.
    initial_covariance : (N,) or (N, N), optional
        Only used for points with W_i = 0 that are never observed; default diag(V).
    method : {"auto", "mobius", "dare"}
        ``auto``: closed-form Mobius fixed points for diagonal W, the lifted DARE otherwise. ``dare``
        forces the DARE (also for diagonal W); ``mobius`` needs diagonal W.
    patterns : {"worst", "all"}
        ``worst`` (default) solves only the patterns no neighbouring pattern dominates (all of them for a
        non-monotone objective), which gives the same worst case and point peaks; ``all`` solves every
        distinct pattern and reports each one (``phases``, ``phase_values``, ``phase_peaks``).
    """
    if patterns not in ("worst", "all"):
        raise ValueError(f"patterns must be 'worst' or 'all', got {patterns!r}")
    if isinstance(profile, Schedule) and profile.policy is not None:
        raise EvaluationError("exact evaluator: a closed-loop policy has no periodic steady state to solve for; "
                              "evaluate it in the time domain (method: simulate)")
    team = profile.plans() if isinstance(profile, Schedule) else None
    if team is not None and len(team) > 1:
        assert isinstance(profile, Schedule)  # team is None for a bare motion
        plans, K_team, padded = pad_team(problem, profile)
        pat = _team_pattern_set(problem, plans, K_team)
        cycle_time = K_team / problem.rate
    else:
        motion = (profile.flown if isinstance(profile, Schedule) else profile)
        prof, padded = pad_profile(problem, motion)
        pat = _pattern_set(problem, prof)
        cycle_time = prof.cycle_time
    K, N = pat.K, pat.N
    dt = 1.0 / problem.rate
    V = problem.V
    P0 = problem.V if initial_covariance is None else np.asarray(initial_covariance, dtype=float)
    p0 = np.diag(P0) if P0.ndim == 2 else P0
    if method == "auto":
        method = "mobius" if problem.diagonal else "dare"
    if method == "mobius" and not problem.diagonal:
        raise EvaluationError("exact evaluator: the Mobius path needs a diagonal W")
    if method not in ("mobius", "dare"):
        raise ValueError(f"unknown method {method!r}")
    w = problem.W_diag
    noisy = w > 0
    drift = None if problem.random_walk else problem.A_diag
    lost = noisy if drift is None else noisy & (drift >= 0)  # points that never forget
    codes = [pat.codes(p) for p in range(pat.phases.size)]
    ids, first = _distinct(codes)
    dcodes = [codes[p] for p in first]
    Q = len(first)
    seen = np.zeros((Q, N), dtype=bool)
    for q, c in enumerate(dcodes):
        seen[q, c % N] = True
    unobserved_q = lost[None, :] & ~seen
    bad_q = np.asarray(unobserved_q.any(axis=1), dtype=bool)
    everything = patterns == "all" or any(not o.monotone for o in objectives)
    need_q = np.ones(Q, dtype=bool) if everything else _undominated(ids, dcodes, K, N)
    # covariances only grow between observations without a drift, for a diagonal W (every variance does),
    # and with one drift for every point (see .blocks)
    between = drift is None or problem.diagonal or bool(np.all(drift == drift[0]))
    ctx = _Context(pat, ids, first, dcodes, need_q, seen, bad_q, noisy, p0, V, dt, everything, between)
    used: str = method
    if method == "mobius" and (drift is None or problem.drift_diagonal):
        values, worst_q, vals_q, peaks_q, point_peaks, solved = _mobius_values(ctx, w, objectives, drift)
    elif drift is not None and problem.drift_diagonal and 2.0 * float(np.abs(drift).max()) * cycle_time <= _DRIFT_SPAN:
        with _one_blas_thread():
            values, worst_q, vals_q, peaks_q, point_peaks, solved = _dare_values(
                ctx, problem.W_matrix, objectives, patterns == "all", drift)
        used = "drift-dare"
    elif not problem.random_walk:
        assert problem.A is not None
        with _one_blas_thread():
            values, worst_q, vals_q, peaks_q, point_peaks, solved = _drift_values(
                ctx, problem.W_matrix, problem.A, objectives, patterns == "all", problem._cached)
        used = "drift-dare"
    else:
        with _one_blas_thread():
            values, worst_q, vals_q, peaks_q, point_peaks, solved = _dare_values(ctx, problem.W_matrix, objectives,
                                                                                 patterns == "all")
    unobserved = np.asarray(unobserved_q.any(axis=0), dtype=bool)
    point_peaks = np.where(unobserved, np.inf, point_peaks)
    extra: dict[str, Any] = {}
    if patterns == "all":
        assert peaks_q is not None  # every solver computes the per-pattern peaks when asked for all patterns
        extra = {"phases": pat.phases[first], "phase_values": vals_q,
                 "phase_peaks": np.where(unobserved_q, np.inf, peaks_q)}
    worst = np.array([pat.phases[first[int(q)]] for q in worst_q])
    return PeriodicResult(np.asarray(values, dtype=float), point_peaks, unobserved, K, cycle_time, padded,
                          used, worst, Q, solved, **extra)


def point_separable(problem: Problem, objective: Objective) -> bool:
    """Whether the exact worst case of ``objective`` on ``problem`` is the objective of the points' own worst
    peaks (each point's worst case over the sampling phases on its own, :attr:`PeriodicResult.point_peaks`):
    a diagonal W with a diagonal drift (every point is its own scalar filter) and a monotone objective that
    is the maximum over points (the spectral radius). Then the worst case of every point can be computed
    from that point alone, and the phases that are worst for different points need not coincide."""
    return bool(problem.diagonal and problem.drift_diagonal and objective.monotone
                and _rule(objective, diagonal=True) == "max")
