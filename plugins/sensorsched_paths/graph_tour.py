"""A closed tour on a networkx graph whose nodes have planar coordinates (a road or corridor network).

The tour visits the ``visit`` nodes in the order found by networkx's travelling-salesman
approximation (``networkx.algorithms.approximation.traveling_salesman_problem`` with ``cycle=True``),
which joins consecutive visits by shortest paths in the graph. The vehicle flies that closed walk
along straight edges between node coordinates; consecutive duplicate vertices are removed, and the
result is a closed polyline parameterised by arc length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, ClassVar, Literal

import numpy as np

from sensorsched import ParameterError, Path

from .polyline import ClosedPolyline, FilletedPolyline, TurnsOfPolyline, fillet

if TYPE_CHECKING:  # networkx is imported on first use: it costs 0.1 s at start-up
    import networkx as nx

__all__ = ["GraphTour"]

NodeId = str | int


@dataclass(frozen=True, kw_only=True)
class GraphTour(TurnsOfPolyline, Path):
    """Closed walk on a graph: ``nodes`` {id: [x, y] m}, ``edges`` [[a, b], ...] or [[a, b, weight], ...].

    An edge without a weight weighs its Euclidean length (m); a given weight (> 0, e.g. a travel cost)
    steers the shortest paths and the tour order, while the vehicle still flies the straight segment.
    ``visit`` lists the nodes the tour must pass (default: every node); ``start`` is where theta = 0
    (default: the first of ``visit``). ``method`` is the TSP approximation (``christofides`` or
    ``greedy``, both deterministic); ``reverse`` flies the tour the other way round. Node ids are
    compared as text, so ``1`` and ``"1"`` name the same node. ``turn_radius`` (m): the turn model of
    the tour's corners, as for ``polygon``: absent or null, a stop-and-turn at each node; a radius rounds
    every corner by a circular fillet of it (a tour that turns back at a node, 180 degrees, has no fillet
    there and is refused).
    """

    name: ClassVar[str] = "graph-tour"
    nodes: dict[NodeId, tuple[float, float]] = field(default_factory=dict)
    edges: tuple[tuple[NodeId | float, ...], ...] = ()
    visit: tuple[NodeId, ...] | None = None
    start: NodeId | None = None
    method: Literal["christofides", "greedy"] = "christofides"
    reverse: bool = False
    turn_radius: float | None = None

    def __post_init__(self) -> None:
        if len(self.nodes) < 2:
            raise ParameterError("nodes", "needs at least 2 nodes with [x, y] coordinates (m)")
        for k, xy in self.nodes.items():
            if len(xy) != 2 or not all(math.isfinite(float(c)) for c in xy):
                raise ParameterError(f"nodes.{k}", f"needs finite [x, y] coordinates, got {xy!r}")
        if len({str(k) for k in self.nodes}) != len(self.nodes):
            raise ParameterError("nodes", "two node ids are equal as text (e.g. 1 and '1')")
        ids = {str(k) for k in self.nodes}
        if not self.edges:
            raise ParameterError("edges", "needs at least one edge [a, b] or [a, b, weight]")
        for i, e in enumerate(self.edges):
            if len(e) not in (2, 3):
                raise ParameterError(f"edges[{i}]", f"must be [a, b] or [a, b, weight], got {list(e)!r}")
            for end in e[:2]:
                if str(end) not in ids:
                    raise ParameterError(f"edges[{i}]", f"names an unknown node {end!r}")
            if str(e[0]) == str(e[1]):
                raise ParameterError(f"edges[{i}]", "joins a node to itself")
            if len(e) == 3 and not (isinstance(e[2], (int, float)) and math.isfinite(e[2]) and e[2] > 0):
                raise ParameterError(f"edges[{i}]", f"weight must be a positive number, got {e[2]!r}")
        visit = self._visit
        for v in visit:
            if v not in ids:
                raise ParameterError("visit", f"names an unknown node {v!r}")
        if len(set(visit)) < 2:
            raise ParameterError("visit", "needs at least 2 distinct nodes")
        if self.start is not None and str(self.start) not in visit:
            raise ParameterError("start", f"node {self.start!r} is not among the visited nodes")
        import networkx as nx

        G, index = self._graph
        reach = nx.node_connected_component(G, index[visit[0]])
        for v in visit:
            if index[v] not in reach:
                raise ParameterError("edges", f"node {v!r} cannot be reached from node {visit[0]!r}")
        if self._vertices.shape[0] < 2:
            raise ParameterError("nodes", "the tour's nodes all share one position")
        if self.turn_radius is not None:
            self._fillet  # noqa: B018 - built now, so that a radius that does not fit is refused here

    def __hash__(self) -> int:  # the node mapping is a dict; hash its canonical text
        return hash((self.name, repr(sorted((str(k), tuple(v)) for k, v in self.nodes.items())),
                     repr(self.edges), self.visit, self.start, self.method, self.reverse, self.turn_radius))

    # --- the graph and the tour -------------------------------------------------------------------
    @cached_property
    def _ids(self) -> list[str]:
        """Node ids as text, in the order given."""
        return [str(k) for k in self.nodes]

    @cached_property
    def _xy(self) -> np.ndarray:
        """Node coordinates (m), shape (n, 2), in the order of ``_ids``."""
        return np.array([[float(c) for c in xy] for xy in self.nodes.values()], dtype=float)

    @cached_property
    def _visit(self) -> list[str]:
        return [str(v) for v in self.visit] if self.visit is not None else list(self._ids)

    @cached_property
    def _graph(self) -> tuple[nx.Graph, dict[str, int]]:
        """The weighted graph on integer node labels (deterministic whatever the hash seed) and the map."""
        import networkx as nx

        index = {k: i for i, k in enumerate(self._ids)}
        G = nx.Graph()
        G.add_nodes_from(range(len(index)))
        for e in self.edges:
            a, b = index[str(e[0])], index[str(e[1])]
            w = float(e[2]) if len(e) == 3 else float(np.linalg.norm(self._xy[a] - self._xy[b]))
            if w <= 0:
                raise ParameterError("edges", f"nodes {e[0]!r} and {e[1]!r} share a position; give a weight")
            G.add_edge(a, b, weight=w)
        return G, index

    @cached_property
    def tour(self) -> list[str]:
        """The closed walk as node ids (text), from ``start``; the last node is joined to the first."""
        from networkx.algorithms import approximation as nxa

        G, index = self._graph
        targets = [index[v] for v in dict.fromkeys(self._visit)]
        method = nxa.christofides if self.method == "christofides" else nxa.greedy_tsp
        walk: list[int] = nxa.traveling_salesman_problem(G, weight="weight", nodes=targets, cycle=True,
                                                              method=method)
        walk = list(walk[:-1]) if len(walk) > 1 and walk[0] == walk[-1] else list(walk)
        first = index[str(self.start)] if self.start is not None else targets[0]
        k = walk.index(first)
        walk = walk[k:] + walk[:k]
        if self.reverse:
            walk = walk[:1] + walk[1:][::-1]
        return [self._ids[int(n)] for n in walk]

    @cached_property
    def _vertices(self) -> np.ndarray:
        index = self._graph[1]
        v = self._xy[[index[n] for n in self.tour]]
        keep = np.any(v != np.roll(v, 1, axis=0), axis=1)  # drop a vertex equal to its predecessor
        if not keep.any():
            return v[:1]
        return v[keep]

    @property
    def vertices(self) -> np.ndarray:
        """The polyline's vertices (m), shape (n, 2): the tour's node positions, no consecutive repeats."""
        return self._vertices.copy()

    @cached_property
    def _line(self) -> ClosedPolyline:
        return ClosedPolyline(self._vertices)

    # --- the Path interface -----------------------------------------------------------------------
    @property
    def length(self) -> float:
        if self.turn_radius is not None:
            return self._fillet.length
        return self._line.length

    def position(self, theta: np.ndarray) -> np.ndarray:
        if self.turn_radius is not None:
            return self._fillet.position(theta)
        return self._line.position(theta)

    def heading(self, theta: np.ndarray) -> np.ndarray:
        if self.turn_radius is not None:
            return self._fillet.heading(theta)
        return self._line.heading(theta)

    @property
    def resolution(self) -> float:
        if self.turn_radius is not None:
            return self._fillet.resolution
        return min(self.length / 2048.0, float(self._line.edge_lengths.min()) / 4.0)

    @cached_property
    def _fillet(self) -> FilletedPolyline:
        return fillet(self._line.vertices, self.turn_radius)
