"""The Footprint contract: the region a sensor covers relative to the vehicle's pose."""

from __future__ import annotations

import math

import numpy as np

from ..interfaces import Footprint
from ._common import is_component
from ._core import fail, register, register_context, tol
from ._fixtures import seeded_rng

__all__ = ["FootprintContext", "REACH_MARGIN"]

#: Offsets at least this fraction beyond ``reach`` must be outside.
REACH_MARGIN = 1e-6


@register_context("footprint", ("samples",))
class FootprintContext:
    """``samples`` random offsets and headings (seeded) for the footprint checks."""

    def __init__(self, footprint: Footprint, *, samples: int = 2000):
        if not (isinstance(samples, int) and samples >= 16):
            raise TypeError(f"samples must be a whole number >= 16, got {samples!r}")
        self.footprint, self.samples = footprint, samples


def _contains(fp: Footprint, offset: np.ndarray, heading: np.ndarray) -> np.ndarray:
    out = np.asarray(fp.contains(offset, heading))
    if out.shape != heading.shape:  # the shape itself is footprint:shape's to report
        out = out.reshape(heading.shape) if out.size == heading.size else np.broadcast_to(out, heading.shape)
    return out.astype(bool)


@register("footprint:is-component")
def check_footprint_is_component(fp: Footprint, ctx: FootprintContext) -> None:
    """Subclasses sensorsched.Footprint, is a frozen dataclass with a non-empty class attribute ``name``."""
    is_component(fp, "footprint")


@register("footprint:sizes")
def check_footprint_sizes(fp: Footprint, ctx: FootprintContext) -> None:
    """``reach`` and ``resolution`` are positive and finite, and the resolution is no larger than the
    diameter 2 reach (no feature of the footprint is larger than the disk that holds it)."""
    r, res = float(fp.reach), float(fp.resolution)
    if not (math.isfinite(r) and r > 0):
        fail(f"reach must be a positive finite radius in m, got {r}")
    if not (math.isfinite(res) and res > 0):
        fail(f"resolution must be a positive finite size in m, got {res}")
    if res > 2 * r:
        fail(f"resolution {res:.6g} m is larger than the footprint's diameter 2 reach = {2 * r:.6g} m")


@register("footprint:shape")
def check_footprint_shape(fp: Footprint, ctx: FootprintContext) -> None:
    """contains(offset, heading) returns a boolean array of shape S for offsets S + (2,) and headings S,
    for S = (), (7,) and (2, 3)."""
    r = float(fp.reach)
    rng = seeded_rng(3)
    for shape in ((), (7,), (2, 3)):
        off = rng.uniform(-r, r, size=shape + (2,))
        hd = np.asarray(rng.uniform(0, 2 * np.pi, size=shape))
        out = np.asarray(fp.contains(off, hd))
        if out.shape != shape:
            fail(f"contains() of offsets {off.shape} and headings {hd.shape} returned shape {out.shape}, "
                 f"not {shape}")
        if out.dtype != np.bool_:
            fail(f"contains() must return booleans, got dtype {out.dtype}")


@register("footprint:vehicle-inside")
def check_footprint_vehicle_inside(fp: Footprint, ctx: FootprintContext) -> None:
    """The point right under the vehicle (offset 0) is inside, at every heading."""
    hd = np.linspace(0.0, 2 * np.pi, 16, endpoint=False)
    inside = _contains(fp, np.zeros((hd.size, 2)), hd)
    if not inside.all():
        k = int(np.argmin(inside))
        fail(f"the point under the vehicle (offset 0) is outside at {int((~inside).sum())} of {hd.size} "
             f"headings, e.g. heading {hd[k]:.3g} rad")


@register("footprint:reach")
def check_footprint_reach(fp: Footprint, ctx: FootprintContext) -> None:
    """Nothing beyond ``reach`` is inside: random offsets from (1 + 1e-6) reach to 3 reach, at random
    headings, are all outside."""
    r = float(fp.reach)
    rng = seeded_rng(5)
    n = ctx.samples
    ang = rng.uniform(0, 2 * np.pi, n)
    dist = r * (1 + REACH_MARGIN) + np.concatenate([np.zeros(n // 4), rng.uniform(0, 2 * r, n - n // 4)])
    off = np.stack([np.cos(ang), np.sin(ang)], -1) * dist[:, None]
    hd = rng.uniform(0, 2 * np.pi, n)
    inside = _contains(fp, off, hd)
    if inside.any():
        k = int(np.argmax(np.where(inside, dist, -np.inf)))
        fail(f"contains() is true at {int(inside.sum())} of {n} offsets beyond reach = {r:.6g} m, e.g. at "
             f"({off[k, 0]:.6g}, {off[k, 1]:.6g}) m, {dist[k]:.6g} m away ({(dist[k] / r - 1) * 100:.3g} % beyond "
             f"reach; tolerance {tol(REACH_MARGIN)} relative), heading {hd[k]:.3g} rad")


@register("footprint:heading-relative", applies=lambda fp: fp.heading_relative)
def check_footprint_heading_relative(fp: Footprint, ctx: FootprintContext) -> None:
    """Declared ``heading_relative``: contains depends on the offset in the body frame only, so turning the
    offset and the heading together changes nothing."""
    r = float(fp.reach)
    rng = seeded_rng(9)
    n = ctx.samples
    body = rng.uniform(-1.2 * r, 1.2 * r, size=(n, 2))
    hd = rng.uniform(0, 2 * np.pi, n)
    c, s = np.cos(hd), np.sin(hd)
    world = np.stack([c * body[:, 0] - s * body[:, 1], s * body[:, 0] + c * body[:, 1]], -1)
    a = _contains(fp, body, np.zeros(n))
    b = _contains(fp, world, hd)
    if np.any(a != b):
        k = int(np.argmax(a != b))
        fail(f"declares heading_relative, but turning offset and heading together changes contains() at "
             f"{int((a != b).sum())} of {n} offsets, e.g. body-frame offset ({body[k, 0]:.6g}, {body[k, 1]:.6g}) m "
             f"is {'inside' if a[k] else 'outside'} at heading 0 and {'inside' if b[k] else 'outside'} at heading "
             f"{hd[k]:.3g} rad")
