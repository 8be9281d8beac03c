"""The Objective contract: a scalar measure of a covariance, batched, diagonal fast path equal to the matrix."""

from __future__ import annotations

import numpy as np

from ..interfaces import Objective
from ._common import TOL, is_component
from ._core import fail, register, register_context, tol
from ._fixtures import seeded_rng

__all__ = ["ObjectiveContext", "BATCH_TOL"]

#: Element b of a batched result must equal the objective of element b alone to this relative tolerance.
BATCH_TOL = 1e-12


@register_context("objective", ())
class ObjectiveContext:
    """The objective checks take no options."""

    def __init__(self, objective: Objective):
        self.objective = objective


def _spd(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.normal(size=(n, n))
    return a @ a.T + 0.1 * np.eye(n)


def _close(a: float, b: float, rtol: float) -> bool:
    if np.isinf(a) or np.isinf(b):
        return bool(a == b)
    return bool(abs(a - b) <= rtol * max(1.0, abs(a), abs(b)))


@register("objective:is-component")
def check_objective_is_component(obj: Objective, ctx: ObjectiveContext) -> None:
    """Subclasses sensorsched.Objective, is a frozen dataclass with a non-empty class attribute ``name``."""
    is_component(obj, "objective")


@register("objective:shapes")
def check_objective_shapes(obj: Objective, ctx: ObjectiveContext) -> None:
    """Only the last axis (axes) is reduced: ``of_diagonal`` of B + (N,) and ``of_matrix`` of B + (N, N)
    return shape B, for B = (), (3,) and (2, 3), and each element equals the objective of that element
    alone (to 1e-12 relative)."""
    rng = seeded_rng(17)
    n = 4
    for batch in ((), (3,), (2, 3)):
        var = rng.uniform(0.1, 5.0, size=batch + (n,))
        cov = np.reshape([_spd(rng, n) for _ in range(int(np.prod(batch, dtype=int)))], batch + (n, n))
        for what, arg, single in (("of_diagonal", var, obj.of_diagonal), ("of_matrix", cov, obj.of_matrix)):
            out = np.asarray(single(arg))
            if out.shape != batch:
                fail(f"{what} of an array of shape {arg.shape} returned shape {out.shape}, not {batch}: reduce "
                     "the last axis (axes) only")
            for idx in np.ndindex(*batch):
                alone = float(np.asarray(single(arg[idx])))
                if not _close(float(out[idx]), alone, BATCH_TOL):
                    fail(f"{what}: element {idx} of a batch of shape {batch} is {float(out[idx])!r}, but the "
                         f"same covariance alone gives {alone!r} (tolerance {tol(BATCH_TOL)} relative)")


@register("objective:diagonal-equals-matrix")
def check_objective_diagonal_equals_matrix(obj: Objective, ctx: ObjectiveContext) -> None:
    """``of_diagonal(var)`` equals ``of_matrix(diag(var))``, on 8 random positive variance vectors of 1 to
    6 points (to 1e-9 relative, absolute below 1)."""
    rng = seeded_rng(19)
    for n in (1, 2, 3, 4, 5, 6, 4, 3):
        var = rng.uniform(0.05, 8.0, size=n)
        d = float(np.asarray(obj.of_diagonal(var)))
        m = float(np.asarray(obj.of_matrix(np.diag(var))))
        if not _close(d, m, TOL):
            fail(f"of_diagonal({np.round(var, 4).tolist()}) is {d!r} but of_matrix of that diagonal matrix is "
                 f"{m!r}, off by {abs(d - m):.3g} (tolerance {tol(TOL)} relative)")


@register("objective:monotone", applies=lambda obj: obj.monotone)
def check_objective_monotone(obj: Objective, ctx: ObjectiveContext) -> None:
    """Declared ``monotone``: adding a positive semi-definite matrix (or non-negative variances) never
    decreases the objective (to 1e-9 relative)."""
    rng = seeded_rng(23)
    n = 4
    for _ in range(8):
        var = rng.uniform(0.05, 5.0, size=n)
        more = var + rng.uniform(0.0, 2.0, size=n) * (rng.uniform(size=n) < 0.7)
        a, b = float(np.asarray(obj.of_diagonal(var))), float(np.asarray(obj.of_diagonal(more)))
        if b < a - TOL * max(1.0, abs(a)):
            fail(f"declares monotone, but raising variances {np.round(var, 4).tolist()} to "
                 f"{np.round(more, 4).tolist()} lowers of_diagonal from {a!r} to {b!r} (tolerance {tol(TOL)} relative)")
        cov = _spd(rng, n)
        u = rng.normal(size=(n, 1 + int(rng.integers(0, n))))
        bigger = cov + u @ u.T
        a, b = float(np.asarray(obj.of_matrix(cov))), float(np.asarray(obj.of_matrix(bigger)))
        if b < a - TOL * max(1.0, abs(a)):
            fail(f"declares monotone, but adding a positive semi-definite matrix lowers of_matrix from {a!r} "
                 f"to {b!r} (tolerance {tol(TOL)} relative)")
