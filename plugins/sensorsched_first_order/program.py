"""The first-order LP through PuLP, for any overlap pattern (HiGHS in-process by default, CBC selectable).

Corrected form, solved lexicographically:

1. minimise B  s.t.  p_i (T - tau_i) <= B,  tau_i - kappa_i T >= 0,  1/v_max <= alpha_j <= 1/v_min;
2. minimise T  s.t.  the same rows with B <= B* (1 + 1e-7) + 1e-10 (the solvers meet rows to about
   1e-7 relative, so stage 2 needs that much room above stage 1's optimum).

The result is canonical: the LP has one variable per group of segments with equal overlap columns (a
change within such a group changes no row, so any optimum averaged over a group stays optimal), and
every segment of a group gets the group's value.

Published form (the authors' code): a single stage, minimise B >= 0 s.t. p_i T - c_i tau_i <= B and
the stability rows. Under the stability rows every peak row is <= 0, so B = 0 at every feasible point
and the solver returns an arbitrary feasible vertex: that result depends on the solver and is not
canonical.

Solvers and expressions come from :mod:`sensorsched.lp` (``solve``: HiGHS in-process or CBC, a
PlanningError on any status but optimal; ``affine``: coefficients as Python floats). With HiGHS the
corrected form skips PuLP's objects: the same two models go to highspy directly (``new_highs``), in
PuLP's column, row and term order, so the solution is the same to the last bit; anything but an optimal
solve there is handed back to the PuLP path, which reports it as before.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import pulp

from sensorsched.lp import affine, new_highs, solve

from .model import AccumulationModel

__all__ = ["solve_pulp"]


def _expr(pairs: list[tuple[pulp.LpVariable, float]]) -> pulp.LpAffineExpression:
    return affine([(v, c) for v, c in pairs if c != 0.0])


def _rows(model: AccumulationModel) -> tuple[list[dict[int, float]], int]:
    m = model.overlaps
    rows = []
    for i in range(m.shape[0]):
        lo, hi = m.indptr[i], m.indptr[i + 1]
        rows.append({int(j): float(v) for j, v in zip(m.indices[lo:hi], m.data[lo:hi], strict=True)})
    return rows, m.shape[1]


def _group_of(model: AccumulationModel, tol: float = 1e-9) -> np.ndarray:
    """The group of every segment, shape (J,): segments whose overlap columns are equal (to ``tol`` of a
    segment) share one; groups are numbered in order of their first segment."""
    m = model.overlaps.tocsc()
    J = m.shape[1]
    nnz = np.diff(m.indptr)
    width = int(nnz.max()) if J else 0
    if width == 0:
        return np.zeros(J, dtype=np.int64)
    # a column's key: its (row, overlap in units of tol * seg) pairs, padded with row -1 (never a row)
    q = np.rint(m.data / (tol * model.seg)).astype(np.int64)
    col = np.repeat(np.arange(J), nnz)
    at = 2 * (np.arange(col.size) - m.indptr[col])
    key = np.full((J, 2 * width), -1, dtype=np.int64)
    key[col, at] = m.indices
    key[col, at + 1] = q
    order = np.lexsort(key.T[::-1])  # stable: every run of equal keys starts at its first segment
    ks = key[order]
    new = np.ones(J, dtype=bool)
    new[1:] = np.any(ks[1:] != ks[:-1], axis=1)
    first = order[new]
    rank = np.empty(first.size, dtype=np.int64)
    rank[np.argsort(first)] = np.arange(first.size)
    member = np.empty(J, dtype=np.int64)
    member[order] = rank[np.cumsum(new) - 1]
    return member


def _row_terms(model: AccumulationModel, member: np.ndarray) -> list[dict[int, float]]:
    """Per region: the overlap (m) with each group it touches, in order of first touch, summed in CSR order."""
    m = model.overlaps.tocsr()
    grp, val, ptr = member[m.indices].tolist(), m.data.tolist(), m.indptr.tolist()
    rows = []
    for lo, hi in zip(ptr[:-1], ptr[1:], strict=True):
        row: dict[int, float] = {}
        for g, v in zip(grp[lo:hi], val[lo:hi], strict=True):
            row[g] = row.get(g, 0.0) + v
        rows.append(row)
    return rows


def solve_pulp(model: AccumulationModel, *, form: Literal["corrected", "published"] = "corrected",
               solver_name: str = "highs", direct: bool = True) -> tuple[np.ndarray, float]:
    """Solve the first-order LP; returns (alpha of shape (J,) in s/m, the first-stage optimum B).

    The corrected form is solved over one variable per group of segments with equal overlap columns
    (the free segments form one group, each region's fully covered segments another): averaging any
    optimum over such a group keeps it feasible and optimal, so the smaller LP has the same optimum and
    gives the canonical profile directly. The published form keeps one variable per segment, as the
    authors' code does. With ``direct`` (default) and HiGHS the corrected form's two LPs go to highspy
    without PuLP (:func:`_solve_grouped_highs`): the same models, so the same solution to the last bit.
    """
    if form == "corrected":
        return _solve_grouped(model, solver_name, direct)
    return _solve_published(model, solver_name)


def _solve_published(model: AccumulationModel, solver_name: str) -> tuple[np.ndarray, float]:
    """The authors' single-stage LP over one variable per segment (see the module docstring)."""
    rows, J = _rows(model)
    s, p, c, kappa = model.seg, model.p, model.c, model.kappa
    a = [pulp.LpVariable(f"a{j:05d}", lowBound=model.a_min, upBound=model.a_max) for j in range(J)]
    B = pulp.LpVariable("B", lowBound=0.0)

    def stability(prob: pulp.LpProblem) -> None:
        for i, r in enumerate(rows):
            if kappa[i] > 0:
                coef = [(a[j], r.get(j, 0.0) - float(kappa[i]) * s) for j in range(J)]
                prob += _expr(coef) >= model.extra_of(i), f"stable{i}"

    prob = pulp.LpProblem("first_order_peak", pulp.LpMinimize)
    prob += pulp.LpAffineExpression([(B, 1.0)])
    for i, r in enumerate(rows):
        coef = [(a[j], float(p[i]) * s - float(c[i]) * r.get(j, 0.0)) for j in range(J)]
        prob += _expr(coef) - B <= 0.0, f"peak{i}"
    stability(prob)
    solve(prob, solver_name, what="first-order LP (minimise the peak)")
    return np.array([float(v.varValue) for v in a]), float(B.varValue)


def _solve_grouped(model: AccumulationModel, solver_name: str, direct: bool = True) -> tuple[np.ndarray, float]:
    member = _group_of(model)
    sizes = np.bincount(member).tolist()
    s, p, kappa = model.seg, model.p, model.kappa
    G = len(sizes)
    # per region: its groups and their overlaps (m); regions touch a few groups each, so with the cycle
    # time as a variable of its own every row is short and the LP stays sparse for thousands of points
    per_row = _row_terms(model, member)
    if direct and solver_name == "highs":
        solved = _solve_grouped_highs(model, per_row, sizes)
        if solved is not None:
            values, b_star = solved
            return np.array(values)[member], b_star
    a = [pulp.LpVariable(f"g{g:05d}", lowBound=model.a_min, upBound=model.a_max) for g in range(G)]
    T = pulp.LpVariable("T")
    B = pulp.LpVariable("B")

    def rows(prob: pulp.LpProblem, bound: pulp.LpVariable | float) -> None:
        prob += _expr([(a[g], s * sizes[g]) for g in range(G)]) - T == 0.0, "cycle"
        for i, row in enumerate(per_row):
            tau = [(a[g], o) for g, o in row.items()]
            if kappa[i] > 0:
                prob += _expr(tau) - float(kappa[i]) * T >= model.extra_of(i), f"stable{i}"
            if p[i] != 0:
                prob += float(p[i]) * T - _expr([(v, float(p[i]) * o) for v, o in tau]) - bound <= 0.0, f"peak{i}"

    prob = pulp.LpProblem("first_order_peak", pulp.LpMinimize)
    prob += pulp.LpAffineExpression([(B, 1.0)])
    rows(prob, B)
    solve(prob, solver_name, what="first-order LP (minimise the peak)")
    b_star = float(B.varValue)
    prob2 = pulp.LpProblem("first_order_time", pulp.LpMinimize)
    prob2 += pulp.LpAffineExpression([(T, 1.0)])
    rows(prob2, _stage2_bound(b_star))
    solve(prob2, solver_name, what="first-order LP (minimise the cycle time)")
    return np.array([float(v.varValue) for v in a])[member], b_star


def _stage2_bound(b_star: float) -> float:
    """Stage 2's bound on every peak row, from stage 1's optimum B*."""
    # the solvers meet rows to ~1e-7 relative: stage 2 may need that much room above stage 1's optimum
    return b_star * (1 + 1e-7) + 1e-10


def _solve_grouped_highs(model: AccumulationModel, per_row: list[dict[int, float]],
                         sizes: list[int]) -> tuple[list[float], float] | None:
    """The two LPs of :func:`_solve_grouped` handed to HiGHS directly, as PuLP's HiGHS interface hands them
    over: a column per variable sorted by name (B, T, then the groups; T first in stage 2, where B is a
    number), a row per constraint in order with its terms in the order PuLP's expressions hold them, the
    bounds PuLP derives (-0.0 on the right-hand side of the homogeneous rows). Returns (value of every
    group, B*), or None when a stage is not optimal: the PuLP path then reports it as it always has.
    """
    import highspy

    s, a_min, a_max = model.seg, model.a_min, model.a_max
    p, kappa = model.p.tolist(), model.kappa.tolist()
    G = len(sizes)
    if not all(s * n != 0.0 for n in sizes):
        return None  # a group outside every row would not be a PuLP variable at all
    inf = highspy.kHighsInf
    pos = [0] * G  # position of every group among the group columns
    for k, g in enumerate(sorted(range(G), key=lambda g: f"g{g:05d}")):
        pos[g] = k

    def stage(bound: float | None) -> list[float] | None:
        lead = 2 if bound is None else 1  # columns ahead of the groups: B, T (stage 1) or T (stage 2)
        t_col = lead - 1
        col = [lead + k for k in pos]
        n = lead + G
        cost = np.zeros(n)
        cost[0] = 1.0  # B in stage 1, T in stage 2
        lower = np.array([-inf] * lead + [a_min] * G, dtype=float)
        upper = np.array([inf] * lead + [a_max] * G, dtype=float)
        starts: list[int] = []
        index: list[int] = []
        value: list[float] = []
        row_lo: list[float] = []
        row_up: list[float] = []

        def row(terms: list[tuple[int, float]], lo: float, up: float) -> None:
            starts.append(len(index))
            for j, c in terms:
                index.append(j)
                value.append(c)
            row_lo.append(lo)
            row_up.append(up)

        cycle = [(col[g], s * sizes[g]) for g in range(G)]
        row([t for t in cycle if t[1] != 0.0] + [(t_col, -1.0)], -0.0, -0.0)
        for i, terms in enumerate(per_row):
            if kappa[i] > 0:
                row([(col[g], o) for g, o in terms.items() if o != 0.0] + [(t_col, -kappa[i])],
                    model.extra_of(i) or -0.0, inf)
            if p[i] != 0:
                peak = [(t_col, p[i])] + [(col[g], -(p[i] * o)) for g, o in terms.items() if p[i] * o != 0.0]
                if bound is None:
                    row(peak + [(0, -1.0)], -inf, -0.0)
                else:
                    row(peak, -inf, bound)
        h = new_highs()
        ok = highspy.HighsStatus.kOk
        if (h.addCols(n, cost, lower, upper, 0, np.zeros(n, np.int32), np.zeros(0, np.int32), np.zeros(0)) != ok
                or h.addRows(len(starts), np.array(row_lo), np.array(row_up), len(index),
                             np.array(starts, np.int32), np.array(index, np.int32), np.array(value)) != ok):
            return None  # PuLP adds its rows one by one whatever the status: leave such models to it
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            return None
        return list(h.getSolution().col_value)

    first = stage(None)
    if first is None:
        return None
    b_star = float(first[0])
    second = stage(_stage2_bound(b_star))
    if second is None:
        return None
    return [float(second[1 + k]) for k in pos], b_star
