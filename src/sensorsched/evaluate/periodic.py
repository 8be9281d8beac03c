"""Exact periodic steady state of the Kalman filter for a schedule with a whole number of samples a cycle.

When the cycle time T is K sampling periods (K = T * rate whole), the sample positions repeat every
cycle: for a sampling phase phi (the time of the first sample after the vehicle passes theta = 0, in
[0, 1 / rate)) the observation pattern O_0, ..., O_{K-1} is the same in every cycle and the filter's
covariance converges to a K-periodic sequence. This module computes that sequence exactly.

Lifting (full W). Let X_n be the state at the first sample of cycle n, w_k ~ N(0, W dt) the increments
between samples (dt = 1 / rate) and H_k the rows of the points observed at sample k. Then
X_{n+1} = X_n + sum_k w_k and the cycle's stacked observations are Y_n = C X_n + v with
C = [H_0; ...; H_{K-1}] and v_k = H_k sum_{l<k} w_l + n_k, so the lifted noise covariances are

    Q = K dt W,    R_{kk'} = min(k, k') dt H_k W H_k'^T + delta_{kk'} diag(V_{O_k}),    S_k = k dt W H_k^T

(S = E[w v^T] couples process and measurement noise). The pre-update covariance P at the first sample
solves the filter DARE  P = P + Q - (P C^T + S)(C P C^T + R)^-1 (P C^T + S)^T, which is the control
DARE of ``control.dare(A^T, C^T, Q, R, S)`` with A = I. Propagating P through the cycle (update at
every sample, growth W dt between samples) gives every pre-update covariance of the cycle.

Diagonal W decouples into scalar periodic Riccati maps; their fixed points are computed in closed form
from the product of the determinant-one Mobius matrices U = [[1, 0], [1/V, 1]] (update) and
G = [[1, dt W], [0, 1]] (growth), rescaled after each product. The two paths agree (tested).

Worst case over phases, exactly. A sample at time t observes point i iff t lies in [t(start), t(end))
of one of its intervals, so the pattern changes only when phi crosses one of the phase events
t(boundary) mod dt. Between consecutive events it is constant, and at an event it equals the pattern
just after it, so the midpoints between consecutive (merged) events represent every pattern. Events
closer than 1e-9 dt are merged: patterns that exist only on narrower phase sets are artefacts of
rounding (for example a dwell of d / rate minus a few ulps).

Points with W_i = 0 are constants: observed ones have steady variance 0; never observed ones keep their
initial variance. A point with W_i > 0 never observed in a cycle makes every objective infinite.

Schedules whose T * rate is not whole are padded first (:func:`pad_profile`: the extra time on segments
outside every region, or, when those cannot take it, also on the others); the evaluator's rows say so
(``padded``, ``cycle_time``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..errors import EvaluationError
from ..interfaces import Objective
from ..kalman import update_diagonal, update_matrix
from ..profile import VelocityProfile, ceil_samples, is_whole, pad_to_whole
from ..scenario import Scenario
from .simulate import observation_mask

__all__ = ["PeriodicResult", "phase_patterns", "pad_profile", "steady_state", "cycle_covariances",
           "lifted_dare", "COND_LIMIT"]

#: Largest condition number of W (on the points that have process noise) the DARE path accepts.
COND_LIMIT = 1e12
#: Events closer than this fraction of a sampling period are merged.
_EVENT_TOL = 1e-9
#: Largest relative residual of the DARE solution (and of the cycle's periodicity) accepted.
_RESIDUAL_TOL = 1e-7


@dataclass(frozen=True, eq=False)
class PeriodicResult:
    """The exact periodic steady state of one schedule, over all distinct sampling phases.

    Attributes
    ----------
    values : (M,)
        Worst case over phases of the maximum over the cycle's pre-update instants, per objective.
    phase_values : (P, M)
        The same maximum for each distinct observation pattern.
    phases : (P,)
        A representative sampling phase (s, in [0, 1 / rate)) of each pattern.
    point_peaks : (P, N)
        Largest pre-update variance of each point over the cycle, per pattern: inf for a point with
        W_i > 0 the pattern never observes; on the DARE path NaN for the other points of such a pattern.
    unobserved : (P, N) bool
        Points with W_i > 0 that a pattern never observes.
    samples : int
        K, sampling periods per cycle.
    cycle_time : float
        T in s (the padded one when ``padded``).
    padded : bool
        Whether the schedule was padded to a whole number of sampling periods.
    method : str
        ``"mobius"`` (diagonal W) or ``"dare"`` (lifted DARE through control.dare).
    """

    values: np.ndarray
    phase_values: np.ndarray
    phases: np.ndarray
    point_peaks: np.ndarray
    unobserved: np.ndarray
    samples: int
    cycle_time: float
    padded: bool
    method: str


@contextlib.contextmanager
def _one_blas_thread() -> Iterator[None]:
    """Run BLAS single-threaded: the DARE's matrices are small, and a multi-threaded OpenBLAS makes
    their triangular solves ten times slower (more on a busy machine). No-op without threadpoolctl."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


# --- padding and phases ---------------------------------------------------------------------------
def pad_profile(scenario: Scenario, profile: VelocityProfile) -> tuple[VelocityProfile, bool]:
    """``profile`` padded to a whole number of sampling periods, on segments outside every region.

    When those segments cannot absorb the extra time within v_min (or there are none: every segment
    touches a region), they are slowed to v_min and the rest is spread uniformly over the other
    segments. That lengthens some dwells, so every dwell time the schedule guarantees still holds.

    Raises
    ------
    EvaluationError
        When the whole path at v_min cannot absorb the extra time.
    """
    if is_whole(profile.cycle_time, scenario.rate):
        return profile, False
    ov = scenario.segment_overlaps(profile.segments)
    free = np.bincount(ov.indices[ov.data > 0], minlength=profile.segments) == 0
    a_max = 1.0 / scenario.v_min
    target = float(ceil_samples(profile.cycle_time, scenario.rate)) / scenario.rate
    room = float(np.sum(np.maximum(a_max - profile.alpha[free], 0.0))) * profile.segment_length
    try:
        if room >= (target - profile.cycle_time) * (1 + 1e-9):
            return pad_to_whole(profile, scenario.rate, free, a_max)
        alpha = np.array(profile.alpha)
        alpha[free] = np.maximum(alpha[free], a_max)
        slowed = VelocityProfile(alpha, profile.length)
        if is_whole(slowed.cycle_time, scenario.rate):
            return slowed, True
        out, _ = pad_to_whole(slowed, scenario.rate, ~free, a_max)
        return out, True
    except ValueError as e:
        raise EvaluationError(f"exact evaluator: {e}") from None


def phase_patterns(scenario: Scenario, profile: VelocityProfile) -> tuple[np.ndarray, np.ndarray]:
    """Every distinct observation pattern of a cycle, with a representative phase.

    ``profile.cycle_time * rate`` must be whole (K samples a cycle).

    Returns
    -------
    phases : (P,) s, in [0, 1 / rate)
    observed : (P, K, N) bool, point i observed at sample k = 0 .. K-1 (at time phase + k / rate)
    """
    rate = scenario.rate
    dt = 1.0 / rate
    if not is_whole(profile.cycle_time, rate):
        raise EvaluationError(f"exact evaluator: a cycle of {profile.cycle_time:.12g} s is not a whole "
                              f"number of sampling periods at {rate:g} Hz (pad it first)")
    K = int(ceil_samples(profile.cycle_time, rate))
    bounds = [b for ivs in scenario.intervals for iv in ivs for b in (iv.start, iv.end)]
    if bounds:
        ev = np.sort(np.mod(profile.time_at(np.array(bounds, dtype=float)), dt))
        keep = np.concatenate([[True], np.diff(ev) > _EVENT_TOL * dt])
        ev = ev[keep]
        if ev.size > 1 and ev[0] + dt - ev[-1] <= _EVENT_TOL * dt:
            ev = ev[:-1]
        nxt = np.concatenate([ev[1:], [ev[0] + dt]])
        phases = np.mod(0.5 * (ev + nxt), dt)
    else:
        phases = np.array([0.5 * dt])
    times = phases[:, None] + np.arange(K)[None, :] * dt
    theta = profile.theta_at(times)
    observed = observation_mask(scenario.intervals, scenario.length, theta)
    flat = observed.reshape(observed.shape[0], -1)
    _, first = np.unique(np.packbits(flat, axis=1), axis=0, return_index=True)
    first = np.sort(first)
    return phases[first], observed[first]


# --- diagonal path: Mobius fixed points ---------------------------------------------------------------
def _mobius_fixed_points(observed: np.ndarray, W: np.ndarray, V: np.ndarray, dt: float) -> np.ndarray:
    """Pre-update variance at sample 0 of the periodic steady state, shape B + (N,); inf if unobserved.

    ``observed`` is B + (K, N); W, V are (N,). Points with W_i = 0 get 0 when observed, NaN otherwise.
    """
    shape = observed.shape[:-2] + observed.shape[-1:]
    m11, m12 = np.ones(shape), np.zeros(shape)
    m21, m22 = np.zeros(shape), np.ones(shape)
    g = dt * W
    inv_v = 1.0 / V
    for k in range(observed.shape[-2]):
        o = observed[..., k, :]
        m21 = np.where(o, m21 + m11 * inv_v, m21)
        m22 = np.where(o, m22 + m12 * inv_v, m22)
        m11 = m11 + g * m21
        m12 = m12 + g * m22
        s = np.maximum(np.maximum(np.abs(m11), np.abs(m12)), np.maximum(np.abs(m21), np.abs(m22)))
        m11, m12, m21, m22 = m11 / s, m12 / s, m21 / s, m22 / s
    a = m11 - m22
    root = np.sqrt(a * a + 4.0 * m12 * m21)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(a >= 0, (a + root) / (2.0 * m21), 2.0 * m12 / (root - a))
    seen = observed.any(axis=-2)
    lam = np.where(seen, lam, np.where(W > 0, np.inf, np.nan))
    return np.where(seen & (W == 0), 0.0, lam)


def _diagonal_cycle(observed: np.ndarray, W: np.ndarray, V: np.ndarray, dt: float,
                    P0: np.ndarray) -> np.ndarray:
    """Pre-update variances over the cycle, (P, K, N), for diagonal W."""
    var = _mobius_fixed_points(observed, W, V, dt)
    var = np.where(np.isnan(var), P0, var)
    P, K, N = observed.shape
    out = np.empty((P, K, N))
    with np.errstate(invalid="ignore"):  # unobserved points sit at inf and are never updated
        for k in range(K):
            out[:, k] = var
            var = update_diagonal(var, V, observed[:, k]) + dt * W
    return out


# --- full path: the lifted DARE ------------------------------------------------------------------
def lifted_dare(observed: np.ndarray, W: np.ndarray, V: np.ndarray, dt: float) -> np.ndarray:
    """Pre-update covariance at sample 0 of the periodic steady state through the lifted filter DARE.

    Parameters
    ----------
    observed : (K, N) bool
        The cycle's observation pattern; every point must be observed at least once.
    W : (N, N)
        Process noise covariance per second, positive definite (checked: condition number <= COND_LIMIT).
    V : (N,)
        Observation noise variances.
    dt : float
        Sampling period, s.

    Returns
    -------
    (N, N) covariance.

    Raises
    ------
    EvaluationError
        When W is too ill-conditioned, control.dare fails, or its solution does not satisfy the equation.
    """
    import control

    K, N = observed.shape
    W = 0.5 * (W + W.T)
    ev = np.linalg.eigvalsh(W)
    if ev[0] <= ev[-1] / COND_LIMIT:
        cond = np.inf if ev[0] <= 0 else ev[-1] / ev[0]
        raise EvaluationError(f"exact evaluator: W is singular or ill-conditioned (condition number "
                              f"{cond:.3g} > {COND_LIMIT:.0e}) on the points with process noise; "
                              "add a nugget to the process")
    ks, pts = np.nonzero(observed)
    m = ks.size
    C = np.zeros((m, N))
    C[np.arange(m), pts] = 1.0
    Q = K * dt * W
    R = np.minimum(ks[:, None], ks[None, :]) * dt * W[np.ix_(pts, pts)] + np.diag(V[pts])
    S = (ks[None, :] * dt) * W[:, pts]
    R = 0.5 * (R + R.T)
    try:
        X, L, _ = control.dare(np.eye(N), C.T, Q, R, S)
    except Exception as e:  # control raises ControlArgument, ValueError or LinAlgError
        detail = str(e).splitlines()[0] if str(e) else "no detail"
        raise EvaluationError(f"exact evaluator: the lifted DARE has no stabilising solution "
                              f"({type(e).__name__}: {detail})") from None
    X = 0.5 * (np.asarray(X) + np.asarray(X).T)
    PC = X @ C.T + S
    resid = Q - PC @ np.linalg.solve(C @ X @ C.T + R, PC.T)
    scale = max(float(np.abs(X).max()), float(np.abs(Q).max()))
    rel = float(np.abs(resid).max()) / scale
    if not np.all(np.isfinite(X)) or rel > _RESIDUAL_TOL or np.any(np.abs(L) >= 1):
        raise EvaluationError("exact evaluator: control.dare returned a solution that does not satisfy the "
                              f"lifted Riccati equation (relative residual {rel:.2e})")
    return X


def cycle_covariances(observed: np.ndarray, W: np.ndarray, V: np.ndarray, dt: float,
                      P0: np.ndarray | None = None) -> np.ndarray:
    """Pre-update covariances over one cycle of the periodic steady state, (K, N, N), full W.

    ``observed`` is (K, N); ``W`` (N, N); ``P0`` the initial covariance, (N,) or (N, N), used only for
    points with W_i = 0 that are never observed (their variance stays at P0_ii). Returns inf entries
    when a point with W_i > 0 is never observed.
    """
    K, N = observed.shape
    W = 0.5 * (np.asarray(W, dtype=float) + np.asarray(W, dtype=float).T)
    noisy = np.diag(W) > 0
    seen = observed.any(axis=0)
    if np.any(noisy & ~seen):
        return np.full((K, N, N), np.inf)
    P = np.zeros((N, N))
    if P0 is not None:
        p0 = np.diag(P0) if np.ndim(P0) == 2 else np.asarray(P0, dtype=float)
        lost = ~noisy & ~seen
        P[lost, lost] = p0[lost]
    act = np.flatnonzero(noisy)
    if act.size:
        P[np.ix_(act, act)] = lifted_dare(observed[:, act], W[np.ix_(act, act)], V[act], dt)
    out = np.empty((K, N, N))
    cov = P[None].copy()
    Vb = V[None, :]
    for k in range(K):
        out[k] = cov[0]
        update_matrix(cov, Vb, observed[None, k])
        cov += dt * W
    scale = max(float(np.abs(out[0]).max()), 1e-300)
    if np.abs(cov[0] - out[0]).max() > 1e-6 * scale:
        gap = np.abs(cov[0] - out[0]).max() / scale
        raise EvaluationError("exact evaluator: the DARE solution is not periodic over the cycle "
                              f"(mismatch {gap:.2e}); W may be too ill-conditioned")
    return out


# --- the evaluator ------------------------------------------------------------------------------------
def steady_state(
    scenario: Scenario,
    profile: VelocityProfile,
    objectives: Sequence[Objective],
    *,
    initial_covariance: np.ndarray | None = None,
    method: Literal["auto", "mobius", "dare"] = "auto",
) -> PeriodicResult:
    """Exact periodic steady state of ``profile`` on ``scenario``, worst case over every sampling phase.

    Parameters
    ----------
    scenario : Scenario
    profile : VelocityProfile
        Padded to a whole number of sampling periods first when needed.
    objectives : M objectives
        Each is evaluated at every pre-update instant of the cycle; the figure is the maximum.
    initial_covariance : (N,) or (N, N), optional
        Only used for points with W_i = 0 that are never observed; default diag(V).
    method : {"auto", "mobius", "dare"}
        ``auto``: closed-form Mobius fixed points for diagonal W, the lifted DARE otherwise. ``dare``
        forces the DARE (also for diagonal W); ``mobius`` needs diagonal W.
    """
    prof, padded = pad_profile(scenario, profile)
    phases, observed = phase_patterns(scenario, prof)
    P, K, N = observed.shape
    dt = 1.0 / scenario.rate
    V = scenario.V
    P0 = scenario.V if initial_covariance is None else np.asarray(initial_covariance, dtype=float)
    p0 = np.diag(P0) if P0.ndim == 2 else P0
    if method == "auto":
        method = "mobius" if scenario.diagonal else "dare"
    if method == "mobius" and not scenario.diagonal:
        raise EvaluationError("exact evaluator: the Mobius path needs a diagonal W")
    w = scenario.W_diag
    unobserved = (w > 0) & ~observed.any(axis=1)
    M = len(objectives)
    vals = np.empty((P, M))
    peaks = np.empty((P, N))
    if method == "mobius":
        var = _diagonal_cycle(observed, w, V, dt, p0)
        for j, o in enumerate(objectives):
            vals[:, j] = np.max(o.of_diagonal(var), axis=1)
        peaks[:] = var.max(axis=1)
    else:
        Wm = scenario.W_matrix
        with _one_blas_thread():
            for p in range(P):
                if unobserved[p].any():
                    vals[p], peaks[p] = np.inf, np.where(unobserved[p], np.inf, np.nan)
                    continue
                cov = cycle_covariances(observed[p], Wm, V, dt, P0)
                for j, o in enumerate(objectives):
                    vals[p, j] = np.max(o.of_matrix(cov))
                peaks[p] = np.diagonal(cov, axis1=-2, axis2=-1).max(axis=0)
    bad = unobserved.any(axis=1)
    vals[bad] = np.inf
    peaks = np.where(unobserved, np.inf, peaks)
    return PeriodicResult(vals.max(axis=0), vals, phases, peaks, unobserved, K, prof.cycle_time, padded,
                          method)


def _exact_eval(scenario: Scenario, schedule: Any, spec: Any, objectives: list[Objective],
                P0: np.ndarray) -> list[tuple[Any, int, float, dict]]:
    """The ``exact`` evaluator of trial.py: one row per objective, no initial position."""
    res = steady_state(scenario, schedule.profile, objectives, initial_covariance=P0)
    return [(None, m, float(res.values[m]), {"cycle_time": res.cycle_time, "padded": bool(res.padded)})
            for m in range(len(objectives))]


def _register() -> None:
    from ..trial import register_evaluator

    register_evaluator("exact", _exact_eval)


_register()
