"""How an objective acts on a block-diagonal covariance, found by probing it with random matrices.

An objective that acts on a block-diagonal covariance as the maximum over blocks (spectral radius) or
the sum over blocks (trace, log-det) is evaluated block by block; any other objective is evaluated on
the assembled covariance. Which rule holds is checked once per objective (class and repr) on random
block-diagonal matrices, and so is whether an objective is the largest eigenvalue; the answers are
cached for the process.
"""

from __future__ import annotations

import numpy as np

from ...interfaces import Objective

_RULES: dict[tuple[type, str, bool | str], str] = {}  # (objective class, repr, diagonal or test)


def _rule(obj: Objective, diagonal: bool) -> str:
    """``"max"`` or ``"sum"`` when ``obj`` of a block-diagonal covariance is the max or the sum of its
    values on the blocks (checked on random matrices), else ``"other"``."""
    key = (type(obj), repr(obj), diagonal)
    if key in _RULES:
        return _RULES[key]
    rng = np.random.default_rng(12345)
    rule = None
    try:
        for sizes in ((2, 3), (1, 2, 1), (3, 1)):
            blocks = []
            for n in sizes:
                a = rng.standard_normal((n, n + 2))
                blocks.append(a @ a.T / (n + 2) + 0.1 * np.eye(n))
            N = sum(sizes)
            full = np.zeros((N, N))
            o = 0
            for b in blocks:
                full[o : o + b.shape[0], o : o + b.shape[0]] = b
                o += b.shape[0]
            if diagonal:
                parts = [float(obj.of_diagonal(np.diag(b))) for b in blocks]
                whole = float(obj.of_diagonal(np.diag(full)))
            else:
                parts = [float(obj.of_matrix(b)) for b in blocks]
                whole = float(obj.of_matrix(full))
            tol = 1e-10 * max(1.0, abs(whole))
            here = "max" if abs(whole - max(parts)) <= tol else ("sum" if abs(whole - sum(parts)) <= tol else "other")
            if rule is None:
                rule = here
            elif rule != here:
                rule = "other"
    except Exception:  # an objective that cannot take these matrices is evaluated as a whole
        rule = "other"
    _RULES[key] = rule or "other"
    return _RULES[key]


def _spectral(o: Objective) -> bool:
    """Whether ``o`` of a symmetric matrix is its largest eigenvalue (checked on random matrices)."""
    key = (type(o), repr(o), "spectral")
    if key not in _RULES:
        rng = np.random.default_rng(54321)
        ok = True
        try:
            for n in (1, 2, 4):
                a = rng.standard_normal((3, n, n + 1))
                m = a @ np.swapaxes(a, 1, 2) + 0.05 * np.eye(n)
                ok &= bool(np.allclose(o.of_matrix(m), np.linalg.eigvalsh(m)[:, -1], rtol=1e-12, atol=0))
        except Exception:
            ok = False
        _RULES[key] = "yes" if ok else "no"
    return _RULES[key] == "yes"
