"""Shortest collision-free paths of a key-point disc (radius r = width / 2), globally and within
the corridor of a topological path.

Paper: Section 3, "In 2D, it is easy to get the shortest point-based paths using visibility
graph, and the path can easily be adjusted for circles with radii r", and step 5 of the list
("Find collision-free visibility path for the key-point ...").

The disc is free at p when p is inside the box shrunk by r and at distance >= r from every
obstacle.  Obstacles grown by r are polygons buffered by ``R = grow_radius(r, conservative=True)``
(``r / cos(3 pi / (8 quad_segs))``, see :mod:`scenarios.geometry`), so a path that avoids them has
true clearance >= r.

* ``corridor=None``: the global shortest path on ``scenarios.geometry.disc_roadmap(scenario, r,
  conservative=True)`` (built once per scenario and radius, O(V^2) visibility tests: slow for
  large worlds, see ``bench/experiments/decomposition_scaling.py``).
* ``corridor=[region ids]``: the shortest path inside the union of the corridor's regions.  The
  free space of the disc there is ``A = corridor ∩ box_r − grown obstacles`` (the regions cover
  the whole free space, the bays of concave obstacles included).  Shortest paths in a polygonal
  domain bend only at reflex vertices of A, so the path is the shortest one on the visibility graph
  of those vertices; it is searched with A* (Euclidean heuristic) whose edges are tested lazily,
  a batch at a time, when the search reaches them, so a query tests a few hundred segments
  instead of all V^2 pairs, and no graph is built.  A is built once per corridor and cached.  With
  every region in the corridor it is the same graph as the global one, so the lengths agree.
* Compiled search (``DiscPathOptions.kernel``, the default; :mod:`wsplan.workspace.disc_kernel`).  The
  edge test "the segment lies in the closed set A" is compiled: A's boundary edges (every ring of
  every part) are packed once per corridor, with a uniform grid of them, and a segment is in A iff
  no edge crosses it properly and the midpoint of every piece between the places where it meets
  the boundary lies in A (ray parity; within ``1e-9`` of the world's size of an edge counts as on
  it), so touching A's boundary, running along it and passing through a vertex are allowed.  The
  A* itself (heap, offers, tangency filter, batches) runs compiled too, with the same offers and
  pops as :func:`_lazy_astar`, and calls back into Python only for the exact tests of a loose end
  point (below) and between chunks of pops for the deadline.  ``kernel=False`` is the shapely
  reference (``shapely.covers`` and :func:`_lazy_astar`); the two agree on the lengths
  (``tests/test_disc_paths_kernel.py``), and may differ only where a vertex lies within that
  tolerance of a segment, which GEOS decides exactly (the lengths then differ by far less).
  The rest of a query is Python (free-point tests, locating the end points, the corridor's
  cache); ``bench/experiments/disc_path_speed.py`` measures the two.
* Departures.  The corridor is extended by the regions containing ``a`` and ``b``: the key points
  other than the one that chose the topological path may start or end in a neighbouring region.
  An end point that is truly free but lies inside the conservative grown obstacles (clearance in
  ``[r, R)``, common for states made by pushing key points out of contact) would have no visible
  node; its edges are tested exactly instead (segment distance to the true obstacles >= r),
  so a path exists whenever the end points are free.
* Obstacles are the decomposition's merged obstacles (the union of the scenario's polygons,
  computed once there); the grown ones are their buffers, merged where they overlap.
* Budget: the finder checks its :class:`~wsplan.core.budget.Deadline` in the search loop (the compiled
  search: every ``KERNEL_POPS`` heap pops) and builds a
  corridor's free space under :meth:`~wsplan.core.budget.Deadline.bounded` (stage
  ``topological_search``).
"""

from __future__ import annotations

import heapq
import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import shapely

from scenarios.geometry import QUAD_SEGS, disc_roadmap, grow_radius, turning_vertices
from wsplan.core.budget import NO_DEADLINE, Deadline
from wsplan.workspace import disc_kernel as dk
from wsplan.workspace.decomposition import as_multipolygon, disjoint_union
from wsplan.workspace.regions import RegionGraph, region_graph

EMPTY = np.zeros((0, 2))
STAGE = "topological_search"
CLEAR_TOL = 1e-9  # relative: distance r * (1 - CLEAR_TOL) counts as clearance r (rounding)
KERNEL_POPS = 512  # heap pops of one compiled A* call between deadline checks (~1 ms at most)


@dataclass(frozen=True)
class DiscPathOptions:
    extend_corridor: bool = True  # add the regions of a and b to the corridor (module docstring)
    batch: int = 16  # visibility tests done together when the search first needs an edge of a node
    cache_size: int = 64  # corridors kept (free space polygon and its nodes)
    # corridor=None: "roadmap" = scenarios' DiscRoadmap (O(V^2) build, then fast queries);
    # "lazy" = the corridor search over every region (same lengths, no V^2 build; big worlds)
    global_search: str = "roadmap"
    # corridor searches by the compiled kernel (wsplan.workspace.disc_kernel); False = the shapely reference
    # (shapely.covers edge tests, the A* in Python), kept for tests and benchmarks
    kernel: bool = True


@dataclass
class _Corridor:
    space: shapely.Geometry  # A: corridor ∩ box_r − grown obstacles (prepared)
    outer: shapely.Geometry  # corridor ∩ box_r, for the exact end point edges (prepared)
    nodes: np.ndarray  # (n, 2) reflex vertices of A
    prev: np.ndarray  # (n, 2) unit vectors to their ring neighbours (the arms)
    next: np.ndarray
    packed: dk.PackedSpace | None = None  # A's boundary for the compiled edge test (options.kernel)


class DiscPathFinder:
    """Shortest disc paths in one scenario for one radius; geometry built once, queries are cheap."""

    def __init__(self, scenario, r: float | None = None, graph: RegionGraph | None = None,
                 options: DiscPathOptions = DiscPathOptions(), deadline: Deadline = NO_DEADLINE):
        self.scenario = scenario
        self.r = float(scenario.robot.radius if r is None else r)
        self.options = options
        self.deadline = deadline
        self._graph = graph
        xmin, ymin, xmax, ymax = (float(v) for v in scenario.bounds)
        self.box_r = (xmin + self.r, ymin + self.r, xmax - self.r, ymax - self.r)
        self._extent = max(xmax - xmin, ymax - ymin, 1e-300)  # scale of the kernel's contact tolerance
        self._box_geom = (shapely.box(*self.box_r) if self.box_r[0] <= self.box_r[2] and self.box_r[1] <= self.box_r[3]
                          else shapely.Polygon())
        solids = np.asarray([s for s in self.graph.decomposition.solids if not s.is_empty], dtype=object)
        self._obstacles = as_multipolygon(solids)
        shapely.prepare(self._obstacles)
        R = grow_radius(self.r, True)
        grown = shapely.buffer(solids, R, quad_segs=QUAD_SEGS) if len(solids) else solids
        deadline.check(STAGE)
        # grown obstacles that overlap are merged once here, so a corridor only assembles disjoint pieces
        self._grown = np.asarray(disjoint_union(grown, deadline, STAGE)[0], dtype=object)
        self._grown_tree = shapely.STRtree(self._grown)
        self._size = int(shapely.get_num_coordinates(self._grown).sum()) if len(self._grown) else 0
        self._roadmap = None
        self._corridors: OrderedDict[tuple[int, ...], _Corridor] = OrderedDict()
        self.segment_tests = 0  # visibility tests made by corridor queries (for benchmarks)

    # ------------------------------------------------------------------ public
    @property
    def graph(self) -> RegionGraph:
        if self._graph is None:
            self._graph = region_graph(self.scenario)
        return self._graph

    def is_free(self, p) -> bool:
        """A disc of radius r fits at p (touching counts as free)."""
        return bool(self.is_free_batch(np.asarray(p, dtype=float)[None])[0])

    def is_free_batch(self, P: np.ndarray) -> np.ndarray:
        P = np.atleast_2d(np.asarray(P, dtype=float))
        x0, y0, x1, y1 = self.box_r
        ok = (P[:, 0] >= x0) & (P[:, 0] <= x1) & (P[:, 1] >= y0) & (P[:, 1] <= y1)
        if not self._obstacles.is_empty and ok.any():
            idx = np.flatnonzero(ok)
            ok[idx[shapely.dwithin(self._obstacles, shapely.points(P[idx]), self.r * (1 - CLEAR_TOL))]] = False
            # dwithin is "<= distance"; a point exactly at r*(1-tol) is already rejected, which is what we want
        return ok

    def path(self, a, b, corridor: list[int] | None = None) -> tuple[float, np.ndarray]:
        """Length and polyline (k, 2) of the shortest disc path a -> b (within the corridor's regions
        when given); ``(inf, empty (0, 2))`` when there is none or an end point is not free."""
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        if not self.is_free_batch(np.vstack([a, b])).all():
            return math.inf, EMPTY.copy()
        if np.array_equal(a, b):
            return 0.0, np.vstack([a, b])
        if corridor is None:
            if self.options.global_search == "lazy":
                return self._corridor_path(a, b, range(len(self.graph.regions)))
            return self._global(a, b)
        return self._corridor_path(a, b, corridor)

    # ------------------------------------------------------------------ exact tests
    def _exact_clear(self, a: np.ndarray, b: np.ndarray, outer: shapely.Geometry | None) -> np.ndarray:
        """Segments a[i] -> b[i] (same shapes (m, 2)) that keep true clearance >= r (and stay in outer)."""
        lines = shapely.linestrings(np.stack([a, b], axis=1))
        ok = self.is_free_batch(a) & self.is_free_batch(b)  # box_r is convex: end points in -> segment in
        if outer is not None and ok.any():
            idx = np.flatnonzero(ok)
            ok[idx] = shapely.covers(outer, lines[idx])
        if not self._obstacles.is_empty and ok.any():
            idx = np.flatnonzero(ok)
            ok[idx[shapely.dwithin(self._obstacles, lines[idx], self.r * (1 - CLEAR_TOL))]] = False
        return ok

    # ------------------------------------------------------------------ global
    def _global(self, a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray]:
        if self._roadmap is None:
            self._roadmap = disc_roadmap(self.scenario, self.r, conservative=True)
        rm = self._roadmap
        a_ok, b_ok = rm.is_free(a), rm.is_free(b)
        if a_ok and b_ok:
            return rm.shortest_path(a, b)
        # an end point inside the conservative margin: connect it with exact tests (module docstring)
        from scenarios.geometry import visible

        def vis(p, ok, targets):
            src = np.repeat(p[None], len(targets), 0)
            return visible(rm.obstacles, rm.box, src, targets) if ok else self._exact_clear(src, targets, None)

        if self._exact_clear(a[None], b[None], None)[0]:
            return float(np.linalg.norm(b - a)), np.vstack([a, b])
        n = len(rm.nodes)
        if n == 0:
            return math.inf, EMPTY.copy()
        va, vb = vis(a, a_ok, rm.nodes), vis(b, b_ok, rm.nodes)
        if not va.any() or not vb.any():
            return math.inf, EMPTY.copy()
        ia, ib = np.flatnonzero(va), np.flatnonzero(vb)
        total = (np.linalg.norm(rm.nodes[ia] - a, axis=1)[:, None] + rm.dist[np.ix_(ia, ib)]
                 + np.linalg.norm(rm.nodes[ib] - b, axis=1)[None, :])
        k = np.unravel_index(np.argmin(total), total.shape)
        if not math.isfinite(total[k]):
            return math.inf, EMPTY.copy()
        s, t = ia[k[0]], ib[k[1]]
        chain = [t]
        while chain[-1] != s:
            chain.append(rm.pred[s, chain[-1]])
        return float(total[k]), np.vstack([a, rm.nodes[chain[::-1]], b])

    # ------------------------------------------------------------------ corridor
    def corridor_space(self, corridor) -> _Corridor:
        """The disc's free space within a corridor (cached by region set)."""
        key = tuple(sorted(set(int(c) for c in corridor)))
        hit = self._corridors.get(key)
        if hit is not None:
            self._corridors.move_to_end(key)
            return hit
        entry = self.deadline.bounded(STAGE, lambda: self._build_corridor(key), self._size)
        self._corridors[key] = entry
        if len(self._corridors) > self.options.cache_size:
            self._corridors.popitem(last=False)
        return entry

    def _build_corridor(self, key: tuple[int, ...]) -> _Corridor:
        C = self.graph.corridor_polygon(key) if key else shapely.Polygon()
        outer = shapely.intersection(C, self._box_geom)
        near = self._grown_tree.query(outer, predicate="intersects") if len(self._grown) else []
        space = shapely.difference(outer, as_multipolygon(self._grown[near])) if len(near) else outer
        nodes, prev, nxt = turning_vertices(space, left=False)
        prev, nxt = _unit(prev - nodes), _unit(nxt - nodes)
        packed = dk.pack_space(space, self._extent) if self.options.kernel else None
        shapely.prepare(space)
        shapely.prepare(outer)
        return _Corridor(space, outer, nodes, prev, nxt, packed)

    def _corridor_path(self, a: np.ndarray, b: np.ndarray, corridor) -> tuple[float, np.ndarray]:
        regions = set(int(c) for c in corridor)
        if self.options.extend_corridor:
            g = self.graph
            # both end points in one query of the triangle tree; off the free space: the nearest region
            for p, t in zip((a, b), g.decomposition.locate(np.vstack([a, b]))):
                r = int(g.triangle_region[t]) if t >= 0 else g.locate_nearest(p)
                if r is not None:
                    regions.add(r)
        cor = self.corridor_space(regions)
        pa, pb = shapely.points(a), shapely.points(b)
        # end point mode: 0 = in A (plain visibility), 1 = truly free but in the margin (exact tests)
        mode = []
        for p in (pa, pb):
            if cor.space.covers(p):
                mode.append(0)
            elif cor.outer.covers(p):
                mode.append(1)
            else:
                return math.inf, EMPTY.copy()
        pts = np.vstack([cor.nodes, a, b])
        n = len(cor.nodes)
        zero = np.zeros((2, 2))  # the end points bend nowhere: no tangency condition
        arms = (np.vstack([cor.prev, zero]), np.vstack([cor.next, zero]))
        ia, ib = n, n + 1
        loose = np.zeros(n + 2, dtype=bool)
        loose[ia], loose[ib] = bool(mode[0]), bool(mode[1])
        if cor.packed is not None:
            return self._kernel_search(cor, pts, arms, loose, ia, ib)

        def visible(u: int, ws: np.ndarray) -> np.ndarray:
            self.segment_tests += len(ws)
            src = np.repeat(pts[u][None], len(ws), 0)
            exact = np.zeros(len(ws), dtype=bool)
            if u == ia and mode[0] or u == ib and mode[1]:
                exact[:] = True
            else:
                exact |= (ws == ia) & bool(mode[0])
                exact |= (ws == ib) & bool(mode[1])
            ok = np.zeros(len(ws), dtype=bool)
            if (~exact).any():
                lines = shapely.linestrings(np.stack([src[~exact], pts[ws[~exact]]], axis=1))
                ok[~exact] = shapely.covers(cor.space, lines)
            if exact.any():
                ok[exact] = self._exact_clear(src[exact], pts[ws[exact]], cor.outer)
            return ok

        if visible(ia, np.array([ib]))[0]:
            return float(np.linalg.norm(b - a)), np.vstack([a, b])
        return _lazy_astar(pts, arms, loose, ia, ib, visible, self.options.batch, self.deadline)

    def _kernel_search(self, cor: _Corridor, pts: np.ndarray, arms: tuple[np.ndarray, np.ndarray], loose: np.ndarray,
                       start: int, goal: int) -> tuple[float, np.ndarray]:
        """:func:`_lazy_astar` with the visibility of :meth:`_corridor_path`, compiled
        (:func:`wsplan.workspace.disc_kernel.astar_run`): the same tests, offers and order of pops.

        Edges at a loose end point are tested exactly here, in shapely, when the search asks."""
        packed = cor.packed.args()
        a, b = pts[start], pts[goal]
        self.segment_tests += 1
        if loose[start] or loose[goal]:
            direct = self._exact_clear(a[None], b[None], cor.outer)[0]
        else:
            direct = dk.covers_segment(a[0], a[1], b[0], b[1], *packed)
        if direct:
            return float(np.linalg.norm(b - a)), np.vstack([a, b])
        self.deadline.check(STAGE)
        st = dk.AStarState(pts, goal, self.options.batch)
        while True:
            status = dk.astar_run(pts, arms[0], arms[1], loose, start, goal, self.options.batch, KERNEL_POPS,
                                  *st.args(), *packed)
            if status == dk.FOUND or status == dk.NOT_FOUND:
                break
            if status == dk.FULL:
                st.grow()
            elif status == dk.EXACT:
                j = st.pending[:st.ist[dk.N_PENDING]]
                u = st.ist[dk.CUR_U]
                ws = st.pool_w[j]
                st.pool_v[j] = self._exact_clear(np.repeat(pts[u][None], len(ws), 0), pts[ws], cor.outer)
            self.deadline.check(STAGE)
        self.segment_tests += int(st.ist[dk.TESTS])
        if status == dk.NOT_FOUND:
            return math.inf, EMPTY.copy()
        chain = [goal]
        while chain[-1] != start:
            chain.append(int(st.parent[chain[-1]]))
        return float(st.g[goal]), pts[chain[::-1]]


def _lazy_astar(pts: np.ndarray, arms: tuple[np.ndarray, np.ndarray], loose: np.ndarray, start: int, goal: int,
                visible, batch: int, deadline: Deadline = NO_DEADLINE) -> tuple[float, np.ndarray]:
    """A* on the reduced visibility graph of ``pts`` with lazily tested edges.

    Reduced: a shortest path leaves (and reaches) a bend vertex along a line that has both ring
    neighbours of the vertex (``arms``: the vectors to them) on one side; other edges are dropped
    before any geometric test (the end points have zero arms: no condition).  Edges at a ``loose``
    point (an end point inside the conservative margin, reached from inside A's obstacles) are
    exempt at both ends: the argument needs both segments to lie in A near the vertex.

    Every closed node u offers its edges to all open nodes in increasing f = g(u) + |u w| + h(w),
    as a stream merged through one heap; an edge is tested only when it is the best offer left,
    and then together with the next ``batch - 1`` untested offers of u.  With a consistent heuristic
    the first valid offer that reaches a node is its shortest path, as in plain A*."""
    m = len(pts)
    h = np.linalg.norm(pts - pts[goal], axis=1)
    g = np.full(m, np.inf)
    parent = np.full(m, -1)
    closed = np.zeros(m, dtype=bool)
    offers: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}  # u -> (order, f, vis -1/0/1)
    heap: list[tuple[float, int, int]] = []

    def close(u: int, gu: float, pu: int) -> None:
        closed[u] = True
        g[u], parent[u] = gu, pu
        cand = np.flatnonzero(~closed)
        dvec = pts[cand] - pts[u]
        if loose[u]:
            keep = np.ones(len(cand), dtype=bool)
        else:
            keep = (_tangent(dvec, arms[0][u], arms[1][u]) & _tangent(dvec, arms[0][cand], arms[1][cand])) | loose[cand]
        cand, dvec = cand[keep], dvec[keep]
        if not len(cand):
            return
        f = gu + np.sqrt(dvec[:, 0] ** 2 + dvec[:, 1] ** 2) + h[cand]
        order = np.argsort(f, kind="stable")
        offers[u] = (cand[order], f[order], np.full(len(cand), -1, dtype=np.int8))
        heapq.heappush(heap, (float(f[order[0]]), u, 0))

    close(start, 0.0, -1)
    while heap:
        deadline.check(STAGE)
        _, u, k = heapq.heappop(heap)
        order, f, vis = offers[u]
        if k + 1 < len(order):
            heapq.heappush(heap, (float(f[k + 1]), u, k + 1))
        w = order[k]
        if closed[w]:
            continue
        if vis[k] < 0:
            todo = k + np.flatnonzero((vis[k:] < 0) & ~closed[order[k:]])[:batch]
            vis[todo] = visible(u, order[todo])
        if not vis[k]:
            continue
        close(w, g[u] + float(np.linalg.norm(pts[w] - pts[u])), u)
        if w == goal:
            chain = [goal]
            while chain[-1] != start:
                chain.append(parent[chain[-1]])
            return float(g[goal]), pts[chain[::-1]]
    return math.inf, EMPTY.copy()


def _tangent(d: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Whether the lines along directions d (m, 2) through a vertex keep its unit arms p and q on
    one side (collinear counts, up to a relative 1e-9)."""
    c1 = d[:, 0] * p[..., 1] - d[:, 1] * p[..., 0]
    c2 = d[:, 0] * q[..., 1] - d[:, 1] * q[..., 0]
    return c1 * c2 >= -1e-12 * (d[:, 0] ** 2 + d[:, 1] ** 2)


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.sqrt((v**2).sum(1))[:, None]
    return v / np.where(n > 0, n, 1.0)


