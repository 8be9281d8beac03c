"""coordinated is never worse than the plans it could fall back on: knockdown's own team plan and the
single-vehicle plan spread T / K apart, each scored by the exact evaluator; its recorded bound is its
exact value."""

from __future__ import annotations

import numpy as np
import pytest

from sensorsched.evaluate import steady_state
from sensorsched.team import spread
from sensorsched.testing import tiny_problem
from sensorsched_coordinated import Coordinated
from sensorsched_knockdown import Knockdown


def _team(seed: int, K: int):
    r = np.random.default_rng(seed)
    pos = np.sort(r.choice(np.arange(20, 480, 40), 5, replace=False)).astype(float)
    p = tiny_problem(positions=pos, W=r.uniform(0.05, 1.0, 5), V=float(r.uniform(2, 15)))
    return p, p.replace(vehicles=p.vehicles * K,
                        points=tuple(type(q)(q.xy, q.position, q.intervals, q.V, (q.intervals,) * K)
                                     for q in p.points))


@pytest.mark.parametrize(("seed", "K"), [(0, 2), (1, 3)])
def test_coordinated_beats_or_equals_team_knockdown_and_the_spread_plan(registry, seed, K):
    obj = registry.get("objective", "spectral-radius")()
    single, team = _team(seed, K)
    chosen = Coordinated(segments=60, max_evaluations=40).plan(team, obj)
    value = float(steady_state(team, chosen, [obj]).values[0])
    assert value == pytest.approx(chosen.bounds[obj.name], rel=1e-9)
    kd_team = Knockdown(segments=60).plan(team, obj)
    spread_plan = spread(Knockdown(segments=60).plan(single, obj), K)
    for other in (kd_team, spread_plan):
        assert value <= float(steady_state(team, other, [obj]).values[0]) * (1 + 1e-9)
