"""The planned flight as a multirotor controller takes it: position, velocity, acceleration and yaw in 3-D.

A vehicle at arc position theta(t) of its planned motion (a profile or a trajectory) on a planar path at a
fixed altitude is at p(theta) (m; x east, y north, z up), moves at v(t) along the unit tangent
T = (cos h, sin h, 0) of the path's heading h and accelerates by a(t) T + v^2 kappa N: along the path at
the motion's acceleration a(t), and towards the left normal N = (-sin h, cos h, 0) at v^2 times the
signed curvature kappa = dh / dtheta. Its yaw is the heading (a camera aligned with the direction of
travel), turning at v kappa. At a corner of the path (its heading jumps) the reference turns on the spot:
the controller's tracking error there is part of what the flight measures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sensorsched import Path
from sensorsched.trajectory import Motion, Trajectory

__all__ = ["Reference", "signed_curvature", "speed_along", "flat_at"]


def signed_curvature(path: Path, theta: np.ndarray) -> np.ndarray:
    """Signed curvature dh / dtheta (1/m; > 0 turning left) at ``theta``: the path's own unsigned
    curvature where it gives one, its sign from the change of heading over a millimetre; else the change
    of heading over a millimetre itself. Corners (jumps of heading) count as straight here."""
    d = 1e-3
    L = float(path.length)
    th = np.mod(np.asarray(theta, dtype=float), L)
    dh = np.angle(np.exp(1j * (np.asarray(path.heading(th + d)) - np.asarray(path.heading(th - d)))))
    try:
        k = np.asarray(path.curvature(th), dtype=float)
    except NotImplementedError:
        k = np.abs(dh) / (2 * d)
    jump = np.abs(dh) > max(0.1, 2 * d * float(np.max(k, initial=0.0)) * 10)  # a corner within a millimetre
    return np.where(jump, 0.0, np.sign(dh) * k)  # type: ignore[no-any-return]


def speed_along(motion: Motion, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The planned speed (m/s) at ``theta`` and the acceleration along the path (m/s^2) there."""
    th = np.mod(np.asarray(theta, dtype=float), motion.length)
    if isinstance(motion, Trajectory) and motion.law == "jerk":  # an S-curve: its acceleration varies
        return (np.asarray(motion.speed_at(th), dtype=float),
                np.asarray(motion.acceleration_at(th), dtype=float))  # type: ignore[attr-defined]
    if isinstance(motion, Trajectory):
        v = np.asarray(motion.speed_at(th), dtype=float)
        k = np.clip(np.searchsorted(motion.theta, th, side="right") - 1, 0, motion.theta.size - 2)
        acc = motion.accelerations()[k]
        return v, acc
    seg = motion.length / motion.segments  # type: ignore[attr-defined]
    j = np.minimum((th // seg).astype(np.int64), motion.segments - 1)  # type: ignore[attr-defined]
    return 1.0 / motion.alpha[j], np.zeros_like(th)  # type: ignore[attr-defined]


@dataclass(frozen=True, eq=False)
class Reference:
    """Vehicle flying ``motion`` on ``path`` at ``altitude`` m, from arc ``start`` (m) at t = 0."""

    path: Path
    motion: Motion
    start: float
    altitude: float

    def theta(self, t: np.ndarray) -> np.ndarray:
        """Planned arc position (m, in [0, L)) at times ``t`` (s)."""
        return np.asarray(self.motion.positions(np.array([self.start]), np.atleast_1d(t))[0], dtype=float)

    def distance(self, t: np.ndarray) -> np.ndarray:
        """Planned distance flown since t = 0 (m, unwrapped) at times ``t``, sorted."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        T = float(self.motion.cycle_time)
        L = float(self.motion.length)
        t0 = float(np.asarray(self.motion.time_at(np.mod(self.start, L))))
        laps, rest = np.divmod(t0 + t, T)
        lap0, rest0 = divmod(t0, T)
        arc = np.asarray(self.motion.theta_at(rest), dtype=float)
        arc0 = float(np.asarray(self.motion.theta_at(np.array([rest0])))[0])
        return (laps - lap0) * L + arc - arc0  # type: ignore[no-any-return]

    def table(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """The flat outputs at times ``t`` (S,) s, as arrays: x, x_dot, x_ddot (S, 3), yaw, yaw_dot (S,)."""
        th = self.theta(np.asarray(t, dtype=float))
        p = np.asarray(self.path.position(th), dtype=float)
        h = np.asarray(self.path.heading(th), dtype=float)
        v, a = speed_along(self.motion, th)
        k = signed_curvature(self.path, th)
        zero = np.zeros_like(h)
        tangent = np.stack([np.cos(h), np.sin(h), zero], -1)
        normal = np.stack([-np.sin(h), np.cos(h), zero], -1)
        return {"x": np.column_stack([p, np.full(h.size, self.altitude)]), "x_dot": v[:, None] * tangent,
                "x_ddot": a[:, None] * tangent + (v * v * k)[:, None] * normal, "yaw": h, "yaw_dot": v * k}

    def flat(self, t: float) -> dict[str, np.ndarray | float]:
        """RotorPy's flat outputs at time ``t`` (s): x, x_dot, x_ddot (jerk and snap 0), yaw, yaw_dot."""
        return flat_at(self.table(np.array([t])), 0)


def flat_at(table: dict[str, np.ndarray], s: int) -> dict[str, np.ndarray | float]:
    """Row ``s`` of a :meth:`Reference.table` as RotorPy's flat-output mapping."""
    zero = np.zeros(3)
    return {"x": table["x"][s], "x_dot": table["x_dot"][s], "x_ddot": table["x_ddot"][s], "x_dddot": zero,
            "x_ddddot": zero, "yaw": float(table["yaw"][s]), "yaw_dot": float(table["yaw_dot"][s]), "yaw_ddot": 0.0}
