"""Sizes estimated before a run, and the stated limits above which a spec is refused.

What cannot fit is refused up front with the estimate in the message, instead of being attempted until
memory or the process table runs out. The estimates are upper bounds of what the framework allocates
(plugins may need more):

- the trials of a run, over every sweep point: each is a task, a store row and a record;
- the sweep grid, the product of the values of every swept key;
- worker processes, against this machine's cores;
- one trial's time-domain simulation: samples (duration x rate) x initial positions x schedules x
  (points + 16) bytes, the observation mask and the positions along the run;
- the exact evaluator's cycle: even the fastest cycle (the path at v_max) has length x rate / v_max
  samples;
- the inverse speeds of a schedule (segments), each stored in every trial's record;
- the waypoints of an exported schedule (``sensorsched export --spacing``);
- the vehicles of a team: each has its own sensing intervals of every point, plan and evaluation;
- a full (dense) process covariance W of N points: every covariance of an evaluation is N x N;
- the random events of a fault model (outages) in one run.

The soft limits (the memory of one trial's evaluation, fault events) are there to stop what would not
fit on a usual machine; ``allow_large: true`` in the spec, or ``sensorsched run --allow-large``, goes on
past them. The others bound what a run can hold at all and always hold.
"""

from __future__ import annotations

import os

from ..errors import SensorschedError

__all__ = ["MAX_TRIALS", "MAX_SWEEP_POINTS", "MAX_SIMULATION_BYTES", "MAX_CYCLE_SAMPLES", "MAX_SEGMENTS",
           "MAX_EXPORT_ROWS", "MAX_VEHICLES", "MAX_FAULT_EVENTS", "max_workers", "dense_bytes", "check_workers",
           "simulation_bytes", "human_bytes"]

#: the most trials of one run, over every sweep point
MAX_TRIALS = 1_000_000
#: the most points of a sweep grid
MAX_SWEEP_POINTS = 100_000
#: the most memory one trial's time-domain simulation may take (bytes)
MAX_SIMULATION_BYTES = 2_000_000_000
#: the most sample instants in the shortest cycle the exact evaluator could meet
MAX_CYCLE_SAMPLES = 10_000_000
#: the most segments (inverse speeds) of one schedule
MAX_SEGMENTS = 1_000_000
#: the most waypoints of one exported schedule
MAX_EXPORT_ROWS = 10_000_000
#: the most vehicles of one team
MAX_VEHICLES = 1_000
#: the most random events (outages, ...) a fault model may draw in one run (soft)
MAX_FAULT_EVENTS = 10_000_000


def max_workers() -> int:
    """The most worker processes a run may start here: four per core, and at least 32."""
    return max(32, 4 * (os.cpu_count() or 1))


def check_workers(workers: int | None, source: str) -> None:
    """Refuse a worker count this machine cannot hold (``source`` names where it was given)."""
    if workers is None:
        return
    if workers < 1:
        raise SensorschedError(f"{source}: must be >= 1, got {workers}")
    limit = max_workers()
    if workers > limit:
        raise SensorschedError(f"{source}: {workers:,} worker processes is above the limit of {limit} on this "
                               f"machine (4 per core for its {os.cpu_count() or 1} core(s), at least 32)")


def human_bytes(n: float) -> str:
    for unit in ("bytes", "KB", "MB", "GB", "TB"):
        if n < 1000:
            return f"{n:.3g} {unit}" if unit != "bytes" else f"{n:.0f} bytes"
        n /= 1000.0
    return f"{n:.3g} PB"


def dense_bytes(points: int, runs: int) -> float:
    """Bytes one schedule's evaluation of a full N x N covariance allocates: W and the batch of ``runs``
    covariances with the work arrays of the time domain (about six N x N per run), and about sixteen N x N
    of the exact evaluator's periodic solution."""
    return 8.0 * points * points * (6 * max(runs, 1) + 16)


def simulation_bytes(samples: float, runs: int, schedules: int, points: int) -> float:
    """Bytes one trial's simulation allocates: the observation mask and positions of every run."""
    return float(samples) * runs * max(schedules, 1) * (points + 16)
