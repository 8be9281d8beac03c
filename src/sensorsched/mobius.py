"""The scalar Kalman variance maps as 2x2 Mobius matrices, and the fixed point of a cycle of them.

For one point with observation noise V and process noise W per second, the two steps of the filter are
linear-fractional maps of the variance p:

- the update u(p) = p V / (p + V), the matrix U = [[1, 0], [1/V, 1]];
- growth for s seconds g_s(p) = p + s W, the matrix G(s W) = [[1, s W], [0, 1]]; with a drift a (the
  point's own dynamics x' = a x + w) the growth is the affine map p -> e^{2 a s} p + q(s), the matrix
  [[e^{2 a s}, q(s)], [0, 1]] (:func:`affine`).

A matrix [[m11, m12], [m21, m22]] acts as p -> (m11 p + m12) / (m21 p + m22); composing maps multiplies
matrices (the rightmost acts first), and scaling a matrix does not change its map. Both forms above have
determinant one, and every product is rescaled to unit largest entry, so nothing overflows however many
steps are composed (the form [[V, 0], [1, V]] of the update overflows from about 150 updates on).

The periodic steady state of a cycle M is the positive fixed point of p = M(p), the positive root of
m21 p^2 + (m22 - m11) p - m12 = 0 (:func:`fixed_point`). This is the worst-case peak of Lemma 3
(Eq. 17, corrected) when M is a cycle of observations and growths, and the exact steady state of a point
under a periodic observation pattern in the diagonal-W exact evaluator.

Matrices are stacked on axis 0 as (m11, m12, m21, m22), shape (4,) + batch; every function works on any
batch shape.
"""

from __future__ import annotations

import numpy as np

__all__ = ["identity", "update", "growth", "affine", "mul", "rescale", "then_update", "then_grow", "then_affine",
           "fixed_point", "apply"]


def identity(shape: tuple[int, ...] = ()) -> np.ndarray:
    """The identity map, (4,) + shape."""
    out = np.zeros((4,) + tuple(shape))
    out[0] = 1.0
    out[3] = 1.0
    return out


def update(V: np.ndarray | float) -> np.ndarray:
    """U = [[1, 0], [1/V, 1]]: the Kalman update p -> p V / (p + V); (4,) + shape of V."""
    iv = 1.0 / np.asarray(V, dtype=float)
    one = np.ones(iv.shape)
    return np.stack([one, np.zeros(iv.shape), iv, one])


def growth(sW: np.ndarray | float) -> np.ndarray:
    """G = [[1, s W], [0, 1]]: growth p -> p + s W for s seconds (pass the product s W); (4,) + shape."""
    g = np.asarray(sW, dtype=float)
    one = np.ones(g.shape)
    return np.stack([one, g, np.zeros(g.shape), one])


def mul(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The product x y (y acts first): (x11 y11 + x12 y21, x11 y12 + x12 y22, x21 y11 + x22 y21, x21 y12 + x22 y22)."""
    return np.stack([x[0] * y[0] + x[1] * y[2], x[0] * y[1] + x[1] * y[3],
                     x[2] * y[0] + x[3] * y[2], x[2] * y[1] + x[3] * y[3]])


def rescale(x: np.ndarray) -> np.ndarray:
    """x divided by its largest absolute entry (unchanged where every entry is 0): the same map."""
    s = np.maximum(np.maximum(np.abs(x[0]), np.abs(x[1])), np.maximum(np.abs(x[2]), np.abs(x[3])))
    return x / np.where(s > 0, s, 1.0)


def then_update(m: np.ndarray, inv_V: np.ndarray | float) -> np.ndarray:
    """U m: the map m followed by an update with noise 1 / ``inv_V`` (not rescaled)."""
    return np.stack([m[0], m[1], m[2] + m[0] * inv_V, m[3] + m[1] * inv_V])


def then_grow(m: np.ndarray, sW: np.ndarray | float) -> np.ndarray:
    """G(s W) m: the map m followed by growth s W (not rescaled)."""
    return np.stack([m[0] + sW * m[2], m[1] + sW * m[3], m[2], m[3]])


def affine(scale: np.ndarray | float, shift: np.ndarray | float) -> np.ndarray:
    """[[scale, shift], [0, 1]]: the map p -> scale p + shift. With a drift a, s seconds of a point's
    dynamics are scale = e^{2 a s}, shift = W s exprel(2 a s) (:mod:`sensorsched.discretise`)."""
    sc = np.asarray(scale, dtype=float)
    sh = np.broadcast_to(np.asarray(shift, dtype=float), sc.shape)
    return np.stack([sc, sh, np.zeros(sc.shape), np.ones(sc.shape)])


def then_affine(m: np.ndarray, scale: np.ndarray | float, shift: np.ndarray | float) -> np.ndarray:
    """[[scale, shift], [0, 1]] m: the map m followed by p -> scale p + shift (not rescaled)."""
    return np.stack([scale * m[0] + shift * m[2], scale * m[1] + shift * m[3], m[2], m[3]])


def fixed_point(m: np.ndarray) -> np.ndarray:
    """The positive fixed point of the map m: the positive root of m21 p^2 + (m22 - m11) p - m12 = 0.

    With a = m11 - m22 and r = sqrt(a^2 + 4 m12 m21): (a + r) / (2 m21) for a >= 0, else the same root
    as 2 m12 / (r - a); neither form cancels. For the cycles of this module m12, m21 >= 0, and the root
    is 0 when m12 = 0 (no growth).
    """
    a = m[0] - m[3]
    root = np.sqrt(a * a + 4.0 * m[1] * m[2])
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(a >= 0, (a + root) / (2.0 * m[2]), 2.0 * m[1] / (root - a))


def apply(m: np.ndarray, p: np.ndarray | float) -> np.ndarray:
    """The map m applied to p: (m11 p + m12) / (m21 p + m22)."""
    return (m[0] * p + m[1]) / (m[2] * p + m[3])
