"""A reference implementation of the paper's experiments, written the way the paper's authors worked.

Only the scenario comes from the framework (the spec machinery draws the points, W and V and computes
the sensing intervals; the reference reads the overlaps |segment_j ∩ F_i| once as a dense array), so that
both compute the same experiment. Everything else is written here, plainly:

* Greedy Knockdown (Algorithm 1, corrected Eq. 17 / Eq. 18) as a Python loop over steps, the peaks by
  2 x 2 Mobius products in Python floats. It stops when the path ends (the argmax point is at its v_min
  capacity) or when some point, even at its capacity, has a peak at the current sample count no lower
  than the best value so far: the sample count never falls along the path and the peaks grow with it,
  so no later step can improve (a simpler, later-stopping form of the framework's end test; the same
  dwell counts).
* One PuLP model per LP over all J inverse speeds, solved by PuLP's CBC (``PULP_CBC_CMD(msg=False)``, a
  subprocess per solve): the robust LP (Eq. 19) for knockdown, the two-stage first-order LP.
* Canonicalisation as the framework defines it: the LP has many optima, which differ only in how time
  is spread over segments with identical overlap columns; average over those groups, snap values
  within 1e-9 of a speed bound onto it, then make the binding rows hold exactly (the robust LP's dwell
  rows with the framework's margin of 64 ulps of L / v_min; the first-order stability rows tau_i =
  kappa_i T solved together with T on the optimal face the solver found).
* The time-domain evaluation as a per-sample Python loop over a dense N x N covariance: growth W / rate,
  the textbook update with the stacked H (an explicit inverse of H Sigma H^T + V), the largest
  eigenvalue (eigvalsh) at every pre-update instant of the window.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pulp

from sensorsched._internal.resolve import initial_covariance, resolve
from sensorsched._internal.spec import Spec

#: T * rate within this relative distance of a whole number counts as that number (as the framework).
_WHOLE = 1e-9
_MARGIN_ULPS = 64.0


def _cbc() -> pulp.LpSolver:
    return pulp.PULP_CBC_CMD(msg=False)


def _ceil_samples(T: float, rate: float) -> int:
    x = T * rate
    r = round(x)
    return int(r) if abs(x - r) <= _WHOLE * max(1.0, abs(x)) else math.ceil(x)


# --- Lemma 3 / Eq. 17 (corrected) -------------------------------------------------------------------------
def _mul(a: tuple, b: tuple) -> tuple:
    return (a[0] * b[0] + a[1] * b[2], a[0] * b[1] + a[1] * b[3], a[2] * b[0] + a[3] * b[2], a[2] * b[1] + a[3] * b[3])


def _scaled(a: tuple) -> tuple:
    s = max(abs(a[0]), abs(a[1]), abs(a[2]), abs(a[3])) or 1.0
    return (a[0] / s, a[1] / s, a[2] / s, a[3] / s)


def peak(W: float, V: float, d: int, c: int, rate: float) -> float:
    """Worst-case peak of a point observed d times a cycle of c samples (d clamped to c)."""
    if W == 0.0:
        return 0.0
    d = max(1, min(d, c))
    step = (1.0 + W / (rate * V), W / rate, 1.0 / V, 1.0)  # G(1/rate) U
    res, p, e = (1.0, 0.0, 0.0, 1.0), _scaled(step), d - 1
    while e:
        if e & 1:
            res = _scaled(_mul(res, p))
        e >>= 1
        if e:
            p = _scaled(_mul(p, p))
    u = (res[0], res[1], res[0] / V + res[2], res[1] / V + res[3])  # U res
    g = (c + 1 - d) / rate * W
    m = _scaled((u[0] + g * u[2], u[1] + g * u[3], u[2], u[3]))  # G(after) U res
    diff = max(m[0] - m[3], 0.0)
    return (diff + math.sqrt(diff * diff + 4.0 * m[1] * m[2])) / (2.0 * m[2])


def _union_length(scenario: Any) -> float:
    L = scenario.length
    pieces = sorted(p for ivs in scenario.intervals for iv in ivs for p in iv.pieces(L) if p[1] > p[0])
    total, start, end = 0.0, None, None
    for a, b in pieces:
        if end is None or a > end:
            if end is not None:
                total += end - start
            start, end = a, b
        else:
            end = max(end, b)
    if end is not None:
        total += end - start
    return min(total, L)


def greedy_dwell(scenario: Any, ov: np.ndarray) -> list[int]:
    """Greedy Knockdown dwell counts for the spectral radius (see the module docstring)."""
    W, V, rate = [float(x) for x in scenario.W_diag], [float(x) for x in scenario.V], float(scenario.rate)
    n = len(W)
    v_max, v_min = float(scenario.v_max), float(scenario.v_min)
    cross = [float(x) / v_max for x in scenario.region_lengths]
    free = (scenario.length - _union_length(scenario)) / v_max
    cap = []
    for i in range(n):
        t = float(np.sum(ov[i])) / v_min
        c = math.floor(t * rate)
        c = c - 1 if c / rate > t else c
        c = c + 1 if (c + 1) / rate <= t else c
        cap.append(c)
    act = [i for i in range(n) if W[i] > 0]
    d = [1] * n
    best_val, best = math.inf, list(d)
    while True:
        T = free + sum(max(cross[i], d[i] / rate) for i in range(n))
        c = _ceil_samples(T, rate)
        lam = {i: peak(W[i], V[i], d[i], c, rate) for i in act}
        a = max(act, key=lambda i: (lam[i], -i))  # largest peak, lowest index on ties
        if lam[a] < best_val:
            best_val, best = lam[a], list(d)
        if d[a] >= cap[a] or any(peak(W[i], V[i], cap[i], c, rate) >= best_val for i in act):
            return best
        d[a] += 1


# --- the LPs with CBC, canonicalised ------------------------------------------------------------------
def _groups(ov: np.ndarray, seg: float) -> list[np.ndarray]:
    """Segments with identical overlap columns (to 1e-9 of a segment)."""
    keys: dict[tuple, list[int]] = {}
    q = np.rint(ov / (1e-9 * seg)).astype(np.int64)
    for j in range(ov.shape[1]):
        rows = np.flatnonzero(q[:, j])
        keys.setdefault(tuple(zip(rows.tolist(), q[rows, j].tolist(), strict=True)), []).append(j)
    return [np.array(g) for g in keys.values()]


def _canonical(alpha: np.ndarray, ov: np.ndarray, seg: float, lo: float, hi: float) -> np.ndarray:
    alpha = np.clip(np.asarray(alpha, dtype=float), lo, hi)
    for g in _groups(ov, seg):
        alpha[g] = alpha[g].mean()
    alpha = np.where(np.abs(alpha - lo) <= 1e-9 * lo, lo, alpha)
    return np.where(np.abs(alpha - hi) <= 1e-9 * hi, hi, alpha)


def _interior(alpha: np.ndarray, ov: np.ndarray, i: int, lo: float, hi: float) -> np.ndarray:
    """Region i's segments strictly between the speed bounds."""
    cols = np.flatnonzero(ov[i] > 0)
    return cols[(alpha[cols] > lo) & (alpha[cols] < hi)]


def robust_lp(scenario: Any, ov: np.ndarray, required: np.ndarray, J: int) -> np.ndarray:
    """Eq. 19 over all J segments with CBC, canonicalised (see the module docstring)."""
    seg = scenario.length / J
    lo, hi = 1.0 / scenario.v_max, 1.0 / scenario.v_min
    prob = pulp.LpProblem("robust_velocity", pulp.LpMinimize)
    a = [pulp.LpVariable(f"a{j}", lo, hi) for j in range(J)]
    prob += pulp.lpSum(seg * v for v in a)
    for i in range(scenario.N):
        cols = np.flatnonzero(ov[i] > 0)
        prob += pulp.lpSum(float(ov[i, j]) * a[j] for j in cols) >= float(required[i])
    prob.solve(_cbc())
    alpha = _canonical(np.array([v.varValue for v in a], dtype=float), ov, seg, lo, hi)
    margin = _MARGIN_ULPS * float(np.spacing(scenario.length / scenario.v_min))
    for i in range(scenario.N):
        if required[i] <= float(ov[i] @ np.full(J, lo)):
            continue
        g = _interior(alpha, ov, i, lo, hi)
        if g.size == 0:
            continue
        target = min(float(required[i]) + margin, float(ov[i].sum()) * hi)
        alpha[g] += (target - float(ov[i] @ alpha)) / float(ov[i, g].sum())
        while float(ov[i] @ alpha) < required[i]:
            alpha[g] = np.nextafter(alpha[g], np.inf)
    return np.clip(alpha, lo, hi)


def first_order_lp(scenario: Any, ov: np.ndarray, J: int) -> np.ndarray:
    """The corrected first-order LP (Eq. 20 with W), lexicographic, over all J segments with CBC."""
    seg, rate, v_max = scenario.length / J, float(scenario.rate), float(scenario.v_max)
    lo, hi = 1.0 / v_max, 1.0 / scenario.v_min
    F = [float(x) for x in scenario.region_lengths]
    T0 = (scenario.length - _union_length(scenario)) / v_max + sum(max(f / v_max, 1.0 / rate) for f in F)
    p = [float(x) for x in scenario.W_diag]
    kappa = [pi / (T0 * rate * pi) if pi > 0 else 0.0 for pi in p]
    a = [pulp.LpVariable(f"a{j}", lo, hi) for j in range(J)]
    T = pulp.LpVariable("T")

    def model(name: str) -> pulp.LpProblem:
        prob = pulp.LpProblem(name, pulp.LpMinimize)
        prob += T - pulp.lpSum(seg * v for v in a) == 0
        return prob

    def rows(prob: pulp.LpProblem, bound: Any) -> None:
        for i in range(scenario.N):
            cols = np.flatnonzero(ov[i] > 0)
            tau = pulp.lpSum(float(ov[i, j]) * a[j] for j in cols)
            if kappa[i] > 0:
                prob += tau - kappa[i] * T >= 0
            if p[i] > 0:
                prob += p[i] * T - p[i] * tau - bound <= 0

    B = pulp.LpVariable("B")
    prob = model("first_order_peak")
    prob += B
    rows(prob, B)
    prob.solve(_cbc())
    b_star = float(B.varValue)
    prob2 = model("first_order_time")
    prob2 += T
    rows(prob2, b_star * (1 + 1e-9) + 1e-12)
    prob2.solve(_cbc())
    alpha = _canonical(np.array([v.varValue for v in a], dtype=float), ov, seg, lo, hi)
    # binding stability rows on the solver's face: tau_i = kappa_i T with T = seg sum(alpha), solved exactly
    binding = []
    for i in range(scenario.N):
        g = _interior(alpha, ov, i, lo, hi)
        if kappa[i] > 0 and g.size:
            binding.append((i, g))
    if binding:
        fixed = np.ones(J, dtype=bool)
        for _, g in binding:
            fixed[g] = False
        c0 = seg * float(alpha[fixed].sum())
        lin, const = 1.0, c0
        for i, g in binding:
            rest = float(ov[i, ~np.isin(np.arange(J), g)] @ alpha[~np.isin(np.arange(J), g)])
            o = float(ov[i, g].sum())
            lin -= g.size * seg * kappa[i] / o
            const -= g.size * seg * rest / o
        Tv = const / lin
        for i, g in binding:
            rest = float(ov[i, ~np.isin(np.arange(J), g)] @ alpha[~np.isin(np.arange(J), g)])
            alpha[g] = (kappa[i] * Tv - rest) / float(ov[i, g].sum())
    return np.clip(alpha, lo, hi)


# --- the time domain: a per-sample loop over a dense covariance ---------------------------------------------
def simulate_dense(scenario: Any, alpha: np.ndarray, theta0: float, duration: float, window: float,
                   P0: np.ndarray, peaks: bool = False) -> Any:
    """The windowed maximum of the largest eigenvalue (inf when a point with W_i > 0 goes unobserved);
    with ``peaks`` also each point's largest pre-update variance in the window (inf when unobserved)."""
    L, J = scenario.length, alpha.size
    seg = L / J
    tb = np.empty(J + 1)
    tb[0] = 0.0
    np.cumsum(alpha * seg, out=tb[1:])
    T = float(tb[-1])
    rate = scenario.rate
    K = int(math.floor(duration * rate * (1 + 1e-9) + 1e-9))
    k0 = max(int(math.ceil((duration - window) * rate * (1 - 1e-9) - 1e-9)), 0)
    th0 = float(np.mod(theta0, L))
    j0 = min(int(th0 / seg), J - 1)
    start = float(tb[j0] + (th0 - j0 * seg) * alpha[j0])
    W, V, N = scenario.W_matrix, scenario.V, scenario.N
    ivs = [[(iv.start, iv.end) for iv in ivs] for ivs in scenario.intervals]
    S = np.diag(P0) if P0.ndim == 1 else np.array(P0, dtype=float)
    best, missed = -math.inf, [float(scenario.W_diag[i]) > 0 for i in range(N)]
    top = np.full(N, -np.inf)
    for k in range(K + 1):
        if k:
            S = S + W / rate
        t = math.fmod(start + k / rate, T)
        j = min(max(int(np.searchsorted(tb, t, side="right")) - 1, 0), J - 1)
        theta = j * seg + (t - tb[j]) / alpha[j]
        if theta >= L:
            theta -= L
        obs = [i for i in range(N) if any((a <= theta < b) if a <= b else (theta >= a or theta < b)
                                          for a, b in ivs[i])]
        if k >= k0:
            best = max(best, float(np.linalg.eigvalsh(S)[-1]))
            if peaks:
                top = np.maximum(top, np.diag(S))
            for i in obs:
                missed[i] = False
        if obs:
            H = np.eye(N)[obs]
            G = S @ H.T @ np.linalg.inv(H @ S @ H.T + np.diag(V[obs]))
            S = S - G @ H @ S
            S = 0.5 * (S + S.T)
    value = math.inf if any(missed) else best
    if peaks:
        return value, np.where(missed, np.inf, top)
    return value


def plan(scenario: Any, kind: str, J: int) -> np.ndarray:
    """The inverse speeds of one scheduler of the paper."""
    ov = scenario.segment_overlaps(J).toarray()
    if kind == "constant":
        return np.full(J, 1.0 / scenario.v_max)
    if kind == "knockdown":
        d = np.array(greedy_dwell(scenario, ov), dtype=float)
        return robust_lp(scenario, ov, d / scenario.rate, J)
    if kind == "first-order":
        return first_order_lp(scenario, ov, J)
    raise ValueError(f"the reference has no {kind!r} scheduler")


def run_reference(spec: Spec, trials: int | None = None) -> dict[tuple, float]:
    """Spectral-radius values keyed by (sweep label, trial, scheduler label, initial position)."""
    out: dict[tuple, float] = {}
    ev = spec.evaluation
    exp = resolve(spec)
    for sp, point_spec in zip(exp.points, exp.point_specs, strict=True):
        world = resolve(point_spec).points[0]
        for t in range(trials if trials is not None else spec.trials):
            sc = world.problem(t)
            P0 = initial_covariance(point_spec, sc)
            for entry in point_spec.schedulers:
                label = str(entry.get("label", entry["type"]))
                alpha = plan(sc, entry["type"], int(entry.get("segments", 200)))
                for th in ev.initial_positions:
                    out[(sp.label, t, label, float(th))] = simulate_dense(sc, alpha, float(th), ev.duration,
                                                                          ev.window, P0)
    return out


def compare(reference: dict[tuple, float], rows: list[dict[str, Any]]) -> tuple[int, float]:
    """(rows compared, worst relative difference) between the reference and the framework's results."""
    worst, n = 0.0, 0
    for r in rows:
        if r["evaluator"] != "simulate" or r["objective"] != "spectral-radius":
            continue
        key = (r["sweep"], int(r["trial"]), r["scheduler"], float(r["initial_position"]))
        if key not in reference:
            continue
        a, b = reference[key], float(r["value"])
        n += 1
        if a == b:
            continue
        if math.isinf(a) or math.isinf(b):
            worst = math.inf
            continue
        worst = max(worst, abs(a - b) / max(abs(b), 1e-300))
    return n, worst
