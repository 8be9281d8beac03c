"""Time-domain evaluation: the Kalman covariance along a run, sampled at t_k = k / rate.

A point is observed at t_k exactly when theta(t_k) lies in one of its sensing intervals [start, end), a
sample within 1e-9 sampling periods of a boundary crossing counting as at the crossing (the tie rule of
:mod:`sensorsched.intervals`: the position is taken at t_k + :func:`~sensorsched.intervals.tie_shift`).
Between samples the covariance grows by W dt; at each sample it takes the Riccati update. The
steady-state figure of an objective is its maximum over the pre-update instants t_k in the closed
window [duration - window, duration]; it is infinite when some point with W_i > 0 is not observed at
any sample instant of that window (its variance then grows without bound when T * rate is whole).

The kernel works on a batch: B runs (initial positions, trials) advance together, one numpy step per
sample instant, so the Python overhead is per sample, not per run or per point.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np

from ..discretise import exprel
from ..discretise import step as discrete_step
from ..interfaces import Objective
from ..intervals import observation_mask, tie_shift
from ..kalman import update_diagonal_quiet, update_matrix
from ..problem import Problem
from ..schedule import Schedule
from ..team import DEFAULT_TEAM_START, start_positions
from ..trajectory import Motion

__all__ = ["SimulationResult", "simulate", "sample_instants", "observation_mask", "run_kernel", "WindowWarning",
           "observations"]

_TOL = 1e-9


class WindowWarning(UserWarning):
    """The steady-state window holds fewer than two cycles."""


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Outcome of a batch of B runs evaluated under M objectives.

    Attributes
    ----------
    values : (B, M)
        Maximum of each objective over the pre-update instants of the window (inf when a point went
        unobserved in the window).
    mean_values : (B, M)
        Mean of each objective over the same instants (inf likewise).
    point_peaks : (B, N)
        Largest pre-update variance of each point in the window.
    missed : (B, N) bool
        Points with W_i > 0 not observed at any sample instant of the window.
    times : (K,)
        Sample instants t_k in s.
    series : (B, K, M) or None
        Pre-update objective at every sample instant (when asked for).
    series_post : (B, K, M) or None
        Post-update objective at every sample instant (when asked for).
    time_average : (B, M) or None
        Time average of each objective over the continuous window [duration - window, duration]
        (inf likewise); see :func:`run_kernel` for the quadrature. Equals ``values`` when the window
        has zero length.
    """

    values: np.ndarray
    mean_values: np.ndarray
    point_peaks: np.ndarray
    missed: np.ndarray
    times: np.ndarray
    series: np.ndarray | None = None
    series_post: np.ndarray | None = None
    time_average: np.ndarray | None = None


def sample_instants(duration: float, rate: float) -> np.ndarray:
    """t_k = k / rate for k = 0 .. floor(duration * rate) (with a 1e-9 tolerance); shape (K,)."""
    k_max = int(np.floor(duration * rate * (1 + _TOL) + _TOL))
    return np.arange(k_max + 1) / rate


def window_start(duration: float, window: float, rate: float) -> int:
    """Index of the first sample instant in [duration - window, duration]."""
    return max(int(np.ceil((duration - window) * rate * (1 - _TOL) - _TOL)), 0)


def run_kernel(
    W: np.ndarray,
    V: np.ndarray,
    P0: np.ndarray,
    observed: np.ndarray,
    rate: float,
    k0: int,
    objectives: Sequence[Objective],
    *,
    series: bool = False,
    span: tuple[float, float] | None = None,
    A: np.ndarray | None = None,
) -> SimulationResult:
    """Advance B covariances through K sample instants.

    With a drift ``A`` the covariance between samples follows Sigma(s) = Phi(s) Sigma+ Phi(s)' + Q(s)
    (:mod:`sensorsched.discretise`) instead of Sigma+ + s W, and only points whose own dynamics are not
    stable (A_ii >= 0, W_ii > 0) make the values infinite when never observed in the window: a stable
    point forgets towards its stationary variance.

    The time average integrates each objective over the window ``span`` = (t_a, t_b) in s (default
    (t_k0, t_K-1)) and divides by its length. Between sample instants t_k and t_k+1 the covariance is
    Sigma+_k + s W, s in [0, 1 / rate); each such interval, cut to the span, is integrated by Simpson's
    rule (post-update value, mid-interval value, pre-update value). Exactness: the trace is affine in s
    and is integrated exactly (Simpson is then the trapezoid rule, mean of (post + pre-next) / 2); the
    spectral radius of a diagonal covariance is max_i of affine functions, exact on every interval where
    the maximising point does not change; log-det and the spectral radius of a full covariance (where
    its largest eigenvalue is simple) are smooth in s, with an O(dt^5) error per interval. Cost: the
    diagonal path evaluates the window's intervals in batches of a few hundred; the matrix path
    evaluates three stacked covariances per instant of the window.

    Parameters
    ----------
    W : (B, N) variances per second, or (B, N, N) covariance per second
    V : (B, N) observation noise variances
    P0 : (B, N) or (B, N, N) covariance at t_0 (before the first update)
    observed : (B, K, N) bool, which point is observed at which instant, or int: how many observations
        of it (a team: several vehicles may see one point at the same instant)
    rate : sampling rate in Hz
    k0 : first instant of the steady-state window
    objectives : M objectives
    span : (t_a, t_b), the window of the time average in s (t_a <= t_k0, t_b >= t_K-1)
    A : None, (B, N) diagonal drift or (B, N, N) drift per second (a full A needs a full W)
    """
    B, K, N = observed.shape
    full = W.ndim == 3
    flow = None if A is None else _Flow(W, A, full)
    repeats = 1 if observed.dtype == bool or observed.size == 0 else max(int(observed.max()), 1)
    dt = 1.0 / rate
    M = len(objectives)
    peak = np.full((B, M), -np.inf)
    total = np.zeros((B, M))
    ser = np.empty((B, K, M)) if series else None
    ser_post = np.empty((B, K, M)) if series else None

    # The diagonal path keeps variances point-major, (N, B): objectives reduce over the points of a
    # (B, N) view whose point axis is the outer one in memory, which numpy does as N - 1 vector
    # operations over B instead of B short reductions (30 times faster at N = 6).
    def objective_values() -> np.ndarray:
        if not M:
            return np.empty((B, 0))
        return np.stack([o.of_matrix(cov) if full else o.of_diagonal(var.T) for o in objectives], -1)

    t_a, t_b = span if span is not None else (k0 * dt, (K - 1) * dt)
    if full:
        cov = np.array(np.broadcast_to(P0, (B, N, N)), dtype=float)
        step = W * dt
        obs_k = np.moveaxis(observed, 1, 0)  # (K, B, N) view
        simpson = _Simpson(W, objectives, True, B, flow)
        point_peak = np.zeros((B, N))
    else:
        var = np.array(np.broadcast_to(P0, (B, N)).T, dtype=float, order="C")  # (N, B)
        Wt = np.ascontiguousarray(np.broadcast_to(W, (B, N)).T)
        Vt = np.ascontiguousarray(np.broadcast_to(V, (B, N)).T)
        step = Wt * dt
        obs_k = np.ascontiguousarray(np.transpose(observed, (1, 2, 0)))  # (K, N, B)
        simpson = _Simpson(Wt, objectives, False, B, flow)
        point_peak = np.zeros((N, B))
    # one errstate around the loop (not one per update): near the float limits the updates take their
    # stable forms (sensorsched.kalman), and the warnings of the direct forms are not news
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        for k in range(K):
            if k:
                if flow is not None:
                    if full:
                        cov = flow.advance(cov, dt)
                    else:
                        var = flow.advance(var, dt)
                elif full:
                    cov += step
                else:
                    var += step
            if k >= k0 or series:
                vals = objective_values()
                if k >= k0:
                    np.maximum(peak, vals, out=peak)
                    total += vals
                    np.maximum(point_peak, np.diagonal(cov, axis1=-2, axis2=-1) if full else var, out=point_peak)
                if ser is not None:
                    ser[:, k] = vals
            if repeats == 1:
                if full:
                    update_matrix(cov, V, obs_k[k])
                else:
                    var = update_diagonal_quiet(var, Vt, obs_k[k])
            else:  # a point seen by several vehicles at one instant: one update per observation
                for r in range(repeats):
                    if full:
                        update_matrix(cov, V, obs_k[k] > r)
                    else:
                        var = update_diagonal_quiet(var, Vt, obs_k[k] > r)
            if ser_post is not None:
                ser_post[:, k] = objective_values()
            # [t_k, t_k+1] cut to the span; there the covariance is Sigma+_k + s W
            lo, hi = max(k * dt, t_a), min((k + 1) * dt, t_b)
            if hi - lo > 1e-12 * dt:
                simpson.add(cov if full else var, lo - k * dt, hi - k * dt)
    point_peaks = point_peak if full else point_peak.T
    w_diag = np.diagonal(W, axis1=-2, axis2=-1) if full else W
    lost = w_diag > 0 if flow is None else (w_diag > 0) & (flow.own >= 0)  # points that never forget
    missed = lost & ~observed[:, k0:, :].any(axis=1)
    bad = missed.any(axis=1)
    peak[bad] = np.inf
    mean = total / max(K - k0, 1)
    mean[bad] = np.inf
    point_peaks = np.where(missed, np.inf, point_peaks)
    avg = simpson.total() / (t_b - t_a) if t_b - t_a > 1e-12 * dt else peak.copy()
    avg[bad] = np.inf
    return SimulationResult(peak, mean, point_peaks, missed, np.arange(K) / rate, ser, ser_post, avg)


class _Simpson:
    """Simpson's rule for the integral of each objective of Sigma+ + s W over pieces [s0, s1] of intervals.

    Diagonal variances come point-major, (N, B), with W likewise; they are buffered and evaluated in
    batches (one objective call per batch). Full covariances are evaluated at once, the three nodes
    stacked into one call.
    """

    #: most buffered pieces, and most floats of the (pieces, 3, B, N) node array of one batch: large
    #: enough to amortise the objective calls, small enough to stay in cache (256 pieces of a
    #: 10000-run batch allocated 0.7 GB and ran 2.4 times slower)
    BATCH = 256
    BATCH_FLOATS = 250_000

    def __init__(self, W: np.ndarray, objectives: Sequence[Objective], full: bool, B: int,
                 flow: _Flow | None = None):
        self.W, self.objectives, self.full, self.flow = W, list(objectives), full, flow
        self.batch = max(1, min(self.BATCH, self.BATCH_FLOATS // max(3 * W.size, 1)))
        self.sum = np.zeros((B, len(self.objectives)))
        self.var: list[np.ndarray] = []
        self.nodes: list[tuple[float, float, float]] = []

    def add(self, state: np.ndarray, s0: float, s1: float) -> None:
        """One piece: post-update ``state`` (N, B) variances or (B, N, N), offsets s0 < s1 in s."""
        if not self.objectives:
            return
        if self.flow is not None:  # with a drift the nodes are Phi(s) state Phi(s)' + Q(s), evaluated at once
            nodes = [self.flow.advance(state, x) if x > 0 else state for x in (s0, 0.5 * (s0 + s1), s1)]
            if self.full:
                f = np.stack([np.stack([o.of_matrix(n) for o in self.objectives], -1) for n in nodes])
            else:
                f = np.stack([np.stack([o.of_diagonal(n.T) for o in self.objectives], -1) for n in nodes])
            self.sum += (f[0] + 4.0 * f[1] + f[2]) * ((s1 - s0) / 6.0)
            return
        if self.full:
            grow = np.array([s0, 0.5 * (s0 + s1), s1])[:, None, None, None]
            f = np.stack([o.of_matrix(state[None] + grow * self.W[None]) for o in self.objectives], -1)
            self.sum += (f[0] + 4.0 * f[1] + f[2]) * ((s1 - s0) / 6.0)
            return
        self.var.append(state.copy())
        self.nodes.append((s0, 0.5 * (s0 + s1), s1))
        if len(self.var) >= self.batch:
            self._flush()

    def _flush(self) -> None:
        if not self.var:
            return
        s = np.array(self.nodes)  # (n, 3)
        grown = np.stack(self.var)[:, None] + s[:, :, None, None] * self.W[None, None]  # (n, 3, N, B)
        view = np.swapaxes(grown, -1, -2)  # (n, 3, B, N)
        f = np.stack([o.of_diagonal(view) for o in self.objectives], -1)  # (n, 3, B, M)
        h = (s[:, 2] - s[:, 0]) / 6.0
        # add piece by piece: a reduction over axis 0 would sum pairwise or sequentially depending on the
        # batch size B, and results must not depend on how many runs share a batch
        for piece in (f[:, 0] + 4.0 * f[:, 1] + f[:, 2]) * h[:, None, None]:
            self.sum += piece
        self.var, self.nodes = [], []

    def total(self) -> np.ndarray:
        """The integrals, (B, M), in objective units times s."""
        self._flush()
        return self.sum.copy()


class _Flow:
    """The covariance flow between samples with a drift A, for a batch, in the kernel's layout.

    Diagonal path: variances point-major (N, B), A (B, N) diagonal, and Sigma(s) = e^{2 a s} Sigma +
    W s exprel(2 a s). Matrix path: (B, N, N); for a diagonal A, Sigma(s)_ij = e^{(a_i + a_j) s} Sigma_ij
    + Q_ij(s); for a full A, Phi(s) Sigma Phi(s)' + Q(s) by Van Loan. Steps are kept per offset s.
    """

    def __init__(self, W: np.ndarray, A: np.ndarray, full: bool):
        self.full = full
        B = W.shape[0]
        self.a_full = A.ndim == 3
        self.A = np.asarray(A, dtype=float)
        self.W = np.asarray(W, dtype=float)
        a = np.diagonal(self.A, axis1=-2, axis2=-1) if self.a_full else self.A
        self.own = a  # (B, N): each point's own rate
        if not full:
            self.at = np.ascontiguousarray(a.T)  # (N, B)
            self.Wt = np.ascontiguousarray(np.broadcast_to(W, (B, W.shape[-1])).T)
        self._cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def _step(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        if s not in self._cache:
            if not self.full:
                x = 2.0 * self.at * s
                self._cache[s] = (np.exp(x), self.Wt * s * exprel(x))
            elif not self.a_full:
                x = (self.own[:, :, None] + self.own[:, None, :]) * s
                Q = self.W * s * exprel(x)
                self._cache[s] = (np.exp(x), 0.5 * (Q + np.swapaxes(Q, -1, -2)))
            else:
                steps = [discrete_step(self.A[b], self.W[b], s) for b in range(self.A.shape[0])]
                self._cache[s] = (np.stack([st.phi for st in steps]), np.stack([st.q for st in steps]))
        return self._cache[s]

    def advance(self, state: np.ndarray, s: float) -> np.ndarray:
        """The state ``s`` seconds on (a new array)."""
        m, q = self._step(float(s))
        if self.full and self.a_full:
            out = m @ state @ np.swapaxes(m, -1, -2) + q
            return 0.5 * (out + np.swapaxes(out, -1, -2))
        return m * state + q


def simulate(
    problem: Problem,
    profile: Motion | Schedule,
    *,
    initial_positions: Sequence[float] | np.ndarray,
    duration: float,
    window: float,
    objectives: Sequence[Objective],
    initial_covariance: np.ndarray | None = None,
    series: bool = False,
    team_start: str = DEFAULT_TEAM_START,
) -> SimulationResult:
    """Simulate ``profile`` (a planned profile, a flown trajectory, or a schedule: a team's too) on
    ``problem`` from each initial arc position theta(0) (m).

    ``initial_covariance`` is (N,) variances or (N, N); default diag(V). The matrix path runs when W
    or the initial covariance is a full matrix. ``team_start`` says where a team's vehicles start
    (:func:`sensorsched.team.start_positions`). Returns a batch over the initial positions.
    """
    if window > duration or window < 0:
        raise ValueError(f"window {window} s must lie within the run of {duration} s")
    theta0 = np.atleast_1d(np.asarray(initial_positions, dtype=float))
    times = sample_instants(duration, problem.rate)
    k0 = window_start(duration, window, problem.rate)
    if window < 2 * profile.cycle_time:
        warnings.warn(
            f"the steady-state window of {window:g} s holds fewer than two cycles of {profile.cycle_time:.4g} s",
            WindowWarning,
            stacklevel=2,
        )
    B = theta0.size
    P0 = problem.V if initial_covariance is None else np.asarray(initial_covariance, dtype=float)
    if isinstance(profile, Schedule) and profile.policy is not None:
        raise ValueError("a closed-loop policy is flown step by step: sensorsched.evaluate.faulty.simulate_policy")
    kind = _kind(problem, P0)
    observed = observations(problem, profile, theta0, times, team_start)
    W, V, P, A = _inputs(problem, P0, kind, B)
    return run_kernel(W, V, P, observed, problem.rate, k0, objectives, series=series,
                      span=(duration - window, duration), A=A)


def observations(problem: Problem, flown: Motion | Schedule, theta0: np.ndarray, times: np.ndarray,
                 team_start: str = DEFAULT_TEAM_START) -> np.ndarray:
    """Which point is observed at which sample, from each initial position: (B, K, N).

    ``flown`` is one vehicle's motion, or a schedule (a team: every vehicle starts where ``team_start``
    puts it, :func:`sensorsched.team.start_positions`, and the counts of the vehicles that see a point
    add up). Bool for one vehicle, int for a team. ``times`` are the sample instants t_k; each is decided
    by the tie rule (the position at t_k + :func:`sensorsched.intervals.tie_shift`).
    """
    plans = flown.plans() if isinstance(flown, Schedule) else None
    at = times + tie_shift(problem.rate)  # the tie rule
    if plans is None or len(plans) == 1:
        motion = flown.flown if isinstance(flown, Schedule) else flown
        return observation_mask(problem.intervals, problem.length, motion.positions(theta0, at))
    assert isinstance(flown, Schedule)
    out = np.zeros((theta0.size, times.size, problem.N), dtype=np.int64)
    for v, (plan, start) in enumerate(zip(plans, start_positions(problem, flown, theta0, team_start), strict=True)):
        L = problem.vehicles[v].length
        out += observation_mask(problem.intervals_of(v), L, plan.flown.positions(start, at))
    return out


def _kind(problem: Problem, P0: np.ndarray) -> tuple[bool, str]:
    """Whether the matrix path is needed, and the drift: ``none``, ``diagonal`` or ``full``."""
    drift = "none" if problem.random_walk else ("diagonal" if problem.drift_diagonal else "full")
    return (not problem.diagonal or P0.ndim == 2 or drift == "full"), drift


def _inputs(problem: Problem, P0: np.ndarray, kind: tuple[bool, str],
            B: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """W, V, P0 and A of one case broadcast over B runs, in the kernel's shapes (A None for no drift)."""
    full, drift = kind
    n = problem.N
    if full:
        W = np.broadcast_to(problem.W_matrix, (B, n, n))
        P = np.broadcast_to(np.diag(P0) if P0.ndim == 1 else P0, (B, n, n))
    else:
        W = np.broadcast_to(problem.W_diag, (B, n))
        P = np.broadcast_to(P0, (B, n))
    A: np.ndarray | None = None
    if drift == "diagonal":
        A = np.broadcast_to(problem.A_diag, (B, n))
    elif drift == "full":
        assert problem.A is not None
        A = np.broadcast_to(problem.A, (B, n, n))
    return W, np.broadcast_to(problem.V, (B, n)), P, A


def _slice(res: SimulationResult, a: int, b: int) -> SimulationResult:
    def s(x: np.ndarray | None) -> np.ndarray | None:
        return None if x is None else x[a:b]

    return SimulationResult(res.values[a:b], res.mean_values[a:b], res.point_peaks[a:b], res.missed[a:b],
                            res.times, s(res.series), s(res.series_post), s(res.time_average))


def simulate_many(
    cases: Sequence[tuple[Problem, Motion | Schedule, np.ndarray | None]],
    *,
    initial_positions: Sequence[float] | np.ndarray,
    duration: float,
    window: float,
    objectives: Sequence[Objective],
    team_start: str = DEFAULT_TEAM_START,
) -> list[SimulationResult]:
    """:func:`simulate` for many (problem, profile, initial covariance) cases in few kernel calls.

    Cases with the same number of points, sampling rate and kind of covariance (diagonal or full) advance
    together, so the per-sample Python work is paid once per group instead of once per case. Each
    returned result equals ``simulate`` of that case alone, bit for bit.
    """
    if window > duration or window < 0:
        raise ValueError(f"window {window} s must lie within the run of {duration} s")
    theta0 = np.atleast_1d(np.asarray(initial_positions, dtype=float))
    B = theta0.size
    groups: dict[tuple[int, float, tuple[bool, str]], list[int]] = {}  # (N, rate, kind) -> cases
    prepared = []
    for i, (problem, prof, P0) in enumerate(cases):
        P = problem.V if P0 is None else np.asarray(P0, dtype=float)
        if isinstance(prof, Schedule) and prof.policy is not None:
            raise ValueError("a closed-loop policy is flown by simulate() one case at a time, not simulate_many()")
        kind = _kind(problem, P)
        prepared.append((problem, prof, P, kind))
        groups.setdefault((problem.N, problem.rate, kind), []).append(i)
    out: list[SimulationResult | None] = [None] * len(cases)
    for (_n, rate, kind), idx in groups.items():
        times = sample_instants(duration, rate)
        k0 = window_start(duration, window, rate)
        obs, parts = [], []
        for i in idx:
            problem, prof, P, _ = prepared[i]
            obs.append(observations(problem, prof, theta0, times, team_start))
            parts.append(_inputs(problem, P, kind, B))
        Ws, Vs, Ps, As = zip(*parts, strict=True)
        A = None if kind[1] == "none" else np.concatenate(As)
        res = run_kernel(np.concatenate(Ws), np.concatenate(Vs), np.concatenate(Ps), np.concatenate(obs), rate, k0,
                         objectives, span=(duration - window, duration), A=A)
        for k, i in enumerate(idx):
            out[i] = _slice(res, k * B, (k + 1) * B)
    return cast("list[SimulationResult]", out)  # every case is in exactly one group: no slot stays None
