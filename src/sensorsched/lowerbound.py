"""A certified lower bound on what any schedule within the vehicles' speed limits can achieve.

:func:`lower_bound` ``(problem, objective)`` is a number that no schedule of the problem's vehicles (any
profile, trajectory or closed-loop policy whose speed never exceeds each vehicle's ``v_max``) can beat on
the steady-state figure the evaluators report: the maximum of the objective over the pre-update sampling
instants (for ``exact``, the worst case over every sampling phase of the periodic steady state; for
``simulate``, the window of the run). It is computed from the :class:`~sensorsched.problem.Problem` alone,
so ``report`` and ``verify`` recompute it from ``trials.jsonl``. It holds for one vehicle and for teams,
diagonal and full W, with or without a drift, any sensing geometry (several intervals per point,
overlapping regions) and any limits, for every objective that is non-decreasing in the Loewner order
(:attr:`~sensorsched.interfaces.Objective.monotone`: spectral radius, trace, log-det); for any other
objective it is the objective's ``lowest`` value (no bound).

What it relaxes
---------------
1. **Only the speed limit counts.** The vehicles may fly at ``v_max`` everywhere; v_min, acceleration,
   turn and jerk limits, and the path's cycle structure beyond the distances below, are dropped.
2. **Every point is observed as often as it could possibly be, except where the geometry forbids it.**
   Before the instant the bound looks at, each point is taken as observed at every sample, by every
   vehicle whose path sees it (the floor, Lemma 2 below); near that instant it is taken as observed at
   every sample the distance travelled allows.
3. **The maximum over time is replaced by its value at one instant:** the first sample at or after a
   vehicle reaches the start of a sensing interval (the best such instant is kept). At that instant the
   vehicle has just crossed the whole stretch of path since each point's region, so every point's time
   since its last possible observation is known from the geometry at once, and every one of them enters
   the trace and the log-det there (the maximum over time is at least the value at any instant, so no
   averaging over time is needed).
4. **Other vehicles of a team may be anywhere** (the bound takes the least value over their positions,
   or, when there are too many combinations or W is full, treats the points they see as just observed).

The proof
---------
Write Gamma(P) = Phi P Phi' + Q for one sampling period of growth (:mod:`sensorsched.discretise`) and
U_O(P) = P - P H_O' (H_O P H_O' + R_O)^-1 H_O P for the update with the observations O (one row per
vehicle that sees a point at that instant, so a point seen by m vehicles at once has m rows).

*Lemma 1 (monotonicity).* Gamma and U_O are non-decreasing in P (Loewner order), and U_O'(P) <= U_O(P)
when O is contained in O' (counting rows): in information form U_O(P) = (P^-1 + H_O' R_O^-1 H_O)^-1,
which falls as P falls or rows are added; the singular case follows by continuity. So the pre-update
covariance of a run, Sigma(t_k+1) = Gamma(U_O_k(Sigma(t_k))), is non-decreasing in its start and in the
removal of observations, step by step.

*Lemma 2 (the floor).* Let m_j be the number of vehicles whose path sees point j, and F(P) =
Gamma(U_all(P)) the step in which every point j is observed m_j times (in the full-W path a point that
no vehicle sees is taken as observed once, which only lowers the floor). Its iterates from zero, X_0 = 0,
X_n+1 = F(X_n), increase (X_1 = Q >= X_0 and F is monotone) to the least fixed point X_inf. Any run from
any initial covariance P0 >= 0 has Sigma(t_k) >= F(Sigma(t_k-1)) (Lemma 1: O_k-1 is contained in "all")
and hence Sigma(t_k) >= F^k(P0) >= F^k(0) = X_k. A periodic steady state is the limit of such runs, so
it is >= X_n for every n, that is >= X_inf. With ``after = k0`` the bound uses X_(k - a) for an instant
t_k, k >= k0, whose recent history spans a samples; without ``after`` it uses X_inf (computed from
below: the scalar fixed point in closed form, or the doubling iterates X_(2^s) of the matrix step, every
one of which is itself a floor).

*Lemma 3 (the ages).* Let vehicle v (speed <= v_max, always forward) reach arc position x of its path
at time t_x, and let t* be the first sampling instant >= t_x. No sample falls in [t_x, t*), so the last
sample of point j by vehicle v before t* was taken before t_x, at a position theta inside one of j's
intervals [s, e). From theta the vehicle went forward to x: unless x lies in (s, e], it passed e on the
way (or, for x = s = theta, went a whole lap), so it travelled at least d_j(x), the distance from e to x
(d_j(x) = 0 when x lies in (s, e]; the least over j's intervals). That sample is therefore at least
d_j(x) / v_max before t*: at least a_j = max(1, ceil(d_j(x) rate / v_max)) sampling periods (the
ceiling with a 1e-9 tolerance, :func:`~sensorsched.profile.ceil_samples`, so that rounding never
lengthens it). Another vehicle u, at an unknown position y at t*, last sampled j at least a_j^u(y)
periods before t* by the same argument. Between consecutive interval starts of u's path every d_j(y) is
non-decreasing in y (it only drops, to 0, just after a start of j), so the least value over y of a
monotone function of the ages is its value at the right-limits just after those starts: finitely many
candidates.

*Theorem.* At t*, point j cannot have been observed at the a_j - 1 instants before t* (a_j = the least
age over the vehicles), and was observed at most m_j times at each earlier instant. By Lemma 1 the
pre-update covariance at t* is at least that of the relaxed run which starts from the floor X at t* - A
(A the largest age), observes every point j with a_j <= s at t* - s (m_j times) and grows in between:
for a diagonal W and drift this is, point by point, sigma_j = g_(a_j)(u_j(x_j)), u_j the update with
noise V_j / m_j and g_a the growth over a sampling periods (p -> e^(2 a_jj a dt) p + W_j a dt exprel(2
a_jj a dt)); for a full W or a coupled drift it is the matrix recursion itself. A monotone objective of
the covariance at t* is at least the objective of that relaxed covariance, and the figure (the maximum
over pre-update instants, or over phases and instants) is at least its value at t*. Every pass of
every vehicle has such an instant for every x, so the figure is at least the largest of these values
over the vehicles and the interval starts x (the best instants: every d_j grows with x between starts).
A point no vehicle sees has, in the diagonal path, the variance of a point never observed (infinite for
a random walk with W_j > 0; the stationary W_j / (-2 a_jj) for a stable drift).

When it applies
---------------
- ``exact``: always (its steady state is periodic; its worst case over phases is at least any phase). It
  reads the maximum at the instants that have an observation, which is the maximum over all pre-update
  instants wherever the covariance only grows between observations: the random walk, and a diagonal drift
  in steady state (every variance then stays below its stationary value and grows towards it); a drift
  that couples points can in principle shrink a covariance between samples, and then the evaluator's
  figure, not this bound, is the one that may fall short of the true maximum.
- ``simulate``: whenever the window holds a whole pass of every vehicle plus one sampling period (so
  that the instant t* of the best x falls in it), with the floor of ``after = window start``, which holds
  from any initial covariance. The steady-state floor (no ``after``) is the limit the relaxed filter
  approaches geometrically; a run that starts below it (a zero initial covariance, say) can sit below
  the steady-state bound early on.
- Faults that lose samples (dropout, outages) only remove observations, so the bound holds under them;
  a speed error can carry a vehicle faster than v_max, and then it need not.

How far schedules are from it: ``docs/knockdown.md`` ("The greedy against its whole family") and the
report's ``gap`` column.
"""

from __future__ import annotations

import importlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import mobius
from .discretise import exprel
from .discretise import step as discrete_step
from .intervals import SensingInterval
from .profile import ceil_samples

if TYPE_CHECKING:
    from .interfaces import Objective
    from .problem import Problem

__all__ = ["lower_bound", "lower_bounds", "lower_bound_events", "LowerBoundEvents", "MAX_COMBINATIONS"]

#: Most combinations of the other vehicles' positions tried per instant; beyond, the points the other
#: vehicles see are taken as just observed (a weaker, still valid relaxation).
MAX_COMBINATIONS = 4096
#: Largest number of recent sampling periods the full-W recursion steps through; older history is taken
#: as fully observed (ages are capped, which only lowers the bound).
MAX_AGE_STEPS = 4096
_SDA_TOL = 1e-15
_SDA_MAX_ITER = 64


@dataclass(frozen=True, eq=False)
class LowerBoundEvents:
    """The relaxed covariances at the instants the bound looks at.

    Attributes
    ----------
    vehicle : (E,) int
        The vehicle whose arrival defines each instant.
    at : (E,) float
        The interval start x (m, on that vehicle's path) it arrives at.
    ages : (E, C, N) float
        Least sampling periods since each point's last possible observation, for each of C combinations
        of the other vehicles' positions (C = 1 for one vehicle); inf for a point no vehicle sees.
    variances : (E, C, N) float or None
        The relaxed pre-update variances (diagonal W and drift).
    covariances : (E, N, N) float or None
        The relaxed pre-update covariances (full W or coupled drift; C is 1 there).
    """

    vehicle: np.ndarray
    at: np.ndarray
    ages: np.ndarray
    variances: np.ndarray | None
    covariances: np.ndarray | None


def lower_bound(problem: Problem, objective: Objective | str, *, after: int | None = None) -> float:
    """The certified lower bound on ``objective`` for every schedule of ``problem`` (module docstring).

    Parameters
    ----------
    problem : Problem
        One vehicle or a team; any W, drift, geometry and limits.
    objective : Objective or str
        The objective (or its registered name). A non-monotone objective gets ``objective.lowest``.
    after : int, optional
        Certify the bound at every instant t_k with k >= ``after`` of a run from any initial covariance
        (use the window's first sample index for a ``simulate`` row). None: the steady state.

    Returns
    -------
    float
        In the objective's units (state units^2 for the spectral radius and the trace; the natural log
        for log-det); inf when some point that no vehicle sees grows without bound.
    """
    return lower_bounds(problem, [objective], after=after)[0]


def lower_bounds(problem: Problem, objectives: Sequence[Objective | str], *, after: int | None = None) -> list[float]:
    """:func:`lower_bound` of each of ``objectives``, from one computation of the relaxed covariances."""
    objs = [_objective(o) for o in objectives]
    ev = lower_bound_events(problem, after=after) if any(getattr(o, "monotone", False) for o in objs) else None
    return [_of(problem, o, ev, after) for o in objs]


def _objective(o: Objective | str) -> Objective:
    """An objective from itself or its registered name (the registry, above the core, loaded on first use)."""
    if not isinstance(o, str):
        return o
    registry = importlib.import_module("sensorsched._internal.registry")
    return registry.get_registry().get("objective", o)()


def _of(problem: Problem, obj: Objective, ev: LowerBoundEvents | None, after: int | None) -> float:
    if ev is None or not getattr(obj, "monotone", False):
        return float(obj.lowest)
    if ev.covariances is not None:
        vals = np.asarray(obj.of_matrix(ev.covariances), dtype=float).reshape(-1)
        return float(np.max(vals)) if vals.size else float(obj.lowest)
    assert ev.variances is not None
    E, C, N = ev.variances.shape
    if E == 0:  # no vehicle sees any point: every point is never observed
        return float(np.asarray(obj.of_diagonal(_unobserved(problem, after)[None]), dtype=float)[0])
    with np.errstate(divide="ignore", invalid="ignore"):
        flat = np.asarray(obj.of_diagonal(ev.variances.reshape(E * C, N)), dtype=float)
    return float(np.max(np.min(flat.reshape(E, C), axis=1)))


def lower_bound_events(problem: Problem, *, after: int | None = None) -> LowerBoundEvents:
    """The instants of the bound and the relaxed covariance at each (see :class:`LowerBoundEvents`)."""
    full = not (problem.diagonal and problem.drift_diagonal)
    vehicles, xs, ages = _ages(problem, combine=not full)
    m = _multiplicity(problem)
    if not full:
        var = _scalar_variances(problem, ages, m, after) if xs.size else np.zeros((0, 1, problem.N))
        return LowerBoundEvents(vehicles, xs, ages, var, None)
    cov = _matrix_covariances(problem, ages[:, 0, :], np.maximum(m, 1), after)
    return LowerBoundEvents(vehicles, xs, ages, None, cov)


# --- the geometry: distances and ages ---------------------------------------------------------------------

Intervals = tuple[tuple[SensingInterval, ...], ...]


def _distances(intervals: Intervals, L: float, x: np.ndarray, *, right: bool) -> np.ndarray:
    """d_j(x) (m) for positions ``x`` (X,): the distance from the end of the last interval of point j
    passed before x, 0 when x lies in (s, e] (with ``right``: the right-limit, 0 when x lies in [s, e));
    inf for a point with no interval on this path. Returns (X, N)."""
    out = np.full((x.size, len(intervals)), np.inf)
    for j, ivs in enumerate(intervals):
        for iv in ivs:
            s, e = float(iv.start), float(iv.end)
            ln = float(iv.length(L))
            r = np.mod(x - s, L)
            inside = (r < ln) if right else ((r > 0) & (r <= ln))
            d = np.where(inside, 0.0, np.mod(x - e, L))
            out[:, j] = np.minimum(out[:, j], d)
    return out


def _age(d: np.ndarray, v_max: float, rate: float) -> np.ndarray:
    """max(1, ceil(d rate / v_max)) with the tolerance of ceil_samples; inf stays inf."""
    finite = np.isfinite(d)
    a = np.full(d.shape, np.inf)
    a[finite] = np.maximum(1, ceil_samples(d[finite] / v_max, rate))
    return a


def _starts(intervals: Intervals) -> np.ndarray:
    return np.unique(np.array([float(iv.start) for ivs in intervals for iv in ivs], dtype=float))


def _ages(problem: Problem, *, combine: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vehicle (E,), x (E,), ages (E, C, N)): Lemma 3 for every vehicle and interval start, combined
    with every combination of the other vehicles' candidate positions (``combine``) or with their least
    ages over all positions."""
    K, N, f = problem.team_size, problem.N, problem.rate
    per: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # starts, event ages, right-limit ages
    for v in range(K):
        ivs = problem.intervals_of(v)
        veh = problem.vehicles[v]
        xs = _starts(ivs)
        per.append((xs, _age(_distances(ivs, veh.length, xs, right=False), veh.v_max, f),
                    _age(_distances(ivs, veh.length, xs, right=True), veh.v_max, f)))
    out_v, out_x, out_a = [], [], []
    for v in range(K):
        xs, ev, _ = per[v]
        if not xs.size:
            continue
        others = [per[u][2] for u in range(K) if u != v and per[u][0].size]
        n_comb = int(np.prod([o.shape[0] for o in others])) if others else 1
        if others and (not combine or n_comb > MAX_COMBINATIONS):
            others = [o.min(axis=0, keepdims=True) for o in others]
        combos = np.full((1, N), np.inf)  # (C, N): every combination of the others' candidate positions
        for o in others:
            combos = np.minimum(combos[:, None, :], o[None, :, :]).reshape(-1, N)
        out_v.append(np.full(xs.size, v))
        out_x.append(xs)
        out_a.append(np.minimum(ev[:, None, :], combos[None, :, :]))
    if not out_x:
        return np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((0, 1, N))
    C = max(a.shape[1] for a in out_a)
    ages = np.concatenate([np.broadcast_to(a, (a.shape[0], C, N)) if a.shape[1] == 1 else a for a in out_a])
    return np.concatenate(out_v).astype(np.int64), np.concatenate(out_x), ages


def _multiplicity(problem: Problem) -> np.ndarray:
    """m_j: how many vehicles' paths see point j, (N,)."""
    return np.array([sum(1 for v in range(problem.team_size) if problem.points[j].intervals_on(v))
                     for j in range(problem.N)], dtype=float)


# --- the diagonal path: one scalar filter per point --------------------------------------------------------

def _growth(a: np.ndarray, W: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(scale, shift) of tau seconds of a point's dynamics: p -> e^(2 a tau) p + W tau exprel(2 a tau)."""
    with np.errstate(over="ignore", invalid="ignore"):
        x = 2.0 * a * tau
        shift = np.where(tau > 0, W * tau * exprel(np.where(np.isfinite(x), x, 0.0)), 0.0)
        return np.exp(x), np.where(np.isfinite(x), shift, np.where(W > 0, np.inf, 0.0))


def _scalar_floor(problem: Problem, m: np.ndarray, steps: np.ndarray | None) -> np.ndarray:
    """The relaxed filter's pre-update variance x_n = F^n(0) per point, (...,) broadcast with ``steps``
    (None: n = inf, the fixed point). Points no vehicle sees (m_j = 0) get the unobserved growth."""
    W, a, dt = problem.W_diag, problem.A_diag, 1.0 / problem.rate
    seen = m > 0
    iv = np.where(seen, m / problem.V, 0.0)  # 1 / (V_j / m_j)
    scale, shift = _growth(a, W, np.array(dt))
    step = mobius.rescale(mobius.then_affine(mobius.then_update(mobius.identity(W.shape), iv), scale, shift))
    if steps is None:
        with np.errstate(divide="ignore", invalid="ignore"):
            x = mobius.fixed_point(step)
        return np.where(seen, x, _unobserved(problem, None))
    n = np.maximum(np.asarray(steps, dtype=np.int64), 0)
    shape = np.broadcast_shapes(n.shape, W.shape)
    n = np.broadcast_to(n, shape)
    lead = (1,) * (len(shape) - W.ndim)
    base = np.broadcast_to(step.reshape((4,) + lead + W.shape), (4,) + shape).copy()
    acc = mobius.identity(shape)
    rem = n.copy()
    while np.any(rem > 0):
        odd = (rem & 1).astype(bool)
        acc = np.where(odd, mobius.rescale(mobius.mul(base, acc)), acc)
        base = mobius.rescale(mobius.mul(base, base))
        rem = rem >> 1
    with np.errstate(divide="ignore", invalid="ignore"):
        x = mobius.apply(acc, 0.0)
    unseen = np.broadcast_to(_unobserved_after(problem, n), shape)
    return np.where(np.broadcast_to(seen, shape), x, unseen)


def _unobserved(problem: Problem, after: int | None) -> np.ndarray:
    """Least variance of a point never observed: its growth from 0 over ``after`` periods, or the limit."""
    if after is not None:
        return _unobserved_after(problem, np.full(problem.N, after))
    W, a = problem.W_diag, problem.A_diag
    with np.errstate(divide="ignore", invalid="ignore"):
        stat = np.where(a < 0, W / (-2.0 * a), np.inf)
    return np.where(W > 0, stat, 0.0)


def _unobserved_after(problem: Problem, n: np.ndarray) -> np.ndarray:
    return _growth(problem.A_diag, problem.W_diag, np.maximum(n, 0) / problem.rate)[1]


def _scalar_variances(problem: Problem, ages: np.ndarray, m: np.ndarray, after: int | None) -> np.ndarray:
    """sigma_j = g_(a_j)(u_j(x_j)) for every event, combination and point, (E, C, N)."""
    W, a, V, dt = problem.W_diag, problem.A_diag, problem.V, 1.0 / problem.rate
    seen = m > 0
    finite = np.isfinite(ages)
    age = np.where(finite, ages, 0.0)
    if after is not None:  # no growth before the run's start: at most ``after`` periods of history
        age = np.minimum(age, max(after, 0))
    steps = None if after is None else (after - age).astype(np.int64)
    x = _scalar_floor(problem, m, steps)
    Vm = np.where(seen, V / np.maximum(m, 1), np.inf)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        post = np.where(np.isinf(x), Vm, x * Vm / (x + Vm))
        scale, shift = _growth(a, W, age * dt)
        out = scale * post + shift
    unseen = np.broadcast_to(_unobserved(problem, after), out.shape)
    return np.where(finite & seen, out, unseen)


# --- the full-W path: the matrix recursion -----------------------------------------------------------------

def _matrix_floor(Phi: np.ndarray, Q: np.ndarray, G: np.ndarray, steps: int | None) -> np.ndarray:
    """X_(2^s) of X_n+1 = Phi X_n (I + G X_n)^-1 Phi' + Q from X_0 = 0 by doubling (SDA): the largest
    power of two <= ``steps`` (None: until it stops changing), every one a lower bound of X_inf."""
    n = Phi.shape[0]
    A, Gk, H = Phi.T.copy(), G.copy(), Q.copy()
    eye = np.eye(n)
    if steps is not None and steps < 1:
        return np.zeros((n, n))
    done = 1
    for _ in range(_SDA_MAX_ITER):
        if steps is not None and 2 * done > steps:
            break
        Y = np.linalg.solve(eye + Gk @ H, np.concatenate([A, Gk], axis=1))
        Y1, Y2 = Y[:, :n], Y[:, n:]
        H_new = H + A.T @ H @ Y1
        H_new = 0.5 * (H_new + H_new.T)
        if not np.all(np.isfinite(H_new)):
            break
        change = np.abs(H_new - H).max() / max(np.abs(H_new).max(), 1e-300)
        H = H_new
        done *= 2
        if change <= _SDA_TOL:
            break
        G_new = Gk + A @ Y2 @ A.T
        Gk = 0.5 * (G_new + G_new.T)
        A = A @ Y1
    return H


def _matrix_covariances(problem: Problem, ages: np.ndarray, m: np.ndarray, after: int | None) -> np.ndarray:
    """The relaxed pre-update covariance at every event, (E, N, N)."""
    from .kalman import update_matrix

    N, dt = problem.N, 1.0 / problem.rate
    st = discrete_step(problem.A, problem.W, dt)
    Phi = st.phi if st.phi.ndim == 2 else np.diag(st.phi)
    Q = st.q if st.q.ndim == 2 else np.diag(st.q)
    ages = np.minimum(ages, MAX_AGE_STEPS)  # lower ages: more observations, a lower (valid) bound
    E = ages.shape[0]
    finite = ages[np.isfinite(ages)]
    A_max = int(finite.max()) if finite.size else 0
    # the recursion never reaches back before the run's start (t* >= after): with fewer than A_max
    # periods of history it starts from zero at t* - after
    span = A_max if after is None else max(min(A_max, after), 0)
    X = _matrix_floor(Phi, Q, np.diag(m / problem.V), None if after is None else after - span)
    P = np.broadcast_to(X, (E, N, N)).copy()
    Vm = np.broadcast_to(problem.V / m, (E, N))
    for s in range(span, 0, -1):
        P = update_matrix(P, Vm, ages <= s)
        P = Phi @ P @ Phi.T + Q
        P = 0.5 * (P + np.swapaxes(P, -1, -2))
    return P
