"""The Path contract: a closed curve in the plane, parameterised by arc length, with its heading."""

from __future__ import annotations

import math
from functools import cached_property

import numpy as np

from ..interfaces import Path
from ._common import TOL, is_component
from ._core import fail, register, register_context, tol
from ._fixtures import seeded_rng

__all__ = ["PathContext", "CLOSE_TOL", "SPEED_TOL", "LENGTH_TOL", "HEADING_TOL", "CURVATURE_TOL"]

#: position(L) and position(theta + L) must equal position(0) and position(theta) to this times max(1, L) m.
CLOSE_TOL = 1e-9
#: No chord may be longer than its arc step by more than this fraction (position moves at unit speed).
SPEED_TOL = 1e-6
#: The chord sum of the sampled path must match the arc it spans to this fraction.
LENGTH_TOL = 1e-3
#: heading(theta) must point along the direction of motion to this many radians.
HEADING_TOL = 1e-3
_MAX_SAMPLES = 1 << 20


@register_context("path", ("samples",))
class PathContext:
    """The samples the path checks share: ``samples`` + 1 equally spaced arc lengths over [0, L] at least,
    more when the path's ``resolution`` asks for a finer step (at most 2**20)."""

    def __init__(self, path: Path, *, samples: int = 4000):
        if not (isinstance(samples, int) and samples >= 16):
            raise TypeError(f"samples must be a whole number >= 16, got {samples!r}")
        self.path, self.samples = path, samples

    @cached_property
    def length(self) -> float:
        return float(self.path.length)

    @cached_property
    def theta(self) -> np.ndarray:
        """theta_k = k L / n for k = 0 .. n, shape (n + 1,)."""
        L = self.length
        n = self.samples
        try:
            res = float(self.path.resolution)
            if math.isfinite(res) and res > 0:
                n = max(n, min(_MAX_SAMPLES, math.ceil(L / res)))
        except Exception:
            pass
        return np.linspace(0.0, L, n + 1)

    @cached_property
    def positions(self) -> np.ndarray:
        return np.asarray(self.path.position(self.theta), dtype=float)

    @property
    def step(self) -> float:
        return float(self.theta[1] - self.theta[0])

    @property
    def scale(self) -> float:
        return max(1.0, self.length)


@register("path:is-component")
def check_path_is_component(path: Path, ctx: PathContext) -> None:
    """Subclasses sensorsched.Path, is a frozen dataclass with a non-empty class attribute ``name``."""
    is_component(path, "path")


@register("path:length")
def check_path_length(path: Path, ctx: PathContext) -> None:
    """``length`` is a positive finite number of metres."""
    L = path.length
    if not isinstance(L, (int, float, np.integer, np.floating)) or isinstance(L, bool):
        fail(f"length must be a number of metres, got {L!r}")
    if not (math.isfinite(L) and L > 0):
        fail(f"length must be positive and finite, got {L}")


@register("path:resolution")
def check_path_resolution(path: Path, ctx: PathContext) -> None:
    """``resolution`` is a positive finite arc step no longer than the path."""
    r = float(path.resolution)
    if not (math.isfinite(r) and r > 0):
        fail(f"resolution must be a positive finite arc step in m, got {r}")
    if r > ctx.length:
        fail(f"resolution {r:.6g} m is longer than the path ({ctx.length:.6g} m)")


@register("path:shapes")
def check_path_shapes(path: Path, ctx: PathContext) -> None:
    """position(theta) has shape S + (2,) and heading(theta) shape S, for S = (), (5,) and (2, 3)."""
    L = ctx.length
    for shape in ((), (5,), (2, 3)):
        th = np.asarray(seeded_rng(7).uniform(0, L, size=shape))
        p = np.asarray(path.position(th))
        if p.shape != shape + (2,):
            fail(f"position(theta) of shape {shape} returned shape {p.shape}, not {shape + (2,)}")
        h = np.asarray(path.heading(th))
        if h.shape != shape:
            fail(f"heading(theta) of shape {shape} returned shape {h.shape}, not {shape}")


@register("path:finite-position")
def check_path_finite_position(path: Path, ctx: PathContext) -> None:
    """position is finite at every sampled arc length in [0, L]."""
    bad = ~np.all(np.isfinite(ctx.positions), axis=-1)
    if bad.any():
        k = int(np.argmax(bad))
        fail(f"position is not finite at {int(bad.sum())} of {bad.size} sampled arc lengths, "
             f"first at theta = {ctx.theta[k]:.6g} m: {ctx.positions[k]}")


@register("path:finite-heading")
def check_path_finite_heading(path: Path, ctx: PathContext) -> None:
    """heading is finite at every sampled arc length in [0, L)."""
    h = np.asarray(path.heading(ctx.theta[:-1]), dtype=float)
    bad = ~np.isfinite(h)
    if bad.any():
        k = int(np.argmax(bad))
        fail(f"heading is not finite at {int(bad.sum())} of {bad.size} sampled arc lengths, "
             f"first at theta = {ctx.theta[k]:.6g} m: {h[k]}")


@register("path:closed")
def check_path_closed(path: Path, ctx: PathContext) -> None:
    """position(L) equals position(0), and the curve runs on into position(0): the last arc step before L
    ends at position(0), no farther from it than the step."""
    L, atol = ctx.length, CLOSE_TOL * ctx.scale
    p0, pL = (np.asarray(path.position(np.array([0.0, L])), dtype=float))
    gap = float(np.linalg.norm(pL - p0))
    if not gap <= atol:
        fail(f"the path is not closed: position(L) is {gap:.3g} m from position(0) "
             f"(tolerance {atol:.3g} m = {tol(CLOSE_TOL)} max(1, L))")
    h = ctx.step
    seam = float(np.linalg.norm(ctx.positions[-2] - p0))
    if not seam <= h * (1 + SPEED_TOL) + atol:
        fail(f"the path is not closed: position(L - h) is {seam:.6g} m from position(0) for an arc step "
             f"h = {h:.6g} m, {seam / h:.3g} times the step (tolerance {tol(SPEED_TOL)} relative); the curve "
             "jumps where theta wraps")


@register("path:periodic")
def check_path_periodic(path: Path, ctx: PathContext) -> None:
    """theta is taken modulo L: position and heading at theta + L and theta - L equal those at theta."""
    L, atol = ctx.length, CLOSE_TOL * ctx.scale
    th = seeded_rng(11).uniform(0, L, 64)
    p = np.asarray(path.position(th), dtype=float)
    h = np.asarray(path.heading(th), dtype=float)
    p_ok, h_ok = np.all(np.isfinite(p), axis=-1), np.isfinite(h)  # where not, path:finite-* report it
    for shift in (L, -L, 3 * L):
        q = np.asarray(path.position(th + shift), dtype=float)
        d = np.where(p_ok, np.linalg.norm(q - p, axis=-1), 0.0)
        if not np.all(d <= atol):
            k = int(np.argmax(np.where(np.isfinite(d), d, np.inf)))
            fail(f"position(theta {shift / L:+g} L) is {d[k]:.3g} m from position(theta) at theta = "
                 f"{th[k]:.6g} m (tolerance {atol:.3g} m = {tol(CLOSE_TOL)} max(1, L)); theta must be taken "
                 "modulo L")
        g = np.asarray(path.heading(th + shift), dtype=float)
        dh = np.where(h_ok, np.abs(np.angle(np.exp(1j * (g - h)))), 0.0)
        if not np.all(dh <= 1e-6):
            k = int(np.argmax(np.where(np.isfinite(dh), dh, np.inf)))
            fail(f"heading(theta {shift / L:+g} L) differs from heading(theta) by {dh[k]:.3g} rad at theta = "
                 f"{th[k]:.6g} m (tolerance 1e-6 rad); theta must be taken modulo L")


@register("path:arc-length")
def check_path_arc_length(path: Path, ctx: PathContext) -> None:
    """Parameterised by arc length: no chord between neighbouring samples is longer than their arc step."""
    h = ctx.step
    chords = np.linalg.norm(np.diff(ctx.positions[:-1], axis=0), axis=-1)  # the seam is path:closed's
    limit = h * (1 + SPEED_TOL) + TOL * 1e-3 * ctx.scale
    bad = chords > limit  # a non-finite position is path:finite-position's to report
    if bad.any():
        k = int(np.argmax(np.where(bad, chords, -np.inf)))
        fail(f"not parameterised by arc length: position moves {chords[k]:.6g} m over the arc step "
             f"{h:.6g} m from theta = {ctx.theta[k]:.6g} m, a speed of {chords[k] / h:.6g} (m per m of theta; "
             f"tolerance 1 + {tol(SPEED_TOL)}); {int(bad.sum())} of {chords.size} steps are too long")


@register("path:length-matches-curve")
def check_path_length_matches_curve(path: Path, ctx: PathContext) -> None:
    """The chord sum over [0, L - h] matches L - h: ``length`` is the curve's length and position moves at
    unit speed on average."""
    chords = np.linalg.norm(np.diff(ctx.positions[:-1], axis=0), axis=-1)
    if not np.all(np.isfinite(chords)):
        return  # path:finite-position reports it
    arc = float(ctx.theta[-2])
    total = float(chords.sum())
    if not abs(total - arc) <= LENGTH_TOL * arc:
        fail(f"the curve's length does not match: the chord sum over [0, L - h] is {total:.6g} m for an arc "
             f"of {arc:.6g} m, off by {abs(total - arc) / arc * 100:.3g} % (tolerance {LENGTH_TOL * 100:g} %)")


@register("path:heading-direction")
def check_path_heading_direction(path: Path, ctx: PathContext) -> None:
    """heading(theta) is the direction of travel: it points from position(theta) to position(theta + d)
    for a small step d, at 256 random arc lengths."""
    L = ctx.length
    try:
        res = float(path.resolution)
    except Exception:
        res = L / 2048.0
    if not (math.isfinite(res) and res > 0):
        res = L / 2048.0
    d = 1e-4 * min(res, L / 2048.0)
    th = seeded_rng(13).uniform(0, L - d, 256)
    h = np.asarray(path.heading(th), dtype=float)
    step = np.asarray(path.position(th + d), dtype=float) - np.asarray(path.position(th), dtype=float)
    motion = np.arctan2(step[..., 1], step[..., 0])
    err = np.abs(np.angle(np.exp(1j * (h - motion))))
    err = np.where(np.isfinite(err), err, 0.0)  # non-finite values are path:finite-*'s to report
    if not np.all(err <= HEADING_TOL):
        k = int(np.nanargmax(err))
        fail(f"heading is {err[k]:.3g} rad off the direction of motion at theta = {th[k]:.6g} m "
             f"(heading {h[k]:.6g} rad, motion {motion[k]:.6g} rad; tolerance {tol(HEADING_TOL)} rad)")


#: curvature(theta) must match the curvature of the circle through three nearby positions to this fraction
CURVATURE_TOL = 1e-3


def _circle_curvature(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Curvature 4 area / (|ab| |bc| |ca|) of the circle through three points (shape S + (2,)); shape S."""
    ab, bc, ca = b - a, c - b, a - c
    cross = np.abs(ab[..., 0] * (-ca[..., 1]) - ab[..., 1] * (-ca[..., 0]))
    return 2.0 * cross / (np.linalg.norm(ab, axis=-1) * np.linalg.norm(bc, axis=-1) * np.linalg.norm(ca, axis=-1))


@register("path:curvature")
def check_path_curvature(path: Path, ctx: PathContext) -> None:
    """Only when the path gives its curvature: at 256 random arc lengths away from its curvature breaks
    and corners, curvature(theta) matches the curvature of the circle through position(theta - d),
    position(theta) and position(theta + d), d = 1e-2 min(resolution, L / 2048) (to 1e-3 relative, plus
    what rounding the positions allows, 64 eps max |position| / d^2); each corner's turn is the
    jump of heading across it; max_curvature_over([0, L]) is at least every sampled curvature."""
    L = ctx.length
    try:
        path.curvature(np.zeros(1))
    except NotImplementedError:
        return
    try:
        res = float(path.resolution)
    except Exception:
        res = L / 2048.0
    d = 1e-2 * min(res if math.isfinite(res) and res > 0 else L / 2048.0, L / 2048.0)
    corners = path.corners()
    avoid = np.concatenate([np.asarray(path.curvature_breaks(), dtype=float).reshape(-1),
                            np.array([c.theta for c in corners], dtype=float), [0.0, L]])
    th = seeded_rng(17).uniform(0, L, 512)
    gap = np.abs(th[:, None] - avoid[None, :])
    th = th[np.all(np.minimum(gap, L - gap) > 4 * d, axis=1)][:256]
    k = np.asarray(path.curvature(th), dtype=float)
    if k.shape != th.shape or not np.all(np.isfinite(k) & (k >= 0)):
        fail(f"curvature(theta) must be finite, >= 0 and of theta's shape; got shape {k.shape}, "
             f"min {np.nanmin(k) if k.size else 'none'}")
    p = np.asarray(path.position(np.stack([th - d, th, th + d])), dtype=float)
    num = _circle_curvature(p[0], p[1], p[2])
    err = np.abs(k - num)
    # rounding: the positions' last bits move the middle one off the chord by ~eps |p|, a curvature of eps |p| / d^2
    noise = 64 * np.finfo(float).eps * float(np.max(np.abs(p[np.isfinite(p)]), initial=1.0)) / d ** 2
    allowed = CURVATURE_TOL * np.maximum(k, num) + noise
    if np.any(err > allowed):
        i = int(np.argmax(err - allowed))
        fail(f"curvature({th[i]:.6g} m) is {k[i]:.6g} 1/m, but the circle through the positions {d:.3g} m either "
             f"side has curvature {num[i]:.6g} 1/m (tolerance {tol(CURVATURE_TOL)} relative)")
    for c in corners:
        h = np.asarray(path.heading(np.array([c.theta - d, c.theta + d])), dtype=float)
        jump = abs(float(np.angle(np.exp(1j * (h[1] - h[0])))))
        slack = HEADING_TOL + float(k.max(initial=0.0)) * 2 * d  # the curvature either side turns it too
        if not (0 < c.turn <= math.pi + 1e-12 and abs(jump - c.turn) <= slack):
            fail(f"the corner at theta = {c.theta:.6g} m turns by {c.turn:.6g} rad, but the heading jumps by "
                 f"{jump:.6g} rad across it (tolerance {tol(HEADING_TOL)} rad)")
    top = float(np.asarray(path.max_curvature_over(np.array([0.0]), np.array([L])), dtype=float)[0])
    if not top >= float(k.max(initial=0.0)) * (1 - 1e-9):
        fail(f"max_curvature_over([0, L]) is {top:.6g} 1/m, below the curvature {float(k.max()):.6g} 1/m found "
             "at a sampled arc length")
