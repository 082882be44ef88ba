"""Topological paths: region sequences from the start's region to the goal's, cheapest first.

Paper: Section 3, steps 3 and 4 of the list "we can find workspace paths as follows": select a
path on the adjacency graph G_A with a low estimated cost; if the sequence of free regions does
not allow a path for the robot, return to step 3 for the next one.

* Portals narrower than the robot's width (``Portal.clearance < width``) are removed first, so no
  candidate ever crosses one.  The regions' insides are not checked here (see
  :mod:`wsplan.workspace.regions`); the next stage rejects a candidate whose corridor admits no disc path.
* Estimated cost (the paper leaves it open): a region sequence ``R_0 .. R_m`` is the polyline
  ``start -> x_01 -> x_12 -> ... -> goal`` through the portal crossings (centres of the widest
  discs); written as a sum over graph edges it is ``|p(R_i) - x_i,i+1| + |x_i,i+1 - p(R_i+1)|`` with
  ``p`` the start / goal for the end regions and, for the others, the mean of the region's portal
  crossings (the exact length through a two-portal corridor, a Steiner-like centre for a
  junction).  Additive weights keep Yen's algorithm exact for this cost.
* Candidates are Yen's k shortest loopless paths, produced lazily: the caller pulls the next one
  only when the previous failed.  Departure: when start and goal lie in the same region the only
  loopless sequence is that region.
* A point in a concave obstacle's bay is in a region like any other (the bay is folded into the
  region across its mouth, :mod:`wsplan.workspace.regions`); a point off the free space is mapped to the
  nearest region (:meth:`~wsplan.workspace.regions.RegionGraph.locate_nearest`).
* Budget: the search checks its :class:`~wsplan.core.budget.Deadline` once per spur search (stage
  ``topological_search``).
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Iterator

import numpy as np

from wsplan.core.budget import NO_DEADLINE, Deadline
from wsplan.workspace.regions import RegionGraph

STAGE = "topological_search"


def topological_paths(graph: RegionGraph, start_xy, goal_xy, width: float,
                      deadline: Deadline = NO_DEADLINE) -> Iterator[list[int]]:
    """Region-id sequences start region -> goal region in increasing estimated cost (lazy)."""
    s = graph.locate_nearest(start_xy)
    t = graph.locate_nearest(goal_xy)
    if s is None or t is None:
        return
    if s == t:
        yield [s]
        return
    pos = np.array([r.point for r in graph.regions], dtype=float).reshape(-1, 2)
    pos[s] = start_xy
    pos[t] = goal_xy
    ea, eb, crossing, clearance = graph.edge_arrays
    ok = clearance >= width
    ea, eb, crossing = ea[ok], eb[ok], crossing[ok]
    w = np.linalg.norm(pos[ea] - crossing, axis=1) + np.linalg.norm(crossing - pos[eb], axis=1)
    adj: dict[int, dict[int, float]] = {}
    for u, v, wt in zip(ea.tolist(), eb.tolist(), w.tolist()):
        adj.setdefault(u, {})[v] = wt
        adj.setdefault(v, {})[u] = wt
    yield from yen(adj, s, t, deadline)


def path_cost(adj: dict[int, dict[int, float]], path: list[int]) -> float:
    return float(sum(adj[a][b] for a, b in zip(path, path[1:])))


def dijkstra(adj: dict[int, dict[int, float]], source: int, target: int,
             banned_nodes: set[int] = frozenset(), banned_edges: set[tuple[int, int]] = frozenset()
             ) -> tuple[float, list[int]] | None:
    """Shortest path source -> target avoiding the banned nodes and (directed) edges."""
    dist = {source: 0.0}
    prev: dict[int, int] = {}
    heap = [(0.0, source)]
    done: set[int] = set()
    while heap:
        d, u = heapq.heappop(heap)
        if u in done:
            continue
        if u == target:
            path = [u]
            while path[-1] != source:
                path.append(prev[path[-1]])
            return d, path[::-1]
        done.add(u)
        for v, w in adj.get(u, {}).items():
            if v in banned_nodes or v in done or (u, v) in banned_edges:
                continue
            nd = d + w
            if nd < dist.get(v, np.inf):
                dist[v] = nd
                prev[v] = u
                heapq.heappush(heap, (nd, v))
    return None


def yen(adj: dict[int, dict[int, float]], source: int, target: int,
        deadline: Deadline = NO_DEADLINE) -> Iterator[list[int]]:
    """Yen's k shortest loopless paths, lazily, in non-decreasing cost (ties: fewer regions first)."""
    first = dijkstra(adj, source, target)
    if first is None:
        return
    accepted: list[list[int]] = [first[1]]
    yield first[1]
    tie = itertools.count()
    candidates: list[tuple[float, int, int, list[int]]] = []
    seen = {tuple(first[1])}
    while True:
        last = accepted[-1]
        for i in range(len(last) - 1):
            deadline.check(STAGE)
            spur, root = last[i], last[: i + 1]
            banned_edges = {(p[i], p[i + 1]) for p in accepted if len(p) > i + 1 and p[: i + 1] == root}
            found = dijkstra(adj, spur, target, set(root[:-1]), banned_edges)
            if found is None:
                continue
            path = root[:-1] + found[1]
            if tuple(path) in seen:
                continue
            seen.add(tuple(path))
            heapq.heappush(candidates, (path_cost(adj, path), len(path), next(tie), path))
        if not candidates:
            return
        path = heapq.heappop(candidates)[3]
        accepted.append(path)
        yield path
