"""The first-order LP through PuLP, for any overlap pattern (HiGHS in-process by default, CBC selectable).

Corrected form, solved lexicographically:

1. minimise B  s.t.  p_i (T - tau_i) <= B,  tau_i - kappa_i T >= 0,  1/v_max <= alpha_j <= 1/v_min;
2. minimise T  s.t.  the same rows with B <= B* (1 + 1e-9) + 1e-12.

The result is made canonical by averaging alpha over segments whose overlap columns are equal (a change
within such a group changes no row), then clipping to the bounds.

Published form (the authors' code): a single stage, minimise B >= 0 s.t. p_i T - c_i tau_i <= B and
the stability rows. Under the stability rows every peak row is <= 0, so B = 0 at every feasible point
and the solver returns an arbitrary feasible vertex: that result depends on the solver and is not
canonical.

Solvers and expressions come from :mod:`sensorsched.lp` (``solve``: HiGHS in-process or CBC, a
PlanningError on any status but optimal; ``affine``: coefficients as Python floats).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import pulp

from sensorsched.lp import affine, solve

from .model import AccumulationModel

__all__ = ["solve_pulp", "canonical"]


def _expr(pairs: list[tuple[pulp.LpVariable, float]]) -> pulp.LpAffineExpression:
    return affine([(v, c) for v, c in pairs if c != 0.0])


def _rows(model: AccumulationModel) -> tuple[list[dict[int, float]], int]:
    m = model.overlaps
    rows = []
    for i in range(m.shape[0]):
        lo, hi = m.indptr[i], m.indptr[i + 1]
        rows.append({int(j): float(v) for j, v in zip(m.indices[lo:hi], m.data[lo:hi], strict=True)})
    return rows, m.shape[1]


def _groups(model: AccumulationModel, tol: float = 1e-9) -> list[list[int]]:
    """Segments whose overlap columns are equal (to ``tol`` of a segment), in order of first segment."""
    m = model.overlaps.tocsc()
    groups: dict[tuple, list[int]] = {}
    for j in range(m.shape[1]):
        lo, hi = m.indptr[j], m.indptr[j + 1]
        q = np.rint(m.data[lo:hi] / (tol * model.seg)).astype(np.int64)
        groups.setdefault(tuple(zip(m.indices[lo:hi].tolist(), q.tolist(), strict=True)), []).append(j)
    return list(groups.values())


def solve_pulp(model: AccumulationModel, *, form: Literal["corrected", "published"] = "corrected",
               solver_name: str = "highs") -> tuple[np.ndarray, float]:
    """Solve the first-order LP; returns (alpha of shape (J,) in s/m, the first-stage optimum B).

    The corrected form is solved over one variable per group of segments with equal overlap columns
    (the free segments form one group, each region's fully covered segments another): averaging any
    optimum over such a group keeps it feasible and optimal, so the smaller LP has the same optimum and
    gives the canonical profile directly. The published form keeps one variable per segment, as the
    authors' code does.
    """
    if form == "corrected":
        return _solve_grouped(model, solver_name)
    rows, J = _rows(model)
    s, p, c, kappa = model.seg, model.p, model.c, model.kappa
    a = [pulp.LpVariable(f"a{j:05d}", lowBound=model.a_min, upBound=model.a_max) for j in range(J)]
    B = pulp.LpVariable("B", lowBound=0.0 if form == "published" else None)

    def stability(prob: pulp.LpProblem) -> None:
        for i, r in enumerate(rows):
            if kappa[i] > 0:
                coef = [(a[j], r.get(j, 0.0) - float(kappa[i]) * s) for j in range(J)]
                prob += _expr(coef) >= 0.0, f"stable{i}"

    def peaks(prob: pulp.LpProblem, bound: pulp.LpVariable | float) -> None:
        for i, r in enumerate(rows):
            if form == "published":
                coef = [(a[j], float(p[i]) * s - float(c[i]) * r.get(j, 0.0)) for j in range(J)]
            else:
                if p[i] == 0:
                    continue
                coef = [(a[j], float(p[i]) * (s - r.get(j, 0.0))) for j in range(J)]
            prob += _expr(coef) - bound <= 0.0, f"peak{i}"

    prob = pulp.LpProblem("first_order_peak", pulp.LpMinimize)
    prob += pulp.LpAffineExpression([(B, 1.0)])
    peaks(prob, B)
    stability(prob)
    solve(prob, solver_name, what="first-order LP (minimise the peak)")
    b_star = float(B.varValue)
    if form == "published":
        return np.array([float(v.varValue) for v in a]), b_star
    prob2 = pulp.LpProblem("first_order_time", pulp.LpMinimize)
    prob2 += _expr([(v, s) for v in a])
    peaks(prob2, b_star * (1 + 1e-9) + 1e-12)
    stability(prob2)
    solve(prob2, solver_name, what="first-order LP (minimise the cycle time)")
    return np.array([float(v.varValue) for v in a]), b_star


def _solve_grouped(model: AccumulationModel, solver_name: str) -> tuple[np.ndarray, float]:
    groups = _groups(model)
    m = model.overlaps.tocsr()
    s, p, kappa = model.seg, model.p, model.kappa
    G = len(groups)
    member = np.zeros(m.shape[1], dtype=np.int64)
    for g, cols in enumerate(groups):
        member[cols] = g
    # per region: its groups and their overlaps (m); regions touch a few groups each, so with the cycle
    # time as a variable of its own every row is short and the LP stays sparse for thousands of points
    per_row: list[dict[int, float]] = []
    for i in range(m.shape[0]):
        row: dict[int, float] = {}
        for j, v in zip(m.indices[m.indptr[i]:m.indptr[i + 1]], m.data[m.indptr[i]:m.indptr[i + 1]], strict=True):
            row[int(member[j])] = row.get(int(member[j]), 0.0) + float(v)
        per_row.append(row)
    a = [pulp.LpVariable(f"g{g:05d}", lowBound=model.a_min, upBound=model.a_max) for g in range(G)]
    T = pulp.LpVariable("T")
    B = pulp.LpVariable("B")

    def rows(prob: pulp.LpProblem, bound: pulp.LpVariable | float) -> None:
        prob += _expr([(a[g], s * len(groups[g])) for g in range(G)]) - T == 0.0, "cycle"
        for i, row in enumerate(per_row):
            tau = [(a[g], o) for g, o in row.items()]
            if kappa[i] > 0:
                prob += _expr(tau) - float(kappa[i]) * T >= 0.0, f"stable{i}"
            if p[i] != 0:
                prob += float(p[i]) * T - _expr([(v, float(p[i]) * o) for v, o in tau]) - bound <= 0.0, f"peak{i}"

    prob = pulp.LpProblem("first_order_peak", pulp.LpMinimize)
    prob += pulp.LpAffineExpression([(B, 1.0)])
    rows(prob, B)
    solve(prob, solver_name, what="first-order LP (minimise the peak)")
    b_star = float(B.varValue)
    prob2 = pulp.LpProblem("first_order_time", pulp.LpMinimize)
    prob2 += pulp.LpAffineExpression([(T, 1.0)])
    # the solvers meet rows to ~1e-7 relative: stage 2 may need that much room above stage 1's optimum
    rows(prob2, b_star * (1 + 1e-7) + 1e-10)
    solve(prob2, solver_name, what="first-order LP (minimise the cycle time)")
    alpha = np.empty(m.shape[1])
    for g, cols in enumerate(groups):
        alpha[cols] = float(a[g].varValue)
    return alpha, b_star


def canonical(alpha: np.ndarray, model: AccumulationModel, tol: float = 1e-9) -> np.ndarray:
    """Average ``alpha`` over segments with equal overlap columns (to ``tol`` of a segment) and clip.

    Such segments enter every row with the same coefficients, so averaging changes no row value and the
    result no longer depends on which optimal vertex the solver returned.
    """
    m = model.overlaps.tocsc()
    J = m.shape[1]
    keys = []
    for j in range(J):
        lo, hi = m.indptr[j], m.indptr[j + 1]
        q = np.rint(m.data[lo:hi] / (tol * model.seg)).astype(np.int64)
        keys.append(tuple(zip(m.indices[lo:hi].tolist(), q.tolist(), strict=True)))
    out = np.array(alpha, dtype=float)
    groups: dict[tuple, list[int]] = {}
    for j, k in enumerate(keys):
        groups.setdefault(k, []).append(j)
    for cols in groups.values():
        out[cols] = out[cols].mean()
    return np.clip(out, model.a_min, model.a_max)
