"""How near time-optimal the S-curve limiter is: its lap against a fine numerical optimum and a lower bound.

For piecewise-constant speed caps (the plans and turn caps the example spec flies) and limits a_max, j_max,
three lap times:

- ``a_max`` lap: the a_max envelope (:func:`sensorsched.trajectory.limit_caps`), the fastest motion within
  a_max alone, so a lower bound on every jerk-limited lap;
- ``optimum``: a fine numerical optimum of the discretised problem on a grid of step h along the path:
  x_i = v_i^2 at the grid points, minimise sum 2 h / (v_i + v_{i+1}) subject to x_i <= cap^2,
  |x_{i+1} - x_i| <= 2 a_max h (|a| <= a_max on every cell) and |x_{i+1} - 2 x_i + x_{i-1}| <= 2 j_max h^2 / v_i
  (the change of acceleration between neighbouring cells over the time v_i / h between them), solved by
  sequential linear programming (HiGHS) on an inner convex approximation of the jerk rows (the tangent of
  the convex 1 / v_i lies below it, so every iterate is feasible) with a trust region;
- ``s-curve``: :func:`sensorsched.scurve.jerk_limit`.

``python benchmarks/scurve_optimum.py`` prints one row per case and the largest gap.

Measured at the commit that added it (h = 0.5 m; the optimum changes by less than 1e-4 relative from
h = 1 m to 0.25 m): lap times (s) a_max / optimum / S-curve, gap of the S-curve over the optimum --
one speed change (20 to 5 m/s, a plateau used up) 78.730 / 79.269 / 80.262, 1.25 %; two corners at 0.5 m/s
68.033 / 69.442 / 69.967, 0.76 %; random plans of 40 segments 1.59 % to 4.81 % (median 3.2 %). The gap is
the zero acceleration the S-curve keeps at every plateau's end: the optimum leaves a slower cap already
accelerating (it dips just below the cap before it, to have the acceleration built up at its end), and
passes a used-up staircase step without levelling off.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from scipy import sparse
from scipy.optimize import linprog

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from sensorsched.scurve import jerk_limit  # noqa: E402
from sensorsched.trajectory import limit_caps  # noqa: E402


def _grid_caps(breaks: np.ndarray, caps: np.ndarray, L: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Grid points (every breakpoint among them) and the least cap at each (a corner caps its point)."""
    x = np.unique(np.concatenate([np.arange(0.0, L, h), breaks[:-1]]))
    cap = np.full(x.size, np.inf)
    for a, b, c in zip(breaks[:-1], breaks[1:], caps, strict=True):
        on = ((x >= a) & (x <= b)) | ((b >= L) & (x == 0.0)) if b > a else np.isclose(x, a, rtol=0, atol=1e-12)
        cap[on] = np.minimum(cap[on], c)
    return x, cap


def optimum(breaks: np.ndarray, caps: np.ndarray, a_max: float, j_max: float, L: float, h: float = 0.5,
            iterations: int = 400) -> float:
    """The lap time (s) of the numerical optimum of the discretised problem (module docstring)."""
    x, cap = _grid_caps(np.asarray(breaks, dtype=float), np.asarray(caps, dtype=float), L, h)
    n = x.size
    d = np.diff(np.append(x, L))  # cell i from x_i to x_{i+1} (the last closes the loop)
    hi = np.minimum(cap, 1e4) ** 2
    X = np.full(n, float(np.min(cap)) ** 2)  # constant at the slowest cap: feasible
    i = np.arange(n)
    nxt, prv = (i + 1) % n, (i - 1) % n
    D1 = sparse.csr_matrix((np.concatenate([np.ones(n), -np.ones(n)]), (np.concatenate([i, i]),
                                                                         np.concatenate([nxt, i]))), shape=(n, n))
    # second differences on the cells' own lengths: (x_{i+1} - x_i) / d_i - (x_i - x_{i-1}) / d_{i-1}
    D2 = sparse.csr_matrix((np.concatenate([1 / d, -1 / d - 1 / d[prv], 1 / d[prv]]),
                            (np.concatenate([i, i, i]), np.concatenate([nxt, i, prv]))), shape=(n, n))
    hbar = 0.5 * (d + d[prv])

    def lap(X: np.ndarray) -> float:
        v = np.sqrt(X)
        return float(np.sum(2 * d / (v + v[nxt])))

    def grad(X: np.ndarray) -> np.ndarray:
        v = np.sqrt(X)
        w = -2 * d / (v + v[nxt]) ** 2  # d lap / d v_i and d v_{i+1} of each cell
        gv = w + w[prv]
        return gv / (2 * v)

    rho = 0.5
    best = lap(X)
    for _ in range(iterations):
        v = np.sqrt(X)
        # jerk rows: |2 a_i - 2 a_{i-1}| <= 2 j_max hbar / v_i (hbar / v_i s between the cells' middles), the
        # right side's tangent in x (it is convex in x) below it: an inner approximation
        r = 2.0 * j_max * hbar / v
        dr = -j_max * hbar / v ** 3
        A_j = sparse.vstack([D2 - sparse.diags(dr), -D2 - sparse.diags(dr)])
        b_j = np.concatenate([r - dr * X, r - dr * X])
        A = sparse.vstack([D1, -D1, A_j]).tocsr()
        b = np.concatenate([2 * a_max * d, 2 * a_max * d, b_j])
        lo = np.maximum(X * (1 - rho), 1e-12)
        up = np.minimum(X * (1 + rho) + 1e-9, hi)
        res = linprog(grad(X), A_ub=A, b_ub=b, bounds=np.column_stack([lo, up]), method="highs")
        if res.status != 0:
            rho *= 0.5
            continue
        cand = np.minimum(res.x, hi)
        t = lap(cand)
        if t < best - 1e-12 * best:
            X, best = cand, t
            rho = min(rho * 1.5, 0.5)
        else:
            rho *= 0.5
            if rho < 1e-7:
                break
    return best


def cases() -> list[tuple[str, np.ndarray, np.ndarray, float, float, float]]:
    rng = np.random.default_rng(2025)
    out = []
    L = 600.0
    out.append(("one speed change", np.array([0.0, 350.0, L]), np.array([20.0, 5.0]), 1.0, 0.5, L))
    out.append(("two corners", np.array([0.0, 0.0, 300.0, 300.0, L]), np.array([0.5, 15.0, 0.5, 15.0]), 1.0, 1.0, L))
    for k in range(4):
        J = 40
        caps = np.where(rng.random(J) < 0.3, rng.uniform(2.0, 20.0, J), 20.0)
        out.append((f"random plan {k}", np.linspace(0.0, L, J + 1), caps, float(rng.uniform(0.5, 2.0)),
                    float(rng.uniform(0.3, 2.0)), L))
    return out


def main() -> int:
    print(f"{'case':<18} {'a_max lap':>10} {'optimum':>10} {'s-curve':>10} {'gap %':>7} {'time s':>7}")
    gaps = []
    for name, b, c, a, j, L in cases():
        t0 = time.perf_counter()
        env = limit_caps(b, c, a, L).cycle_time
        sc = jerk_limit(b, c, a, j, L).cycle_time
        opt = optimum(b, c, a, j, L)
        gap = 100 * (sc - opt) / opt
        gaps.append(gap)
        print(f"{name:<18} {env:10.3f} {opt:10.3f} {sc:10.3f} {gap:7.2f} {time.perf_counter() - t0:7.1f}")
    print(f"largest gap of the S-curve over the numerical optimum: {max(gaps):.2f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
