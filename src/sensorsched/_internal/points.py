"""Random points of interest on the path, with sensing regions that do not overlap.

Two samplers draw positions uniformly in arc length:

``whole-set`` (the default, the paper's)
    Draw all N positions, keep the set only if no two sensing regions overlap, else redraw the whole
    set. The accepted set is uniform over all non-overlapping configurations. The acceptance rate falls
    exponentially with the density of regions, so attempts are bounded.
``sequential``
    Draw one point at a time and redraw only a point whose region overlaps one already placed. Fast even
    for thousands of points, but a *different* distribution: early points are uniform, later ones are
    pushed into the gaps, so configurations are not equally likely. Documented, not a drop-in.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from ..errors import ScenarioError
from ..geometry import PathGrid
from ..intervals import SensingInterval

__all__ = ["draw_positions", "Sampler"]

Sampler = Literal["whole-set", "sequential"]


def _piece_arrays(ivs: tuple[SensingInterval, ...], L: float) -> tuple[np.ndarray, np.ndarray]:
    p = [piece for iv in ivs for piece in iv.pieces(L)]
    return np.array([a for a, _ in p]), np.array([b for _, b in p])


def _clash(a1: np.ndarray, b1: np.ndarray, a2: np.ndarray, b2: np.ndarray) -> bool:
    if a1.size == 0 or a2.size == 0:
        return False
    return bool(np.any((a1[:, None] < b2[None, :]) & (a2[None, :] < b1[:, None])))


def _set_overlaps(all_ivs: list[tuple[SensingInterval, ...]], L: float) -> bool:
    pieces = [(a, b, i) for i, ivs in enumerate(all_ivs) for iv in ivs for a, b in iv.pieces(L)]
    pieces.sort()
    end_max, owner = -np.inf, -1
    for a, b, i in pieces:
        if a < end_max and owner != i:
            return True
        if b > end_max:
            end_max, owner = b, i
    return False


def _check_room(ivs: list[tuple[SensingInterval, ...]], L: float, count: int) -> None:
    total = sum(iv.length(L) for p in ivs for iv in p)
    if total >= L:
        raise ScenarioError(f"scenario.points.count: {count} sensing regions of {total / count:.4g} m on average "
                            f"cannot fit without overlap on a path of {L:.4g} m")


#: what a whole-set sampler says when no set of its draws fits
_NO_SET = ("no set of {count} points without overlapping sensing regions in {max_attempts} attempts; use "
           "points.sampler: sequential (a different distribution) or fewer points")


def _whole_set_homogeneous(grid: PathGrid, count: int, rng: np.random.Generator,
                           max_attempts: int) -> tuple[np.ndarray, list[tuple[SensingInterval, ...]]]:
    """Whole-set rejection when every region is the same interval shifted to its point.

    Then two regions overlap exactly when consecutive sorted positions (circularly) are closer than the
    region length, so a batch of candidate sets is checked at once. Same distribution as one set at a
    time: the first acceptable set of an iid sequence.
    """
    L = float(grid.path.length)
    ell = grid.reference()[0].length(L)
    if count * ell > L:
        raise ScenarioError(f"scenario.points.count: {count} sensing regions of {ell:.4g} m cannot fit without "
                            f"overlap on a path of {L:.4g} m")
    done = 0
    while done < max_attempts:
        b = min(256, max_attempts - done)
        pos = np.sort(rng.uniform(0.0, L, size=(b, count)), axis=1)
        gaps = np.diff(pos, axis=1, append=pos[:, :1] + L) if count > 1 else np.full((b, 1), L)
        ok = np.all(gaps >= ell, axis=1)
        if ok.any():
            p = pos[int(np.argmax(ok))]
            return p, grid.on_path_intervals(p)
        done += b
    raise ScenarioError(_NO_SET.format(count=count, max_attempts=max_attempts))


def draw_positions(
    grid: PathGrid,
    count: int,
    rng: np.random.Generator,
    *,
    sampler: Sampler = "whole-set",
    max_attempts: int = 10_000,
) -> tuple[np.ndarray, list[tuple[SensingInterval, ...]]]:
    """Draw ``count`` arc positions (m, sorted) whose sensing regions do not overlap.

    Returns the positions (shape (N,)) and each point's sensing intervals. Raises ScenarioError after
    ``max_attempts`` rejected sets (whole-set) or rejected draws of one point (sequential).
    """
    L = float(grid.path.length)
    if sampler == "whole-set" and grid.homogeneous and len(grid.reference()) == 1:
        return _whole_set_homogeneous(grid, count, rng, max_attempts)
    if sampler == "whole-set":
        for attempt in range(max_attempts):
            pos = np.sort(rng.uniform(0.0, L, count))
            ivs = grid.on_path_intervals(pos)
            if any(not iv for iv in ivs):
                continue
            if not _set_overlaps(ivs, L):
                return pos, ivs
            if attempt == 0:
                _check_room(ivs, L, count)
        raise ScenarioError(_NO_SET.format(count=count, max_attempts=max_attempts))
    if sampler != "sequential":
        raise ScenarioError(f"unknown sampler {sampler!r}")
    placed: list[tuple[float, tuple[SensingInterval, ...]]] = []
    A, Bd = np.empty(0), np.empty(0)
    batch = 32
    for _ in range(count):
        for attempt in range(0, max_attempts, batch):
            cand = rng.uniform(0.0, L, min(batch, max_attempts - attempt))
            cand_ivs = grid.on_path_intervals(cand)
            chosen = None
            for p, cand_iv in zip(cand, cand_ivs, strict=True):
                if not cand_iv:
                    continue
                a, b = _piece_arrays(cand_iv, L)
                if not _clash(a, b, A, Bd):
                    chosen = (float(p), cand_iv, a, b)
                    break
            if chosen is None and attempt == 0 and any(cand_ivs):
                _check_room(cand_ivs[:1] + [iv for _, iv in placed], L, len(placed) + 1)
            if chosen is not None:
                placed.append((chosen[0], chosen[1]))
                A, Bd = np.concatenate([A, chosen[2]]), np.concatenate([Bd, chosen[3]])
                break
        else:
            raise ScenarioError(
                f"point {len(placed)}: no position free of overlapping sensing regions in {max_attempts} draws"
            )
    placed.sort(key=lambda x: x[0])
    return np.array([p for p, _ in placed]), [ivs for _, ivs in placed]
