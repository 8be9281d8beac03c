"""The accelerator: Greedy Knockdown with the same result, bit for bit, at a fraction of the cost.

The readable algorithm (:func:`..greedy.knockdown` on :class:`..bound.Peaks` and the end tests of
:mod:`..end`) is the definition; this package gives the same dwell counts, peaks, values and step
counts, which the tests check on every paper scenario and on random ones:

:mod:`.table`
    :class:`~.table.PeakTable`, the peak oracle with the powers tabulated once per plan, and a closed
    form of the peak that decides most comparisons with a level.
:mod:`.end`
    :func:`~.end.cannot_beat_max`, the ``max`` rule's safe end test on the table and the closed form.
:mod:`.few`
    :func:`~.few.greedy_few`, the whole path in Python floats for up to
    :data:`~.few.SCALAR_POINTS` points with the ``max`` rule (the paper's N <= 8).

:func:`greedy` picks among them; :func:`greedy_knockdown` (what the scheduler calls unless
``accelerate: false``) runs it for the cycle models it :func:`covers`, and the readable
:func:`..greedy.readable` for the others: the paper's Eq. 18, Eq. 18 with the braking of every dwell
(:class:`..cycle.BrakingCycle`, a vehicle with an acceleration limit) and with the vehicle's turns and jerk
limit too (:class:`..cycle.TurnCycle`). The table does not depend on the cycle model, and the end test's
proofs need only what these models give: a cycle time that is the rest's time plus one term per point, grows
with every dwell count, and each point's term at least d_i / rate. The Python-float path inlines Eq. 18 and stays
with it; with braking the readable loop runs on the table and the accelerated end test.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..cycle import BrakingCycle, CycleModel, TurnCycle
from ..end import cannot_beat_budget, end_condition
from ..gap import Gap
from ..greedy import GreedyResult, Reduce, Rule, knockdown, make_rule, readable, search_of, trivial
from . import few
from .end import cannot_beat_max
from .table import PeakTable

__all__ = ["greedy", "greedy_knockdown", "covers", "PeakTable"]


def greedy_knockdown(
    W: np.ndarray,
    V: np.ndarray,
    cycle: CycleModel,
    capacity: np.ndarray,
    *,
    rule: Rule = "max",
    reduce: Reduce | None = None,
    gap: str | Gap = "corrected",
    max_depth: int | None = None,
    end: Literal["safe", "exhaust"] = "safe",
    max_steps: int = 1_000_000,
    drift: np.ndarray | None = None,
) -> GreedyResult:
    """:func:`..greedy.greedy_knockdown`, the same result bit for bit, on the accelerator where it
    :func:`covers` the cycle model and the points have no drift, else on the readable pieces."""
    s = search_of(W, V, capacity, reduce=reduce, gap=gap, max_depth=max_depth, end=end, drift=drift)
    if s.active.size == 0:
        return trivial(s, cycle)
    if s.drift is None and covers(cycle):
        return greedy(s.W, s.V, cycle, s.capacity, s.active, rule=rule, objective=s.objective, default=s.default,
                      gap=s.gap, max_depth=max_depth, end=end, max_steps=max_steps)
    return readable(s, cycle, rule=rule, max_depth=max_depth, end=end, max_steps=max_steps)


def covers(cycle: CycleModel) -> bool:
    """Whether the accelerator gives the readable path's result for this cycle model (module docstring)."""
    return type(cycle) in (CycleModel, BrakingCycle, TurnCycle)


def greedy(W: np.ndarray, V: np.ndarray, cycle: CycleModel, capacity: np.ndarray, active: np.ndarray, *,
           rule: Rule, objective: Reduce, default: bool, gap: Gap, max_depth: int | None, end: str,
           max_steps: int) -> GreedyResult:
    """:func:`..greedy.greedy_knockdown` for points with some W_i > 0 (``active``), accelerated.

    ``objective``: of the active peaks; ``default``: it is the default (max), so that the Python-float
    path may take the ``max`` rule. Other arguments as there, already checked.
    """
    table = PeakTable(W, V, cycle.rate, gap, capacity)
    if (rule == "max" and default and cycle.eq18 and W.size <= few.SCALAR_POINTS and gap.safe_end
            and W.min() >= 0):
        return few.greedy_few(table, cycle, capacity, active, gap, end, max_depth, max_steps)
    if rule == "max":
        def cannot_beat(d: np.ndarray, best: float) -> bool:
            return cannot_beat_max(table, d, capacity, active, cycle, best)
    else:
        def cannot_beat(d: np.ndarray, best: float) -> bool:
            return cannot_beat_budget(table, d, capacity, active, cycle, best, objective)
    return knockdown(table, cycle, make_rule(rule, active, capacity, objective, table, cycle),
                     end_condition(end, max_depth, cannot_beat), max_steps=max_steps)
