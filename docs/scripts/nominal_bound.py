"""The knockdown bound on the paper's nominal configuration, and what moves it.

Reproduces the figures of docs/knockdown.md ("The nominal bound against the paper's"):

    python docs/scripts/nominal_bound.py            # about two minutes
    python docs/scripts/nominal_bound.py --quick    # nominal row and the cap only
    python docs/scripts/nominal_bound.py --pooled   # also pooled over the seven Fig. 4 configurations

Nominal configuration (paper Sec. IV): N = 6 points on a 500 m circle (whole-set sampler), footprint
30 m x 17.32 m aligned with travel, W_i ~ U[0, 1], V = 10, v_max = 30 m/s, and the project defaults
rate 1 Hz, v_min 0.1 m/s; 100 trials, seed 2019 (the seed of specs/examples/knockdown.yaml).
"""

from __future__ import annotations

import argparse
import copy
import math
from collections.abc import Callable

import numpy as np

from sensorsched import Problem
from sensorsched._internal.registry import get_registry
from sensorsched._internal.resolve import resolve
from sensorsched._internal.spec import parse_spec
from sensorsched_knockdown import Knockdown
from sensorsched_knockdown.bound import peak_from_samples
from sensorsched_knockdown.cycle import CycleModel
from sensorsched_knockdown.greedy import greedy_knockdown

PAPER = (23.6, 13.4, 52.5)
NOMINAL = {
    "name": "nominal-bound",
    "seed": 2019,
    "trials": 100,
    "scenario": {
        "path": {"type": "circle", "perimeter": 500.0},
        "footprint": {"type": "camera-rectangle", "along": 30.0, "across": 17.32},
        "points": {"count": 6, "sampler": "whole-set"},
        "process": {"type": "wiener", "low": 0.0, "high": 1.0},
        "sensor": {"rate": 1.0, "V": 10.0},
        "vehicle": {"v_min": 0.1, "v_max": 30.0},
    },
    "schedulers": [{"type": "knockdown"}],
    "objectives": ["spectral-radius"],
    "evaluation": {"method": "simulate", "duration": 600.0, "window": 150.0, "initial_positions": [0.0]},
    "executor": "serial",
}

Bound = Callable[[Problem], float]


def scenarios(changes: dict | None = None, *, seed: int = 2019, trials: int = 100) -> list[Problem]:
    raw = copy.deepcopy(NOMINAL)
    raw["seed"], raw["trials"] = seed, trials
    for key, value in (changes or {}).items():
        node = raw
        *head, last = key.split(".")
        for k in head:
            node = node[k]
        node[last] = value
    spec = parse_spec(raw, source="nominal_bound.py")
    world = resolve(spec).points[0]
    return [world.problem(t) for t in range(trials)]


OBJ = get_registry().get("objective", "spectral-radius")()


def knockdown(**kw) -> Bound:
    k = Knockdown(**kw)
    return lambda sc: float(k.plan(sc, OBJ).bounds.get("spectral-radius"))


def greedy_only(gap: str, max_depth: int | None = None) -> Bound:
    """Greedy with any gap convention, bound at the Eq. 18 cycle time (the LP realises it here)."""
    def f(sc: Problem) -> float:
        cap = Knockdown().capacity(sc)
        end = "exhaust" if gap == "published-2020" and max_depth is None else "safe"
        g = greedy_knockdown(sc.W_diag, sc.V, CycleModel.of(sc), cap, gap=gap, max_depth=max_depth, end=end,
                             max_steps=400)
        return float(g.value)
    return f


def eq14(sc: Problem) -> float:
    """The paper's loose Eq. 14 with the knockdown schedule: max V + (ceil(T f) + 1 - d_min) / f max W."""
    s = Knockdown().plan(sc, OBJ)
    c = math.ceil(s.cycle_time * sc.rate - 1e-9)
    return float(sc.V.max() + (c + 1 - s.dwell.min()) / sc.rate * sc.W_diag.max())


def start_cap(sc: Problem, W: float = 1.0) -> float:
    """Peak of a point with W_i = W at the greedy's first step (one observation each): no bound the
    greedy returns can exceed the largest of these, as the first step is on its path."""
    T1 = float(CycleModel.of(sc)(np.ones(sc.N, dtype=np.int64)))
    c = math.ceil(T1 * sc.rate - 1e-9)
    return float(peak_from_samples(np.array([W]), sc.V[:1], np.array([1]), np.array([c]), sc.rate)[0])


def stats(values: list[float]) -> str:
    a = np.asarray(values)
    return f"{a.mean():6.2f}  ({a.min():6.2f}, {a.max():6.2f})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--quick", action="store_true", help="only the nominal row and the cap")
    ap.add_argument("--pooled", action="store_true",
                    help="also pool the bound over the Fig. 4 configurations")
    a = ap.parse_args()
    n = a.trials
    print(f"paper (Sec. IV.A): mean {PAPER[0]}, range ({PAPER[1]}, {PAPER[2]}) over 100 trials\n")
    print(f"{'configuration':58s} {'mean':>6s}  (  min,    max)")
    nominal = scenarios(trials=n)
    b = [knockdown()(sc) for sc in nominal]
    print(f"{'nominal, corrected bound, safe end (this project)':58s} {stats(b)}")
    caps = [start_cap(sc) for sc in nominal]
    print(f"{'cap: first greedy step with W_i = 1 (no trial can exceed)':58s} {max(caps):6.2f}")
    if a.quick:
        return
    means, mins, maxs = [], [], []
    for seed in range(2019, 2029):
        bs = [knockdown()(sc) for sc in scenarios(seed=seed, trials=n)]
        means.append(np.mean(bs))
        mins.append(np.min(bs))
        maxs.append(np.max(bs))
    print(f"{'10 seeds x 100 trials: mean / min / max range over seeds':58s} "
          f"{min(means):.2f}-{max(means):.2f} / {min(mins):.2f}-{max(mins):.2f} / "
          f"{min(maxs):.2f}-{max(maxs):.2f}")
    rows: list[tuple[str, dict | None, Bound]] = [
        ("gap published-2019 (oldest code)", None, knockdown(gap="published-2019")),
        ("gap published-2020 (later code; not a bound)", None, greedy_only("published-2020")),
        ("max_depth 6 (code's end condition)", None, knockdown(max_depth=6)),
        ("gap published-2019 + max_depth 6", None, knockdown(gap="published-2019", max_depth=6)),
        ("rate 0.5 Hz", {"scenario.sensor.rate": 0.5}, knockdown()),
        ("rate 2 Hz", {"scenario.sensor.rate": 2.0}, knockdown()),
        ("V = 5", {"scenario.sensor.V": 5.0}, knockdown()),
        ("V = 20", {"scenario.sensor.V": 20.0}, knockdown()),
        ("V = 20, gap published-2019", {"scenario.sensor.V": 20.0}, knockdown(gap="published-2019")),
        ("V = 100 (10 read as a standard deviation)", {"scenario.sensor.V": 100.0}, knockdown()),
        ("W_i ~ U[0, 2]", {"scenario.process.high": 2.0}, knockdown()),
        ("footprint axis-aligned (authors' code)", {"scenario.footprint.orientation": "axes"}, knockdown()),
        ("footprint disk r = 10 m (authors' code default)",
         {"scenario.footprint": {"type": "disk", "radius": 10.0}}, knockdown()),
        ("v_max = 10 m/s", {"scenario.vehicle.v_max": 10.0}, knockdown()),
        ("v_max = 10 m/s, gap published-2019", {"scenario.vehicle.v_max": 10.0},
         knockdown(gap="published-2019")),
        ("v_max = 50 m/s", {"scenario.vehicle.v_max": 50.0}, knockdown()),
        ("Eq. 14 (the paper's loose bound) on the nominal schedules", None, eq14),
    ]
    for label, changes, fn in rows:
        scs = nominal if changes is None else scenarios(changes, trials=n)
        print(f"{label:58s} {stats([fn(sc) for sc in scs])}")
    # what one factor alone would need for a trial to reach 52.5 (first greedy step, W_i = 1)
    print("\nfirst-step cap with W_i = 1 (a trial's bound cannot exceed it):")
    for label, changes in [("nominal", None), ("rate 0.25 Hz", {"scenario.sensor.rate": 0.25}),
                           ("rate 0.2 Hz", {"scenario.sensor.rate": 0.2}),
                           ("V = 110", {"scenario.sensor.V": 110.0}),
                           ("v_max = 10 m/s", {"scenario.vehicle.v_max": 10.0})]:
        sc = nominal[0] if changes is None else scenarios(changes, trials=1)[0]
        print(f"  {label:20s} {start_cap(sc):6.2f}")
    print(f"  {'W_i up to 2.6':20s} {start_cap(nominal[0], 2.6):6.2f}")
    if a.pooled:
        fig4 = [{"scenario.points.count": k} for k in (2, 4, 8)]
        fig4 += [{"scenario.sensor.V": v} for v in (5.0, 20.0)]
        fig4 += [{"scenario.vehicle.v_max": v} for v in (10.0, 50.0)] + [None]
        print("\npooled over the 7 configurations of Fig. 4 (N 2/4/6/8, V 5/10/20, v_max 10/30/50):")
        for gap in ("corrected", "published-2019"):
            fn = knockdown(gap=gap)
            vals = [fn(sc) for ch in fig4 for sc in (nominal if ch is None else scenarios(ch, trials=n))]
            print(f"  {gap:20s} {stats(vals)}")


if __name__ == "__main__":
    main()
