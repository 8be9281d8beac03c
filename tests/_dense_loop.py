"""An independent re-computation of time-domain rows from ``trials.jsonl`` alone.

Nothing here imports ``sensorsched``: each vehicle is flown from its record (``alpha`` per segment, the
``trajectory`` knots under constant acceleration, or the ``scurve`` knots under constant jerk) from where the
record's ``team_start`` puts it (a team under ``formation``: the lead at theta0 and vehicle v where its plan is
when the lead's is at theta0, i.e. started t_v(start_v) + t_0(theta0) - t_0(start_0) into its cycle; under
``arc-offset``, or a team record without the key: ``(theta0 + start) mod L``), every point is tested at each
sample's position 1e-9 sampling periods later (the tie rule: a sample that close before a boundary crossing
counts as at it)
against its recorded intervals on that vehicle's path, and one textbook Kalman filter runs over the stacked
observations of the whole team (a point seen by two vehicles at one instant gets two rows), with Phi and Q
from Van Loan's block matrix for a drift. The value is the objective's maximum of the prior covariance
over the last ``window`` seconds, infinite when a point that never forgets (W_ii > 0, A_ii >= 0) is seen at
no sample instant of the window (its variance grows without bound).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm


def _arc_times(L: float, alpha=None, knots=None):
    """Knot arcs (m) and the time (s) to reach each from arc 0, plus how to place a time inside a piece."""
    if knots is not None:
        k = np.asarray(knots, dtype=float)
        s, v = k[:, 0], k[:, 1]
        dt = np.where(np.diff(s) > 0, 2 * np.diff(s) / (v[:-1] + v[1:]), 0.0)
        return s, np.concatenate([[0.0], np.cumsum(dt)]), v
    a = np.asarray(alpha, dtype=float)
    s = np.linspace(0.0, L, a.size + 1)
    return s, np.concatenate([[0.0], np.cumsum(a * (L / a.size))]), None


def _arc_at(L, s, tau, v, t):
    """Arc position (m, in [0, L)) of a vehicle that was at arc 0 at time 0, at times ``t`` (s)."""
    T = tau[-1]
    r = np.mod(t, T) if np.isfinite(L) else np.asarray(t, dtype=float)  # a run: never wraps
    j = np.clip(np.searchsorted(tau, r, side="right") - 1, 0, s.size - 2)
    while np.any(live := (tau[j + 1] - tau[j] <= 0) & (j < s.size - 2)):  # zero-length pieces: step over
        j = np.where(live, j + 1, j)
    u = r - tau[j]
    if v is None:  # constant speed in the piece
        x = s[j] + u * (s[j + 1] - s[j]) / (tau[j + 1] - tau[j])
    else:
        ds = s[j + 1] - s[j]
        acc = np.where(ds > 0, (v[j + 1] ** 2 - v[j] ** 2) / (2 * np.where(ds > 0, ds, 1.0)), 0.0)
        x = s[j] + v[j] * u + 0.5 * acc * u**2
    return np.mod(x, L) if np.isfinite(L) else x


def _scurve_at(knots, t):
    """Arc (m, unwrapped from the knots' first) at times ``t`` (s, within the knots) of S-curve knots
    [[t, theta, v, a, jerk], ...]: the cubic of the piece each time falls in."""
    k = np.asarray(knots, dtype=float)
    kt = k[:, 0]
    j = np.clip(np.searchsorted(kt, t, side="right") - 1, 0, kt.size - 2)
    while np.any(live := (kt[j + 1] - kt[j] <= 0) & (j < kt.size - 2)):  # zero-length pieces: step over
        j = np.where(live, j + 1, j)
    u = np.minimum(t - kt[j], kt[j + 1] - kt[j])
    return k[j, 1] + k[j, 2] * u + k[j, 3] * u**2 / 2 + k[j, 4] * u**3 / 6


def _scurve_time_to(knots, x):
    """The time an S-curve reaches arc ``x``, by bisection on its (increasing) position."""
    k = np.asarray(knots, dtype=float)
    lo, hi = 0.0, float(k[-1, 0])
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if float(_scurve_at(k, np.array([mid]))[0]) <= x else (lo, mid)
    return lo


def _time_of(L, theta, plan):
    """The time (s) at which a vehicle flying ``plan`` (a record's alpha, trajectory or scurve) that passed
    arc 0 at time 0 reaches arc ``theta``."""
    theta = float(np.mod(theta, L))
    if plan.get("scurve") is not None:
        return _scurve_time_to(plan["scurve"]["knots"], theta)
    s, tau, v = _arc_times(L, plan.get("alpha"), plan.get("trajectory"))
    return float(np.interp(theta, s, tau)) if v is None else _time_to(theta, s, tau, v)


def _at_time(L, plan, t):
    """Arc position (m, in [0, L)) at times ``t`` (s) of a vehicle flying ``plan`` that passed arc 0 at 0."""
    if plan.get("scurve") is not None:
        k = np.asarray(plan["scurve"]["knots"], dtype=float)
        return np.mod(_scurve_at(k, np.mod(t, k[-1, 0])), L)
    s, tau, v = _arc_times(L, plan.get("alpha"), plan.get("trajectory"))
    return _arc_at(L, s, tau, v, t)


def _positions(L, theta_start, plan, times):
    return _at_time(L, plan, times + _time_of(L, theta_start, plan))


def _starts(rec, plans, lengths, theta0):
    """Each vehicle's arc position at t = 0 in the run from ``theta0``."""
    if len(plans) == 1:
        return [float(np.mod(theta0, lengths[0]))]
    if rec.get("team_start", "arc-offset") == "arc-offset":
        return [float(np.mod(theta0 + p["start"], L)) for p, L in zip(plans, lengths, strict=True)]
    lead = plans[0]
    lag = _time_of(lengths[0], theta0, lead) - _time_of(lengths[0], lead["start"], lead)
    out = [float(np.mod(theta0, lengths[0]))]
    for p, L in zip(plans[1:], lengths[1:], strict=True):
        t = _time_of(L, p["start"], p) + lag
        out.append(float(_at_time(L, p, np.array([t]))[0]))
    return out


def _time_to(x, s, tau, v):
    j = int(np.clip(np.searchsorted(s, x, side="right") - 1, 0, s.size - 2))
    d = x - s[j]
    ds = s[j + 1] - s[j]
    if ds <= 0:
        return float(tau[j])
    v_x = np.sqrt(max(v[j] ** 2 + (v[j + 1] ** 2 - v[j] ** 2) * d / ds, 0.0))
    return float(tau[j] + 2 * d / (v[j] + v_x))


def _inside(theta, intervals):
    hit = np.zeros(theta.shape, dtype=bool)
    for a, b in intervals:
        hit |= ((theta >= a) | (theta < b)) if a > b else ((theta >= a) & (theta < b))
    return hit


def dense_values(rec: dict, schedule: dict, theta0: float, run: dict | None = None) -> dict[str, float]:
    """The spectral radius, trace and log-det maxima of the prior covariance over the window; with a
    ``run`` (a faulty or closed-loop run of the record), its realised knots flown and its lost instants
    dropped."""
    rate, duration, window = rec["rate"], rec["duration"], rec["window"]
    points = rec["points"]
    n = len(points)
    lengths = rec.get("path_lengths") or [rec["path_length"]]
    times = np.arange(int(duration * rate + 1e-9) + 1) / rate
    at = times + 1e-9 / rate  # where each sample is decided (the tie rule)
    plans = schedule.get("vehicles") or [
        {
            "alpha": schedule["alpha"],
            "start": 0.0,
            **({"trajectory": schedule["trajectory"]} if "trajectory" in schedule else {}),
            **({"scurve": schedule["scurve"]} if "scurve" in schedule else {}),
        }
    ]
    seen = np.zeros((times.size, n), dtype=int)
    team = len(plans) > 1
    starts = _starts(rec, plans, lengths, theta0)
    for v, plan in enumerate(plans):
        L = lengths[v]
        start = starts[v]
        if run is not None and run.get("scurve") is not None:  # an S-curve's realised run: its own law
            knots = np.asarray(run["scurve"][v] if team else run["scurve"], dtype=float)
            theta = np.mod(start + _scurve_at(knots, np.minimum(at, knots[-1, 0])), L)
        elif run is not None and run.get("trajectory") is not None:
            knots = np.asarray(run["trajectory"][v] if team else run["trajectory"], dtype=float)
            D = knots[-1, 0]
            s_, tau, vv = _arc_times(D, None, knots)
            theta = np.mod(start + _arc_at(np.inf, s_, tau, vv, at), L)
        else:
            theta = _positions(L, start, plan, at)
        lost = np.zeros(times.size, dtype=bool)
        if run is not None:
            lost[np.asarray(run["dropped"][v] if team else run["dropped"], dtype=int)] = True
        for i, p in enumerate(points):
            ivs = p["intervals_by_vehicle"][v] if "intervals_by_vehicle" in p else p["intervals"]
            seen[:, i] += _inside(theta, ivs) & ~lost
    W = np.asarray(rec["W"], dtype=float)
    W = np.diag(W) if W.ndim == 1 else W
    A = np.asarray(rec.get("A", np.zeros(n)), dtype=float)
    A = np.diag(A) if A.ndim == 1 else A
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n], big[:n, n:], big[n:, n:] = -A, W, A.T
    E = expm(big / rate)
    Phi = E[n:, n:].T
    Q = Phi @ E[:n, n:]
    P = np.asarray(rec["initial_covariance"], dtype=float)
    P = np.diag(P) if P.ndim == 1 else P
    Vn = np.array([p["V"] for p in points], dtype=float)
    k0 = int(np.ceil((duration - window) * rate - 1e-9))
    pre = []
    for k in range(times.size):
        if k:
            P = Phi @ P @ Phi.T + Q
        if k >= k0:
            pre.append(P)
        rows = [i for i in range(n) for _ in range(seen[k, i])]
        if rows:
            H = np.eye(n)[rows]
            P = P - P @ H.T @ np.linalg.inv(H @ P @ H.T + np.diag(Vn[rows])) @ H @ P
            P = 0.5 * (P + P.T)
    pre = np.array(pre)
    if np.any((np.diag(W) > 0) & (np.diag(A) >= 0) & (seen[k0:].sum(axis=0) == 0)):
        return dict.fromkeys(("spectral-radius", "trace", "log-det"), float("inf"))
    return {
        "spectral-radius": float(np.linalg.eigvalsh(pre)[:, -1].max()),
        "trace": float(np.trace(pre, axis1=1, axis2=2).max()),
        "log-det": float(np.linalg.slogdet(pre)[1].max()),
    }


def check_run(out_dir, *, rtol: float = 1e-9) -> int:
    """Compare every time-domain row of a run directory with :func:`dense_values`; returns rows checked."""
    import csv
    import json
    from pathlib import Path

    out = Path(out_dir)
    recs = {(r["sweep"], r["trial"]): r for r in map(json.loads, (out / "trials.jsonl").read_text().splitlines())}
    cache: dict = {}
    checked = 0
    runs = {}
    for (sw, tr), r in recs.items():
        for u in r.get("runs", []):
            runs[(sw, tr, u["scheduler"], u["plan_objective"], u["fault"], float(u["initial_position"]),
                  u["repeat"])] = u
    with open(out / "results.csv", newline="") as f:
        for row in csv.DictReader(f):
            if row["evaluator"] != "simulate" or not row["value"] or row.get("error"):
                continue
            rec = recs[(row["sweep"], int(row["trial"]))]
            fault, repeat = row.get("fault") or "", row.get("repeat") or None
            key = (row["sweep"], row["trial"], row["scheduler"], row["plan_objective"], row["initial_position"], fault,
                   repeat)
            if key not in cache:
                sched = next(s for s in rec["schedules"]
                             if s["scheduler"] == row["scheduler"] and s["plan_objective"] == row["plan_objective"])
                run = None
                if fault or "policy" in sched:
                    run = runs[(row["sweep"], int(row["trial"]), row["scheduler"], row["plan_objective"], fault,
                                float(row["initial_position"]), None if repeat is None else int(repeat))]
                cache[key] = dense_values(rec, sched, float(row["initial_position"]), run)
            want = cache[key][row["objective"]]
            got = float(row["value"])
            if want == float("inf"):
                assert got == want, (key, row["objective"], got, want)
                checked += 1
                continue
            assert abs(got - want) <= rtol * abs(want) + 1e-12, (key, row["objective"], got, want)
            checked += 1
    return checked
