"""Shortest paths of a disc among polygonal obstacles (visibility graph), shared by the judge's
lower bound and by wsplan's disc paths.

A disc of radius r at a point p is free when p lies outside every obstacle grown by r and
inside the bounds shrunk by r.  Grown obstacles are polygons (GEOS buffers):

* ``conservative=False`` buffers by exactly r.  GEOS places the arc vertices *on* the circle,
  so the polygon lies inside the true offset region and the shortest path among it is never
  longer than the true one: a true **lower bound** (what the metrics need).
* ``conservative=True`` buffers by r / cos(3*pi / (8*quad_segs)).  GEOS subdivides each arc
  into steps of at most pi/(2*quad_segs) but rounds, so a plain r / cos(pi / (4*quad_segs))
  can leave only ~0.9 r; the larger factor keeps the true clearance >= r (what a planner needs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import shapely
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

QUAD_SEGS = 3
# Visibility is tested against the grown obstacles eroded by EPS: a segment that slides along an
# edge or touches a corner then does not "intersect", and one fast prepared `intersects` answers.
EPS = 1e-9


def grow_radius(r: float, conservative: bool, quad_segs: int = QUAD_SEGS) -> float:
    """The radius obstacles are grown by for a disc of radius ``r`` (see the module docstring).

    Examples
    --------
    >>> grow_radius(0.1, conservative=False), round(grow_radius(0.1, conservative=True), 5)
    (0.1, 0.10824)
    """
    return r / math.cos(3 * math.pi / (8 * quad_segs)) if conservative else r


@dataclass
class DiscRoadmap:
    """Visibility graph of the free space of a disc; answers many shortest-path queries."""

    obstacles: shapely.Geometry  # union of grown obstacles, eroded by EPS so touching is allowed (prepared)
    box: shapely.Polygon  # bounds shrunk by the radius
    nodes: np.ndarray  # (V, 2) convex corners of the grown obstacles inside the box
    dist: np.ndarray  # (V, V) all-pairs shortest distances between nodes through the graph
    pred: np.ndarray  # (V, V) predecessor matrix

    @classmethod
    def build(cls, polygons: list[np.ndarray], bounds, r: float, conservative: bool,
              quad_segs: int = QUAD_SEGS) -> "DiscRoadmap":
        rr = grow_radius(r, conservative, quad_segs)
        xmin, ymin, xmax, ymax = bounds
        box = shapely.box(xmin + r, ymin + r, xmax - r, ymax - r)
        if polygons:
            grown = shapely.union_all([shapely.Polygon(p).buffer(rr, quad_segs=quad_segs) for p in polygons])
        else:
            grown = shapely.Polygon()
        nodes = turning_vertices(grown, left=True)[0]
        grown = grown.buffer(-EPS, join_style="mitre") if not grown.is_empty else grown
        shapely.prepare(grown)
        shapely.prepare(box)
        if len(nodes):
            keep = shapely.contains_xy(box, nodes[:, 0], nodes[:, 1])
            nodes = nodes[keep]
        n = len(nodes)
        if n:
            ii, jj = np.triu_indices(n, k=1)
            ok = visible(grown, box, nodes[ii], nodes[jj])
            w = np.linalg.norm(nodes[ii[ok]] - nodes[jj[ok]], axis=1)
            graph = csr_matrix((np.r_[w, w], (np.r_[ii[ok], jj[ok]], np.r_[jj[ok], ii[ok]])), shape=(n, n))
            dist, pred = dijkstra(graph, directed=False, return_predecessors=True)
        else:
            dist = np.zeros((0, 0))
            pred = np.zeros((0, 0), dtype=int)
        return cls(grown, box, nodes, dist, pred)

    def is_free(self, p: np.ndarray) -> bool:
        pt = shapely.Point(p)
        return bool(self.box.covers(pt) and not self.obstacles.intersects(pt))

    def shortest_path(self, a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray]:
        """Length and polyline ``(k, 2)`` of the shortest disc path a -> b; ``(inf, empty)`` if none."""
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        if visible(self.obstacles, self.box, a[None], b[None])[0]:
            return float(np.linalg.norm(b - a)), np.vstack([a, b])
        n = len(self.nodes)
        if n == 0:
            return math.inf, np.zeros((0, 2))
        va = visible(self.obstacles, self.box, np.repeat(a[None], n, 0), self.nodes)
        vb = visible(self.obstacles, self.box, np.repeat(b[None], n, 0), self.nodes)
        if not va.any() or not vb.any():
            return math.inf, np.zeros((0, 2))
        da = np.where(va, np.linalg.norm(self.nodes - a, axis=1), np.inf)
        db = np.where(vb, np.linalg.norm(self.nodes - b, axis=1), np.inf)
        ia, ib = np.flatnonzero(va), np.flatnonzero(vb)
        total = da[ia, None] + self.dist[np.ix_(ia, ib)] + db[None, ib]
        k = np.unravel_index(np.argmin(total), total.shape)
        best = float(total[k])
        if not math.isfinite(best):
            return math.inf, np.zeros((0, 2))
        s, t = ia[k[0]], ib[k[1]]
        chain = [t]
        while chain[-1] != s:
            chain.append(self.pred[s, chain[-1]])
        return best, np.vstack([a, self.nodes[chain[::-1]], b])


def turning_vertices(geom: shapely.Geometry, left: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ring vertices of the polygons of ``geom`` that turn left (``left=True``) or right, with the
    interior kept on the left of every ring (exterior ccw, holes cw), and each one's previous and
    next ring vertex.

    Left turns of obstacle rings are their convex corners; right turns of a free-space polygon
    are its reflex corners.  Either way they are the only places a shortest path bends.

    Examples
    --------
    >>> vertices, previous, following = turning_vertices(shapely.box(0, 0, 1, 1), left=True)
    >>> vertices.tolist()  # the square's four corners, counter-clockwise
    [[1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]]
    """
    out, before, after = [], [], []
    for poly in shapely.get_parts(geom):
        if poly.is_empty or poly.geom_type != "Polygon":
            continue
        poly = shapely.orient_polygons(poly)
        for ring in [poly.exterior, *poly.interiors]:
            pts = np.asarray(ring.coords)[:-1]
            if len(pts) < 3:
                continue
            prev, nxt = np.roll(pts, 1, axis=0), np.roll(pts, -1, axis=0)
            back, ahead = pts - prev, nxt - pts
            cross = back[:, 0] * ahead[:, 1] - back[:, 1] * ahead[:, 0]
            keep = cross > 1e-12 if left else cross < -1e-12
            out.append(pts[keep])
            before.append(prev[keep])
            after.append(nxt[keep])
    if not out:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2))
    return np.vstack(out), np.vstack(before), np.vstack(after)


def visible(obstacles: shapely.Geometry, box: shapely.Polygon, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Whether each segment a[i] -> b[i] stays in the (closed) box and clear of ``obstacles``
    (the eroded grown obstacles, so sliding along an edge counts as clear).

    Examples
    --------
    >>> a, b = np.array([[0.5, 0.5], [0.5, 0.5]]), np.array([[2.5, 0.5], [2.5, 2.5]])
    >>> visible(shapely.box(1, 1, 2, 2), shapely.box(0, 0, 3, 3), a, b)  # the diagonal crosses the obstacle
    array([ True, False])
    """
    a = np.atleast_2d(a)
    b = np.atleast_2d(b)
    lines = shapely.linestrings(np.stack([a, b], axis=1))
    ok = shapely.covers(box, lines)
    if obstacles.is_empty:
        return ok
    idx = np.flatnonzero(ok)
    if len(idx):
        ok[idx[shapely.intersects(obstacles, lines[idx])]] = False
    return ok


@lru_cache(maxsize=64)
def _cached_roadmap(key) -> DiscRoadmap:
    polys, bounds, r, conservative = key
    return DiscRoadmap.build([np.asarray(p) for p in polys], bounds, r, conservative)


def disc_roadmap(scenario, r: float | None = None, conservative: bool = False) -> DiscRoadmap:
    """The (cached) visibility roadmap of a scenario's free space for a disc of radius r.

    Examples
    --------
    >>> from scenarios import Robot, Scenario
    >>> wall = np.array([[1.8, 0.0], [2.2, 0.0], [2.2, 1.5], [1.8, 1.5]])
    >>> s = Scenario("wall", (0, 0, 4, 2), [wall], Robot((0.5,), 0.2), np.r_[0.5, 0.5, 0], np.r_[3.5, 0.5, 0])
    >>> length, polyline = disc_roadmap(s).shortest_path(np.r_[0.5, 0.5], np.r_[3.5, 0.5])
    >>> round(length, 3), len(polyline) > 2  # round the wall's top, longer than the straight 3.0
    (3.816, True)
    """
    r = scenario.robot.radius if r is None else r
    obstacles = tuple(tuple(map(tuple, p)) for p in scenario.obstacles)
    key = (obstacles, tuple(scenario.bounds), float(r), bool(conservative))
    return _cached_roadmap(key)
