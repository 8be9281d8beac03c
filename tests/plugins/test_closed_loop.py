"""threshold-policy: its plan is the better baseline, it is its plan when nothing goes wrong, and it
helps when samples are lost."""

from __future__ import annotations

import numpy as np
import pytest

from sensorsched.evaluate import simulate, steady_state
from sensorsched.evaluate.faulty import Run, fly_policy, simulate_policy, simulate_runs
from sensorsched.evaluate.simulate import sample_instants
from sensorsched.testing import seeded_rng, tiny_problem


@pytest.fixture(scope="module")
def reg():
    from sensorsched._internal.registry import get_registry

    return get_registry()


@pytest.fixture(scope="module")
def sr(reg):
    return reg.get("objective", "spectral-radius")()


def _problems():
    """A random walk, points that forget, and a correlated W (positions and noise drawn)."""
    rng = seeded_rng(21)
    out = []
    for kind in ("wiener", "ou", "full"):
        pos = np.sort(rng.choice(np.arange(20, 480, 40), 5, replace=False)).astype(float)
        p = tiny_problem(positions=pos, W=rng.uniform(0.1, 1.0, 5), V=float(rng.uniform(3, 12)))
        if kind == "ou":
            p = p.replace(A=-1.0 / rng.uniform(30, 300, 5))
        elif kind == "full":
            d = np.abs(pos[:, None] - pos[None, :])
            s = np.sqrt(p.W_diag)
            p = p.replace(W=s[:, None] * s[None, :] * np.exp(-np.minimum(d, 500 - d) ** 2 / (2 * 60.0**2))
                          + 0.01 * np.eye(5))
        out.append(p)
    return out


def _runs(p, sched, lost, theta0=0.0, duration=400.0):
    """Time-domain values of ``sched`` from ``theta0`` with the lost instants ``lost`` (K,) bool."""
    P0 = np.asarray(p.V)
    if sched.policy is None:
        run = Run(theta0, lost[None])
    else:
        (motion,) = fly_policy(p, sched, np.array([theta0]), P0, lost[None], None, lost.size)
        run = Run(theta0, lost[None], (motion,))
    res, _ = simulate_runs(p, sched, P0, [run], duration=duration, window=150.0, objectives=[_sr()])
    return float(res.values[0, 0]), run


def _sr():
    from sensorsched._internal.registry import get_registry

    return get_registry().get("objective", "spectral-radius")()


def test_the_plan_is_the_better_of_constant_speed_and_knockdown(reg, sr):
    for p in _problems():
        s = reg.get("scheduler", "threshold-policy")().plan(p, sr)
        J = s.profile.segments
        exact = {n: float(steady_state(p, reg.get("scheduler", n)(segments=J).plan(p, sr), [sr]).values[0])
                 for n in ("constant", "knockdown")}
        assert s.diagnostics["candidates"] == pytest.approx(exact, rel=1e-12)
        assert s.diagnostics["nominal"] == min(exact, key=lambda k: exact[k])
        assert s.policy is not None and not s.bounds


@pytest.mark.parametrize("index", [0, 1, 2])
def test_without_faults_it_is_its_plan(reg, sr, index):
    p = _problems()[index]
    s = reg.get("scheduler", "threshold-policy")().plan(p, sr)
    plan = reg.get("scheduler", s.diagnostics["nominal"])().plan(p, sr)
    starts = [0.0, 13.7, 251.0]
    kw = dict(initial_positions=starts, duration=400.0, window=150.0, objectives=[sr], initial_covariance=p.V)
    got = simulate_policy(p, s, **kw)[0].values
    want = simulate(p, plan, **kw).values
    np.testing.assert_allclose(got, want, rtol=1e-9)


def test_without_extra_samples_it_tracks_its_plan_through_lost_samples(reg, sr):
    """max_extra 0: the policy only tracks the plan in time, so the same lost instants give the plan's
    values: the tracking itself costs nothing."""
    p = _problems()[0]
    s = reg.get("scheduler", "threshold-policy")(max_extra=0).plan(p, sr)
    plan = reg.get("scheduler", s.diagnostics["nominal"])().plan(p, sr)
    rng = seeded_rng(3)
    K = sample_instants(400.0, p.rate).size
    for _ in range(3):
        lost = rng.random(K) < 0.2
        assert _runs(p, s, lost)[0] == pytest.approx(_runs(p, plan, lost)[0], rel=1e-9)


@pytest.mark.parametrize("index", [0, 1])
def test_it_replaces_lost_samples_and_beats_its_plan(reg, sr, index):
    """The same lost instants (a fifth of the samples, ten draws) for the plan and the policy: the policy
    dwells where samples were lost (it hovers at v_min) and ends lower on average and in the worst draw."""
    p = _problems()[index]
    s = reg.get("scheduler", "threshold-policy")().plan(p, sr)
    plan = reg.get("scheduler", s.diagnostics["nominal"])().plan(p, sr)
    rng = seeded_rng(4)
    K = sample_instants(400.0, p.rate).size
    mine, theirs, hovered = [], [], False
    for _ in range(10):
        lost = rng.random(K) < 0.2
        v, run = _runs(p, s, lost)
        mine.append(v)
        theirs.append(_runs(p, plan, lost)[0])
        assert run.motion is not None
        hovered |= bool(np.any(np.isclose(run.motion[0].v, p.v_min)))
    assert hovered
    assert np.mean(mine) < np.mean(theirs) and max(mine) < max(theirs)
