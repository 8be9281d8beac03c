"""Feedback on long work (issue 23): the progress bar moves within a trial, and a run that will take minutes
says how long before most of it is done."""

from __future__ import annotations

import logging

import pytest

from sensorsched._internal import experiment as ex
from sensorsched._internal import trial
from sensorsched._internal.resolve import resolve
from sensorsched._internal.spec import parse_spec

RAW = {"name": "progress", "trials": 3, "seed": 5, "executor": "serial",
       "scenario": {"path": {"type": "circle", "perimeter": 200.0}, "footprint": {"type": "disk", "radius": 10.0},
                    "points": {"count": 3}, "vehicle": {"v_min": 0.1, "v_max": 10.0}},
       "schedulers": [{"type": "constant", "segments": 20}, {"type": "knockdown", "segments": 20}],
       "evaluation": {"method": ["simulate", "exact"], "duration": 100.0, "window": 50.0,
                      "initial_positions": [0.0]}}


def test_a_chunk_reports_each_trials_planning_and_each_evaluator_as_shares_of_trials(monkeypatch):
    shares: list[float] = []
    monkeypatch.setattr(trial, "progress", shares.append)
    experiment = resolve(parse_spec(RAW))
    out = trial.run_chunk(experiment, [(0, 0), (0, 1), (0, 2)])
    assert len(out) == 3
    # planning: a third of each trial (two evaluators); then each evaluator a third of the three trials
    assert shares == pytest.approx([1 / 3, 1 / 3, 1 / 3, 1.0, 1.0])
    assert sum(shares) == pytest.approx(3.0)


class _Bar:
    def __init__(self) -> None:
        self.n = 0.0
        self.moves: list[float] = []

    def update(self, x: float) -> None:
        self.n += x
        self.moves.append(x)


def test_the_bar_moves_within_a_chunk_and_counts_each_trial_once():
    bar = _Bar()
    experiment = resolve(parse_spec(RAW))
    steps = ex._Steps(bar)
    chunks = iter([[(0, 0), (0, 1)], [(0, 2)]])
    for got in ex._serial(experiment, chunks, steps):
        bar.update(len(got))  # what _execute adds for the chunk's finished trials
    assert bar.n == pytest.approx(3.0)
    assert sum(1 for m in bar.moves if 0 < m < 1) >= 4  # it moved before the chunks were done


def test_worker_steps_are_sent_at_most_every_half_second(monkeypatch):
    from sensorsched._internal import executors

    sent: list[tuple] = []

    class Conn:
        def send(self, msg):
            sent.append(msg)

    clock = [100.0]
    monkeypatch.setattr(executors.time, "monotonic", lambda: clock[0])
    steps = executors._Steps(Conn(), 7)
    for dt in (0.1, 0.1, 0.4, 0.1, 0.6):
        clock[0] += dt
        steps(0.25)
    # 0.6 s passed at the third call (sent 0.75), then 0.7 s more at the fifth (sent the other 0.5)
    assert sent == [("step", 7, 0.75), ("step", 7, 0.5)]


def test_a_long_run_says_how_long_once_its_probes_are_done(monkeypatch, caplog):
    from types import SimpleNamespace as took

    clock = [0.0]
    monkeypatch.setattr(ex.time, "monotonic", lambda: clock[0])
    eta = ex._Estimate(300, 2, [(0, 0), (1, 0), (2, 0)], quiet=False)
    with caplog.at_level(logging.WARNING, logger="sensorsched"):
        eta.done([(0, 0, took(seconds=10.0))])
        eta.done([(1, 0, took(seconds=20.0)), (0, 1, took(seconds=99.0))])  # a probe is still running
        assert not caplog.records
        clock[0] = 30.0
        eta.done([(2, 0, took(seconds=30.0))])  # 20 s a trial from the probes: 296 left on 2 workers
        eta.done([(1, 1, took(seconds=1.0))])
    lines = [r.getMessage() for r in caplog.records]
    assert lines == ["estimate: about 49 min more for the 296 trials left (20 s per trial from the first trial "
                     "of each of 3 sweep points, 2 workers)"]
    with caplog.at_level(logging.WARNING, logger="sensorsched"):
        caplog.clear()
        clock[0] = 1000.0
        eta.done([(3, t, took(seconds=1.0)) for t in range(25)])  # 30 of 300 in 1000 s: slower than said
        clock[0] = 1100.0
        eta.done([(4, 0, took(seconds=1.0))])  # revised once only
    assert [r.getMessage() for r in caplog.records] == [
        "estimate: revised: about 2.5 h more for the 270 trials left (66.7 s per trial so far, 2 workers)"]
    quick = ex._Estimate(10, 2, [(0, 0)], quiet=False)
    with caplog.at_level(logging.WARNING, logger="sensorsched"):
        caplog.clear()
        quick.done([(0, 0, took(seconds=12.0))])  # 9 left take 54 s on 2 workers: under a minute
    assert not caplog.records


def test_the_first_trial_of_every_sweep_point_runs_first():
    class Store:
        have = {(0, 0), (2, 0), (2, 1), (2, 2)}

        def missing(self, points, trials, only=None):
            for s in range(points) if only is None else (only,):
                yield from ((s, t) for t in range(trials) if (s, t) not in self.have)

    probes, chunks = ex._tasks(Store(), 3, 3, 2)
    assert probes == [(0, 1), (1, 0)]  # point 2 has every trial stored: no probe
    chunks = list(chunks)
    assert chunks[:2] == [[(0, 1)], [(1, 0)]]
    assert chunks[2:] == [[(0, 2), (1, 1)], [(1, 2)]]


def test_a_long_loop_says_how_long_once(monkeypatch, caplog):
    from sensorsched._internal import eta

    clock = [0.0]
    monkeypatch.setattr(eta.time, "monotonic", lambda: clock[0])
    loop = eta.LoopEstimate(100, "schedules to re-compute")
    with caplog.at_level(logging.WARNING, logger="sensorsched"):
        clock[0] = 3.0
        loop.step(2)  # under 5 s: too early to say
        clock[0] = 6.0
        loop.step(3)  # 2 s each: 97 left take 194 s
        clock[0] = 9.0
        loop.step(4)
    assert [r.getMessage() for r in caplog.records] == [
        "estimate: about 3 min more for the 97 schedules to re-compute left (2 s each so far)"]


def test_the_reports_lower_bounds_say_how_long_when_that_is_minutes(tmp_path, monkeypatch, caplog):
    """`report` on a large run spends most of its time on every trial's lower bound: the loop says how long."""
    from sensorsched._internal import eta
    from sensorsched._internal.report.gaps import add_gaps

    res = ex.run(resolve(parse_spec({**RAW, "trials": 12})), out=tmp_path / "o", progress=False)
    clock = [0.0]

    def tick():  # every lower bound takes 10 s on this clock
        clock[0] += 10.0
        return clock[0]

    monkeypatch.setattr(eta.time, "monotonic", tick)
    rows = [dict(r) for r in res.rows]
    with caplog.at_level(logging.WARNING, logger="sensorsched"):
        add_gaps(rows, res.records)
    said = [r.getMessage() for r in caplog.records if r.getMessage().startswith("estimate:")]
    assert len(said) == 1 and said[0].startswith("estimate: about 2 min more for the 11 trials' lower bounds left")
    assert all("gap" in r for r in rows if r.get("value") is not None)
