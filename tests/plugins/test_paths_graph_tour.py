"""The ``graph-tour`` path: networkx TSP order, shortest-path walk, closed polyline by arc length."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import networkx as nx
import numpy as np
import pytest
from networkx.algorithms import approximation as nxa

from sensorsched import ParameterError
from sensorsched._internal.resolve import build_component
from sensorsched.testing import check_path
from sensorsched_paths import GraphTour

# A 100 m x 80 m block with a spur to E (a dead end) and a diagonal shortcut A-C.
NODES = {"A": (0.0, 0.0), "B": (100.0, 0.0), "C": (100.0, 80.0), "D": (0.0, 80.0), "E": (150.0, 0.0)}
EDGES = (("A", "B"), ("B", "C"), ("C", "D"), ("D", "A"), ("B", "E"))


def _graph(nodes, edges):
    G = nx.Graph()
    for a, b, *w in edges:
        G.add_edge(a, b, weight=w[0] if w else float(np.linalg.norm(np.subtract(nodes[a], nodes[b]))))
    return G


def _same_cycle(a: list, b: list) -> bool:
    n = len(a)
    return n == len(b) and any(a == b[k:] + b[:k] for k in range(n)) or any(
        a == (b[::-1])[k:] + (b[::-1])[:k] for k in range(n))


def test_passes_the_path_contract_and_is_registered(registry):
    p = GraphTour(nodes=NODES, edges=EDGES)
    check_path(p)
    assert registry.get("path", "graph-tour") is GraphTour


def test_tour_follows_the_networkx_tsp_order():
    p = GraphTour(nodes=NODES, edges=EDGES, visit=("A", "C", "E"))
    ref = nxa.traveling_salesman_problem(_graph(NODES, EDGES), nodes=["A", "C", "E"], cycle=True)
    assert _same_cycle(p.tour, ref[:-1])
    assert p.tour[0] == "A"


def test_walk_uses_graph_edges_and_its_length_is_the_sum_of_edges():
    p = GraphTour(nodes=NODES, edges=EDGES)
    G = _graph(NODES, EDGES)
    walk = p.tour + p.tour[:1]
    assert all(G.has_edge(a, b) for a, b in zip(walk[:-1], walk[1:], strict=True))
    assert set(p.tour) == set(NODES)
    assert p.length == pytest.approx(sum(G[a][b]["weight"] for a, b in zip(walk[:-1], walk[1:], strict=True)))
    # the spur is flown out and back: the whole block plus 2 x 50 m
    assert p.length == pytest.approx(360.0 + 100.0)


def test_positions_are_on_the_edges_at_unit_speed():
    p = GraphTour(nodes=NODES, edges=EDGES)
    v = p.vertices
    assert np.all(np.any(v != np.roll(v, 1, axis=0), axis=1)), "consecutive duplicate vertices"
    edges = np.linalg.norm(np.diff(np.vstack([v, v[:1]]), axis=0), axis=1)
    starts = np.concatenate([[0.0], np.cumsum(edges)])
    assert np.allclose(p.position(starts[:-1]), v)
    th = np.linspace(0, p.length, 10_001)
    steps = np.linalg.norm(np.diff(p.position(th), axis=0), axis=1)
    edge = np.searchsorted(starts, th, side="right")
    same = edge[1:] == edge[:-1]  # steps that do not cut a corner are exactly h long
    assert np.allclose(steps[same], th[1], rtol=1e-9) and np.all(steps <= th[1] * (1 + 1e-9))
    # headings are axis directions on this axis-aligned graph
    h = p.heading(th[:-1])
    assert np.allclose(np.sin(2 * h), 0.0, atol=1e-12)


def test_weights_steer_the_route():
    # A-C directly is 100 m; a weight of 1000 makes the tour go round by B
    nodes = {"A": (0.0, 0.0), "B": (50.0, 50.0), "C": (100.0, 0.0)}
    edges = (("A", "C", 1000.0), ("A", "B"), ("B", "C"))
    p = GraphTour(nodes=nodes, edges=edges, visit=("A", "C"))
    assert p.tour == ["A", "B", "C", "B"]
    assert p.length == pytest.approx(4 * np.hypot(50, 50))
    q = GraphTour(nodes=nodes, edges=(("A", "C"), ("A", "B"), ("B", "C")), visit=("A", "C"))
    assert q.length == pytest.approx(200.0)


def test_start_and_reverse():
    block = {k: v for k, v in NODES.items() if k != "E"}
    p = GraphTour(nodes=block, edges=EDGES[:4], start="C")
    r = GraphTour(nodes=block, edges=EDGES[:4], start="C", reverse=True)
    assert p.tour[0] == r.tour[0] == "C"
    assert r.tour[1:] == p.tour[1:][::-1]
    assert np.allclose(p.position(np.array([0.0])), [NODES["C"]])
    assert p.length == pytest.approx(r.length)


def test_integer_ids_survive_a_json_round_trip(registry):
    entry = {"type": "graph-tour", "nodes": {1: [0, 0], 2: [60, 0], 3: [60, 40]},
             "edges": [[1, 2], [2, 3], [3, 1]]}
    a = build_component("path", entry, registry=registry, source="t", field="scenario.path")
    b = build_component("path", json.loads(json.dumps(entry)), registry=registry, source="t",
                        field="scenario.path")
    assert a.tour == b.tour and a.length == pytest.approx(b.length)
    assert a.length == pytest.approx(100.0 + np.hypot(60, 40))
    assert hash(a) == hash(b)


def test_the_tour_does_not_depend_on_the_hash_seed():
    code = ("from sensorsched_paths import GraphTour; import numpy as np, itertools\n"
            "xy = np.random.default_rng(3).uniform(0, 200, (12, 2))\n"
            "nodes = {f'n{i}': tuple(p) for i, p in enumerate(xy)}\n"
            "edges = tuple((f'n{i}', f'n{j}') for i, j in itertools.combinations(range(12), 2)"
            " if np.linalg.norm(xy[i] - xy[j]) < 90)\n"
            "g = GraphTour(nodes=nodes, edges=edges, visit=tuple(f'n{i}' for i in range(0, 12, 2)))\n"
            "print(g.tour, repr(g.length))\n")
    outs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           env={**os.environ, "PYTHONHASHSEED": s}).stdout for s in ("1", "2")}
    assert len(outs) == 1


@pytest.mark.parametrize(("kw", "field"), [
    ({"nodes": {"A": (0, 0)}, "edges": ()}, "nodes"),
    ({"edges": ()}, "edges"),
    ({"edges": (("A", "Z"),)}, "edges[0]"),
    ({"edges": (("A", "A"),)}, "edges[0]"),
    ({"edges": (("A", "B", -1.0),)}, "edges[0]"),
    ({"edges": (("A", "B"), ("C", "D"))}, "edges"),
    ({"visit": ("A", "Q")}, "visit"),
    ({"visit": ("A",)}, "visit"),
    ({"start": "E", "visit": ("A", "C")}, "start"),
])
def test_bad_parameters_name_the_field(kw, field):
    args = {"nodes": NODES, "edges": EDGES, **kw}
    with pytest.raises(ParameterError) as e:
        GraphTour(**args)
    assert e.value.field == field
