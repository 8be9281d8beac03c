"""The ProcessModel contract: W of shape (N,) or (N, N), symmetric PSD, drawn from the given generator only."""

from __future__ import annotations

import random

import numpy as np

from ..interfaces import ProcessModel
from ..problem import PointSet
from ._common import is_component
from ._core import fail, register, register_context, tol
from ._fixtures import point_set, seeded_rng

__all__ = ["ProcessContext", "SYMMETRY_TOL", "PSD_TOL"]

#: |W - W^T| may not exceed this times max(1, max |W|) (as when a trial is built).
SYMMETRY_TOL = 1e-12
#: The smallest eigenvalue of W may not be below minus this times max(1, max |W|) (as when a trial is built).
PSD_TOL = 1e-10


@register_context("process", ("n",))
class ProcessContext:
    """``n`` points spread along the tiny problem's circle, and W drawn once with a seeded generator."""

    def __init__(self, process: ProcessModel, *, n: int = 5):
        if not (isinstance(n, int) and n >= 1):
            raise TypeError(f"n must be a whole number of points >= 1, got {n!r}")
        self.process, self.n = process, n
        self._W: np.ndarray | None = None

    def points(self) -> PointSet:
        return point_set(self.n)

    @property
    def W(self) -> np.ndarray:
        if self._W is None:
            self._W = np.asarray(self.process.covariance(self.points(), seeded_rng(1)))
        return self._W

    def well_shaped(self) -> bool:
        W = self.W
        return W.shape in ((self.n,), (self.n, self.n)) and np.issubdtype(W.dtype, np.number) \
            and not np.iscomplexobj(W)


@register("process:is-component")
def check_process_is_component(process: ProcessModel, ctx: ProcessContext) -> None:
    """Subclasses sensorsched.ProcessModel, is a frozen dataclass with a non-empty class attribute ``name``."""
    is_component(process, "process")


@register("process:shape")
def check_process_shape(process: ProcessModel, ctx: ProcessContext) -> None:
    """W is a real array of shape (N,) (the variances of a diagonal W) or (N, N)."""
    W, n = ctx.W, ctx.n
    if W.shape not in ((n,), (n, n)):
        fail(f"W for {n} points has shape {W.shape}, not ({n},) or ({n}, {n})")
    if not np.issubdtype(W.dtype, np.number) or np.iscomplexobj(W):
        fail(f"W must be real numbers, got dtype {W.dtype}")


@register("process:finite")
def check_process_finite(process: ProcessModel, ctx: ProcessContext) -> None:
    """Every entry of W is finite."""
    if not ctx.well_shaped():
        return  # process:shape reports it
    W = ctx.W.astype(float)
    bad = ~np.isfinite(W)
    if bad.any():
        fail(f"W has {int(bad.sum())} non-finite entries of {W.size}, e.g. {float(W[bad][0])}")


@register("process:psd")
def check_process_psd(process: ProcessModel, ctx: ProcessContext) -> None:
    """Variances (N,) are >= 0; an (N, N) W is symmetric (to 1e-12 of max(1, max |W|)) and positive
    semi-definite (smallest eigenvalue >= -1e-10 max(1, max |W|))."""
    if not ctx.well_shaped():
        return  # process:shape reports it
    W = ctx.W.astype(float)
    if not np.all(np.isfinite(W)):
        return  # process:finite reports it
    if W.ndim == 1:
        if np.any(W < 0):
            k = int(np.argmin(W))
            fail(f"variances must be >= 0, but W[{k}] = {float(W[k]):g} ({int((W < 0).sum())} negative)")
        return
    scale = max(1.0, float(np.abs(W).max()))
    asym = float(np.abs(W - W.T).max())
    if asym > SYMMETRY_TOL * scale:
        i, j = np.unravel_index(int(np.argmax(np.abs(W - W.T))), W.shape)
        fail(f"W is not symmetric: W[{i}, {j}] - W[{j}, {i}] = {W[i, j] - W[j, i]:.3g} "
             f"(tolerance {tol(SYMMETRY_TOL)} max(1, max |W|) = {SYMMETRY_TOL * scale:.3g})")
    low = float(np.linalg.eigvalsh(0.5 * (W + W.T))[0])
    if low < -PSD_TOL * scale:
        fail(f"W is not positive semi-definite: its smallest eigenvalue is {low:.3g} "
             f"(tolerance -{tol(PSD_TOL)} max(1, max |W|) = {-PSD_TOL * scale:.3g})")


@register("process:seeded")
def check_process_seeded(process: ProcessModel, ctx: ProcessContext) -> None:
    """The generator it is handed is its only source of randomness: two generators in the same state give
    the same W, bit for bit, even when numpy's and Python's global random states differ between the calls."""
    np_state, py_state = np.random.get_state(), random.getstate()
    try:
        np.random.seed(101)
        random.seed(101)
        first = np.asarray(process.covariance(ctx.points(), seeded_rng(1)))
        np.random.seed(202)
        random.seed(202)
        second = np.asarray(process.covariance(ctx.points(), seeded_rng(1)))
    finally:
        np.random.set_state(np_state)
        random.setstate(py_state)
    if first.shape != second.shape:
        fail(f"two generators in the same state gave W of shapes {first.shape} and {second.shape}: draw "
             "randomness only from the rng argument")
    if not np.array_equal(first, second, equal_nan=True):
        diff = np.abs(first.astype(float) - second.astype(float))
        fail(f"two generators in the same state gave W differing in {int((diff > 0).sum())} of {diff.size} "
             f"entries, by up to {np.nanmax(diff):.3g} (they must be equal bit for bit): draw randomness only "
             "from the rng argument")


@register("process:does-not-mutate-input")
def check_process_does_not_mutate_input(process: ProcessModel, ctx: ProcessContext) -> None:
    """covariance leaves the PointSet it is given unchanged."""
    pts = ctx.points()
    xy, pos, L = pts.xy.copy(), pts.position.copy(), pts.path_length
    process.covariance(pts, seeded_rng(1))
    for what, before, after in (("xy", xy, pts.xy), ("position", pos, pts.position)):
        if before.shape != np.shape(after) or not np.array_equal(before, after, equal_nan=True):
            fail(f"covariance changed points.{what} it was given")
    if pts.path_length != L:
        fail(f"covariance changed points.path_length from {L!r} to {pts.path_length!r}")
