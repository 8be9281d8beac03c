"""Linear programs shared by LP-based schedulers: solver choice, error handling, and the robust LP.

The robust LP is the paper's Eq. 19 with its inequalities corrected: over the J inverse speeds
alpha_j (s/m) of equal segments of length L / J,

    minimise    sum_j alpha_j
    subject to  sum_j alpha_j |segment_j ∩ F_i| >= required_time_i      for every point i,
                1 / v_max <= alpha_j <= 1 / v_min                        for every segment j.

A segment that straddles a region boundary counts with its overlap length only. :func:`min_time_profile`
solves it in closed form when no segment touches two regions (the LP then separates by region) and with
PuLP otherwise, and returns a canonical optimum that satisfies every dwell row exactly in floating point.

Solvers are PuLP's: ``"highs"`` (the default) runs HiGHS in-process through ``highspy``;
``"cbc"`` runs the CBC binary bundled with PuLP. Coefficients are always Python floats.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

if TYPE_CHECKING:
    import pulp
    from scipy import sparse
else:  # imported on first use: loading the plugins that use this module (validate, plugins) needs neither
    from ._lazy import LazyModule

    pulp = LazyModule("pulp")
    sparse = LazyModule("scipy.sparse")

from .errors import PlanningError
from .problem import Problem

__all__ = [
    "SOLVERS",
    "LpMethod",
    "SolverName",
    "solver",
    "solve",
    "new_highs",
    "affine",
    "region_times",
    "region_capacity",
    "shared_segments",
    "min_time_profile",
]

SolverName = Literal["highs", "cbc"]
LpMethod = Literal["auto", "closed-form", "pulp"]
SOLVERS: tuple[str, ...] = ("highs", "cbc")

#: Safety margin on every dwell row, in units of the spacing of floats at the longest possible cycle
#: time L / v_min: the profile's own arithmetic (cumulative boundary times) then still sees at least
#: the required time. It is dropped where a region has no headroom left (dwell at its v_min capacity).
_MARGIN_ULPS = 64.0
#: Overlaps within this fraction of a segment's length count as equal (tie groups of the closed form).
_TIE = 1e-9
#: Solver values within this relative distance of a speed bound are snapped onto it.
_SNAP = 1e-9


_BANNER_SILENCED = False


def _silence_highs_banner() -> None:
    """HiGHS prints a copyright banner to file descriptor 1 when the first Highs object of a process is
    made, whatever its options; make that first object once with the descriptor pointed at /dev/null."""
    global _BANNER_SILENCED
    if _BANNER_SILENCED:
        return
    _BANNER_SILENCED = True
    try:
        import highspy
    except ImportError:
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            highspy.Highs()  # type: ignore[no-untyped-call]
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def solver(name: str = "highs") -> pulp.LpSolver:
    """The PuLP solver called ``name``: ``"highs"`` (HiGHS in-process via highspy) or ``"cbc"``.

    Raises
    ------
    PlanningError
        For an unknown name, or a solver that is not available in this environment.
    """
    if name == "highs":
        _silence_highs_banner()
        s: pulp.LpSolver = pulp.HiGHS(msg=False)
    elif name == "cbc":
        s = pulp.PULP_CBC_CMD(msg=False)
    else:
        raise PlanningError(f"unknown LP solver {name!r}; choose one of {', '.join(SOLVERS)}")
    if not s.available():
        raise PlanningError(f"LP solver {name!r} is not available (install highspy for 'highs')")
    return s


def solve(problem: pulp.LpProblem, name: str = "highs", *, what: str = "LP") -> str:
    """Solve ``problem`` with solver ``name``; return PuLP's status string (always ``"Optimal"``).

    Raises
    ------
    PlanningError
        Naming ``what`` was solved, the solver and its status, when the solve fails or is not optimal.
    """
    s = solver(name)
    try:
        problem.solve(s)
    except pulp.PulpSolverError as e:
        raise PlanningError(f"{what}: solver {name!r} failed: {str(e).splitlines()[0]}") from e
    status = pulp.LpStatus.get(problem.status, str(problem.status))
    if status != "Optimal":
        raise PlanningError(f"{what}: solver {name!r} returned status {status!r}")
    return status


def new_highs() -> Any:
    """A fresh in-process HiGHS instance (``highspy.Highs``) configured as :func:`solver` ``("highs")``
    configures PuLP's: output off, every other option at its default (the banner silenced). A model passed
    to it as PuLP's HiGHS interface passes one solves to the same bits, without PuLP's objects.

    Raises
    ------
    PlanningError
        When highspy is not installed.
    """
    try:
        import highspy
    except ImportError as e:
        raise PlanningError("LP solver 'highs' is not available (install highspy for 'highs')") from e
    _silence_highs_banner()
    h = highspy.Highs()  # type: ignore[no-untyped-call]
    h.setOptionValue("output_flag", False)
    return h


def affine(terms: list[tuple[pulp.LpVariable, float]], constant: float = 0.0) -> pulp.LpAffineExpression:
    """A PuLP affine expression from (variable, coefficient) pairs, coefficients cast to Python floats."""
    return pulp.LpAffineExpression([(v, float(c)) for v, c in terms], constant=float(constant))


def region_times(overlaps: sparse.csr_array, alpha: np.ndarray) -> np.ndarray:
    """Time (s) spent in each region per cycle, sum_j alpha_j |segment_j ∩ F_i|; shape (N,).

    This is the arithmetic in which :func:`min_time_profile` guarantees its dwell rows.
    """
    return np.asarray(overlaps @ np.asarray(alpha, dtype=float), dtype=float)


def region_capacity(problem: Problem, segments: int) -> np.ndarray:
    """The most time (s) each region can get per cycle: every segment it touches at v_min; shape (N,).

    A required time within this (compared in floating point) is feasible for :func:`min_time_profile`.
    """
    ov = problem.segment_overlaps(segments)
    return region_times(ov, np.full(segments, 1.0 / problem.v_min))


def shared_segments(overlaps: sparse.csr_array) -> np.ndarray:
    """Which segments touch two or more regions: bool (J,)."""
    if overlaps.has_canonical_format:  # no duplicate entries: count the nonzero entries of every column
        cols = overlaps.indices[overlaps.data != 0]
        return np.bincount(cols, minlength=overlaps.shape[1]) >= 2
    csc = sparse.csc_array(overlaps)
    csc.eliminate_zeros()
    return np.diff(csc.indptr) >= 2


def _row_time(overlaps: sparse.csr_array, i: int, alpha: np.ndarray) -> float:
    """Time (s) in region i, sum_j alpha_j |segment_j ∩ F_i|: ``region_times(overlaps[[i]], alpha)[0]`` with
    the same sum in the same order (scipy's CSR product adds the row's entries one by one)."""
    a, b = overlaps.indptr[i], overlaps.indptr[i + 1]
    total = 0.0
    for o, x in zip(overlaps.data[a:b].tolist(), alpha[overlaps.indices[a:b]].tolist(), strict=True):
        total += o * x
    return total


def _tie_groups(o: np.ndarray, seg: float) -> Iterator[np.ndarray]:
    """Indices into ``o`` grouped by equal overlap (to _TIE * seg), largest overlap first; one group at a time
    (the callers mostly need only the first)."""
    order = np.argsort(-o, kind="stable")
    vals = o[order].tolist()
    tie = _TIE * seg
    start = 0
    for k in range(1, len(vals)):
        if vals[start] - vals[k] > tie:
            yield order[start:k]
            start = k
    if vals:
        yield order[start:]


def _fill_region(alpha: np.ndarray, cols: np.ndarray, o: np.ndarray, need: float, lo: float, hi: float,
                 seg: float) -> None:
    """Raise alpha on one region's segments from lo by ``need`` seconds of region time, canonically.

    Largest overlap first (fully covered segments first), each tie group raised uniformly, up to hi.
    """
    for g in _tie_groups(o, seg):
        if need <= 0:
            return
        og = float(o[g].sum())
        room = og * (hi - lo)
        if need < room:
            val = lo + need / og
            alpha[cols[g]] = hi if hi - val <= 1e-12 * hi else val  # no rounding-sized gaps below v_min
            return
        alpha[cols[g]] = hi
        need -= room


def _enforce(alpha: np.ndarray, ov: sparse.csr_array, required: np.ndarray, target: np.ndarray,
             hi: float, seg: float) -> int:
    """Nudge alpha up until every dwell row reaches its target exactly in floating point.

    Raises the region's raisable segments with the largest overlap. Returns the number of nudges.
    Raises PlanningError if a row stays below its hard requirement with no headroom left.
    """
    nudges = 0
    for _ in range(200):
        t = region_times(ov, alpha)
        short = np.flatnonzero(t < target)
        if short.size == 0:
            return nudges
        progressed = False
        for i in short:
            cols = ov.indices[ov.indptr[i]:ov.indptr[i + 1]]
            o = ov.data[ov.indptr[i]:ov.indptr[i + 1]]
            room = (alpha[cols] < hi) & (o > 0)
            if not room.any():
                if t[i] < required[i]:
                    raise PlanningError(f"robust LP: point {i} cannot get {required[i]:.12g} s in its "
                                        f"sensing region (at most {t[i]:.12g} s at v_min)")
                target[i] = t[i]  # the margin does not fit; the hard requirement holds
                continue
            sub = np.flatnonzero(room)
            g = sub[next(_tie_groups(o[sub], seg))]
            delta = (target[i] - t[i]) / float(o[g].sum())
            new = np.minimum(alpha[cols[g]] + delta, hi)
            stuck = new <= alpha[cols[g]]
            new[stuck] = np.minimum(np.nextafter(alpha[cols[g]][stuck], np.inf), hi)
            alpha[cols[g]] = new
            nudges += 1
            progressed = True
        if not progressed:
            return nudges
    raise PlanningError("robust LP: the dwell rows did not settle after 200 nudges (numerical trouble)")


def _components(ov: sparse.csr_array) -> tuple[int, np.ndarray]:
    """Connected components of regions linked by shared segments: (count, label per point), labels in the
    order of each component's first point (as scipy's connected_components numbers them)."""
    n = ov.shape[0]
    # link the regions stored one after the other in a column (every stored entry counts)
    rows = np.repeat(np.arange(n), np.diff(ov.indptr))
    by_col = np.argsort(ov.indices, kind="stable")
    c, r = ov.indices[by_col], rows[by_col]
    same = c[1:] == c[:-1]
    parent = list(range(n))

    def root(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b in zip(r[:-1][same].tolist(), r[1:][same].tolist(), strict=True):
        ra, rb = root(a), root(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    number: dict[int, int] = {}
    labels = np.array([number.setdefault(root(i), len(number)) for i in range(n)], dtype=np.int32)
    return len(number), labels


def _check_feasible(required: np.ndarray, capacity: np.ndarray) -> None:
    bad = np.flatnonzero(required > capacity)
    if bad.size:
        i = int(bad[0])
        what = "is never sensed" if capacity[i] == 0 else f"gets at most {capacity[i]:.6g} s at v_min"
        raise PlanningError(f"robust LP infeasible: point {i} needs {required[i]:.6g} s in its sensing "
                            f"region but {what}")


def _solve_pulp(ov: sparse.csr_array, required: np.ndarray, lo: float, hi: float, seg: float,
                name: str, direct: bool = True) -> np.ndarray:
    """The raw LP solution from PuLP: alpha (J,), lo on segments outside every region.

    With ``direct`` (default) and HiGHS the same model goes to highspy without PuLP (:func:`_solve_highs`).
    """
    J = ov.shape[1]
    alpha = np.full(J, lo)
    touched = np.unique(ov.indices[ov.data > 0])
    rows = np.flatnonzero(required > region_times(ov, alpha))
    if rows.size == 0 or touched.size == 0:
        return alpha
    if direct and name == "highs" and ov.has_canonical_format:
        return np.clip(_solve_highs(ov, required, lo, hi, seg, touched, rows, alpha), lo, hi)
    prob = pulp.LpProblem("robust_velocity_eq19", pulp.LpMinimize)
    x = {int(j): pulp.LpVariable(f"a{int(j)}", lowBound=float(lo), upBound=float(hi)) for j in touched}
    prob += affine([(x[j], seg) for j in x])
    for i in rows:
        cols = ov.indices[ov.indptr[i]:ov.indptr[i + 1]]
        o = ov.data[ov.indptr[i]:ov.indptr[i + 1]]
        row = affine([(x[int(j)], float(c)) for j, c in zip(cols, o, strict=True) if c > 0])
        prob += row >= float(required[i]), f"dwell_{int(i)}"
    solve(prob, name, what="robust LP (Eq. 19)")
    for j, v in x.items():
        val = v.value()
        alpha[j] = lo if val is None else float(val)
    return np.clip(alpha, lo, hi)


def _solve_highs(ov: sparse.csr_array, required: np.ndarray, lo: float, hi: float, seg: float,
                 touched: np.ndarray, rows: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """The model of :func:`_solve_pulp` handed to HiGHS directly, exactly as PuLP's HiGHS interface hands it
    over (a column per variable in PuLP's order, sorted by name, then a row per dwell constraint in order,
    its nonzero terms in order), so the solution is the same to the last bit, without PuLP's objects."""
    import highspy

    _silence_highs_banner()
    h = highspy.Highs()  # type: ignore[no-untyped-call]
    h.setOptionValue("output_flag", False)
    order = sorted(touched.tolist(), key=lambda j: f"a{j}")
    index = {j: k for k, j in enumerate(order)}
    m = len(order)
    h.addCols(m, np.full(m, float(seg)), np.full(m, float(lo)), np.full(m, float(hi)), 0, np.zeros(m, np.int32),
              np.zeros(0, np.int32), np.zeros(0))
    starts: list[int] = []
    cols: list[int] = []
    vals: list[float] = []
    for i in rows.tolist():
        a, b = ov.indptr[i], ov.indptr[i + 1]
        starts.append(len(cols))
        for j, c in zip(ov.indices[a:b].tolist(), ov.data[a:b].tolist(), strict=True):
            if c > 0:
                cols.append(index[j])
                vals.append(c)
    h.addRows(len(starts), required[rows].astype(float), np.full(len(starts), highspy.kHighsInf), len(cols),
              np.array(starts, np.int32), np.array(cols, np.int32), np.array(vals, dtype=float))
    h.run()
    status = h.getModelStatus()
    S = highspy.HighsModelStatus
    if status != S.kOptimal:
        what = ("Infeasible" if status in (S.kInfeasible, S.kUnboundedOrInfeasible)
                else "Unbounded" if status == S.kUnbounded else "Not Solved")
        raise PlanningError(f"robust LP (Eq. 19): solver 'highs' returned status {what!r}")
    col = list(h.getSolution().col_value)
    for j in order:
        alpha[j] = float(col[index[j]])
    return alpha


def _canonical_shared(alpha: np.ndarray, ov: sparse.csr_array, cols: np.ndarray, lo: float, hi: float,
                      seg: float) -> None:
    """Make the solver's values on segments shared between regions canonical where the LP allows it.

    Segments with identical overlap columns are interchangeable: they get their mean (which keeps every
    row and the objective). Values within _SNAP of a bound are snapped onto it.
    """
    keys: dict[tuple[Any, ...], list[int]] = {}
    if ov.has_canonical_format:  # the entries of the columns in CSC order, from the CSR arrays
        rows = np.repeat(np.arange(ov.shape[0]), np.diff(ov.indptr))
        keep = np.isin(ov.indices, cols) & (ov.data > 0)
        by_col = np.flatnonzero(keep)[np.argsort(ov.indices[keep], kind="stable")]
        c_of, r_of, v_of = ov.indices[by_col], rows[by_col], ov.data[by_col]
        tie = _TIE * seg
        entries: dict[int, list[tuple[int, int]]] = {int(j): [] for j in cols}
        for j, a, b in zip(c_of.tolist(), r_of.tolist(), v_of.tolist(), strict=True):
            entries[j].append((a, round(b / tie)))
        for j, e in entries.items():
            keys.setdefault(tuple(e), []).append(j)
    else:
        csc = sparse.csc_array(ov)
        for j in cols:
            r = csc.indices[csc.indptr[j]:csc.indptr[j + 1]]
            v = csc.data[csc.indptr[j]:csc.indptr[j + 1]]
            key = tuple((int(a), round(float(b) / (_TIE * seg))) for a, b in zip(r, v, strict=True) if b > 0)
            keys.setdefault(key, []).append(int(j))
    for group in keys.values():
        g = np.array(group)
        alpha[g] = float(np.mean(alpha[g]))
    a = alpha[cols]
    a = np.where(np.abs(a - lo) <= _SNAP * lo, lo, a)
    a = np.where(np.abs(a - hi) <= _SNAP * hi, hi, a)
    alpha[cols] = np.clip(a, lo, hi)


def min_time_profile(
    problem: Problem,
    required_time: np.ndarray,
    segments: int,
    method: LpMethod = "auto",
    solver: str = "highs",
) -> tuple[np.ndarray, dict[str, Any]]:
    """Fastest inverse-speed profile that spends at least ``required_time`` in every sensing region.

    Solves the robust LP (Eq. 19, corrected): minimise the cycle time (L / J) sum_j alpha_j subject to
    sum_j alpha_j |segment_j ∩ F_i| >= required_time_i and 1/v_max <= alpha_j <= 1/v_min.

    Parameters
    ----------
    problem : Problem
        Supplies the sensing regions (through ``segment_overlaps``), ``v_min`` and ``v_max``.
    required_time : array, shape (N,)
        Seconds each point's sensing region must be occupied per cycle (e.g. d_i / rate); entries
        <= 0 impose nothing. Points with several sensing intervals count their total time.
    segments : int
        J, the number of equal segments.
    method : {"auto", "closed-form", "pulp"}
        ``closed-form`` needs every segment to touch at most one region: per region, raise the
        segments with the largest overlap first (fully covered ones first, each group of equal overlap
        uniformly) up to 1/v_min. ``pulp`` solves the LP with ``solver``; ``auto`` (default) uses the
        closed form when it applies and PuLP otherwise.
    solver : {"highs", "cbc"}
        PuLP solver for the ``pulp`` path.

    Returns
    -------
    alpha : array, shape (J,)
        Inverse speeds in s/m. Canonical: independent of the solver. Regions that share no segment with
        another get the closed-form optimum on either path (on the ``pulp`` path the solver's optimum
        is checked to equal it); on segments shared by several regions the solver's optimum is kept,
        with interchangeable segments (identical overlap columns) averaged and values snapped to the
        bounds. Every dwell row holds exactly in floating point in the arithmetic of
        :func:`region_times`, with a margin of a few ulps of L / v_min where the region has headroom.
    info : dict
        ``lp`` ("closed-form" or "pulp"), ``solver`` (name or None), ``cycle_time`` (s),
        ``solver_cycle_time`` (s, the raw solver optimum, or None), ``shared_segments`` (count),
        ``nudges`` (post-processing steps that restored exact dwell rows).

    Raises
    ------
    PlanningError
        When the LP is infeasible (naming the first point whose region cannot hold its required time
        even at v_min), ``closed-form`` is asked for with shared segments, or the solver fails.
    """
    if method not in ("auto", "closed-form", "pulp"):
        raise PlanningError(f"unknown LP method {method!r}; choose auto, closed-form or pulp")
    req = np.asarray(required_time, dtype=float).reshape(-1)
    if req.shape != (problem.N,):
        raise PlanningError(f"required_time has shape {req.shape} for {problem.N} points")
    if not np.all(np.isfinite(req)):
        raise PlanningError("required_time must be finite")
    ov = problem.segment_overlaps(segments)
    L, J = problem.length, int(segments)
    seg = L / J
    lo, hi = 1.0 / float(problem.v_max), 1.0 / float(problem.v_min)
    capacity = region_times(ov, np.full(J, hi))
    _check_feasible(req, capacity)
    shared = shared_segments(ov)
    n_shared = int(shared.sum())
    if method == "closed-form" and n_shared:
        j = int(np.flatnonzero(shared)[0])
        who = ov[:, [j]].nonzero()[0].tolist()
        raise PlanningError("robust LP: the closed form needs every segment to touch at most one region, "
                            f"but {n_shared} segments are shared (segment {j} by points {who}); "
                            "use lp: pulp or auto")
    use_pulp = method == "pulp" or (method == "auto" and n_shared > 0)
    margin = _MARGIN_ULPS * float(np.spacing(L / float(problem.v_min)))
    target = np.where(req > 0, np.minimum(req + margin, capacity), req)

    alpha = np.full(J, lo)
    solver_T = None
    if use_pulp:
        raw = _solve_pulp(ov, req, lo, hi, seg, solver)
        solver_T = float(seg * raw.sum())
        k, label = _components(ov)
        single = np.bincount(label, minlength=k) == 1
        alpha[:] = raw
        shared_cols: list[np.ndarray] = []
        for c in range(k):
            members = np.flatnonzero(label == c)
            cols = np.unique(np.concatenate([ov.indices[ov.indptr[i]:ov.indptr[i + 1]] for i in members]))
            if single[c]:
                i = int(members[0])
                o = ov.data[ov.indptr[i]:ov.indptr[i + 1]]
                alpha[cols] = lo
                _fill_region(alpha, cols, o, float(target[i] - _row_time(ov, i, alpha)), lo, hi, seg)
                cf, sv = float(seg * alpha[cols].sum()), float(seg * raw[cols].sum())
                if cf > sv * (1 + 1e-7) + 1e-9:  # the closed form must be an optimum of the LP
                    raise PlanningError(f"robust LP: closed form for point {i} takes {cf:.12g} s but the "
                                        f"solver found {sv:.12g} s (internal error)")
            elif cols.size:
                shared_cols.append(cols)
        if shared_cols:
            _canonical_shared(alpha, ov, np.unique(np.concatenate(shared_cols)), lo, hi, seg)
    else:
        for i in range(problem.N):
            if target[i] <= 0:
                continue
            cols = ov.indices[ov.indptr[i]:ov.indptr[i + 1]]
            o = ov.data[ov.indptr[i]:ov.indptr[i + 1]]
            _fill_region(alpha, cols, o, float(target[i]) - _row_time(ov, i, alpha), lo, hi, seg)
    nudges = _enforce(alpha, ov, req, target.copy(), hi, seg)
    info: dict[str, Any] = {
        "lp": "pulp" if use_pulp else "closed-form",
        "solver": solver if use_pulp else None,
        "cycle_time": float(seg * alpha.sum()),
        "solver_cycle_time": solver_T,
        "shared_segments": n_shared,
        "nudges": nudges,
    }
    return alpha, info
