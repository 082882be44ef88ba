"""Workspace decomposition: the exact constrained Delaunay triangulation of the free space as it
is (box minus the union of the obstacles), each triangle classified by the obstacles its vertices
touch.

Paper: Section 3 ("Workspace Initial Paths"), the paragraph "The categorization process can be
described as follows": triangulate the free space on the obstacle vertices, after taking the
convex hull of every obstacle and merging intersecting hulls, and label every triangle by the
(one, two, three) obstacles its vertices come from; the box boundary counts as an obstacle.

How it is done here, and where it departs from the paper:

* Departure: no convex hulls.  The obstacles are taken as given -- concave ones, thin walls --
  and obstacles that touch or overlap are **unioned** into one *merged obstacle* (a connected
  component of the union; the paper's merging of intersecting hulls, without the hulls).  The
  hull of a concave obstacle swallows free space: the inside of a thin C-shaped wall, a bug
  trap's chamber or the channel between interlocking combs would not exist, and a robot starting
  there would have no region at all.  Here every free part of the box is triangulated, and a
  region inside an obstacle's hull is a region like any other.
* The triangulation is the exact constrained Delaunay triangulation (GEOS, via
  ``shapely.constrained_delaunay_triangles``) of the free polygon ``box - union(obstacles)``.  Its
  vertices are the obstacle vertices, the points where overlapping obstacles cross, the box
  corners and the points where obstacles cross the box edge; every obstacle edge and every box
  edge is a triangle edge.
* Ids: a vertex gets the id of the merged obstacle it lies on (its smallest scenario index), so
  the triangles between two obstacles that overlap are one-obstacle triangles, as they would be
  between two parts of one concave obstacle.  The boundary is ``-1``; a vertex on an obstacle
  *and* the box edge belongs to the obstacle.  A concave obstacle's bay is made of one-obstacle
  triangles (all vertices on that obstacle); :mod:`wsplan.workspace.regions` folds such dead ends into the
  region across their mouth.
* Budget: :func:`decompose` takes a :class:`wsplan.core.budget.Deadline` and checks it between its
  steps (the union and the triangulation are single GEOS calls: the planner runs the whole
  decomposition under :meth:`~wsplan.core.budget.Deadline.bounded`, which returns at the deadline).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from wsplan.core.budget import NO_DEADLINE, Deadline

BOUNDARY = -1
STAGE = "decomposition"


@dataclass
class Decomposition:
    """The triangulated free space of a scenario (independent of the robot)."""

    bounds: tuple[float, float, float, float]
    obstacles: list[shapely.Polygon]  # the scenario's obstacles as given
    solids: list[shapely.Geometry]  # merged obstacles: connected components of the union, clipped to the box
    solid_ids: np.ndarray  # (M,) id of each merged obstacle = smallest scenario index in it
    groups: list[tuple[int, ...]]  # scenario obstacle indices of each merged obstacle
    obstacle_solid: np.ndarray  # (n_obstacles,) merged obstacle (index into solids) of each scenario obstacle
    free: shapely.Geometry  # box minus the merged obstacles (Polygon or MultiPolygon)
    vertices: np.ndarray  # (V, 2)
    triangles: np.ndarray  # (T, 3) int, counter-clockwise
    vertex_obstacle: np.ndarray  # (V,) merged obstacle id of each vertex, -1 = boundary
    triangle_obstacles: np.ndarray  # (T, 3) obstacle id of each triangle's vertices
    triangle_class: np.ndarray  # (T,) number of distinct obstacles among the vertices: 1, 2 or 3
    neighbors: np.ndarray  # (T, 3) triangle across the edge opposite vertex i, -1 = obstacle or box edge
    _tree: shapely.STRtree = field(repr=False)
    _tri_geoms: np.ndarray = field(repr=False)

    @property
    def n_triangles(self) -> int:
        return len(self.triangles)

    @property
    def solid(self) -> shapely.Geometry:
        """All merged obstacles as one (Multi)Polygon (they are pairwise disjoint: no overlay)."""
        return as_multipolygon(self.solids)

    def edge(self, t: int, i: int) -> tuple[int, int]:
        """Vertex indices of the edge of triangle t opposite its vertex i."""
        tri = self.triangles[t]
        return int(tri[(i + 1) % 3]), int(tri[(i + 2) % 3])

    def triangle_areas(self) -> np.ndarray:
        P = self.vertices[self.triangles]
        d1, d2 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
        return 0.5 * np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])

    def locate(self, xy) -> np.ndarray | int:
        """Triangle containing each point (closed triangles; the lowest index on shared edges),
        ``-1`` outside the free space.  One point -> int, (m, 2) -> (m,) array."""
        P = np.asarray(xy, dtype=float)
        single = P.ndim == 1
        P = np.atleast_2d(P)
        out = np.full(len(P), -1, dtype=int)
        if len(self.triangles):
            qi, ti = self._tree.query(shapely.points(P), predicate="intersects")
            # several triangles share an edge point: keep the lowest index for a deterministic answer
            order = np.lexsort((ti, qi))
            qi, ti = qi[order], ti[order]
            first = np.r_[True, qi[1:] != qi[:-1]] if len(qi) else np.zeros(0, bool)
            out[qi[first]] = ti[first]
        return int(out[0]) if single else out

    def locate_nearest(self, xy) -> int:
        """Like :meth:`locate` for one point, but a point off the free space (inside an obstacle or
        outside the box) maps to the nearest triangle; ``-1`` only without triangles."""
        p = np.asarray(xy, dtype=float)
        t = self.locate(p)
        if t >= 0 or not len(self.triangles):
            return t
        return int(self._tree.nearest(shapely.Point(p)))


def clusters(geoms: np.ndarray) -> list[np.ndarray]:
    """Groups of geometries (indices) connected by intersection (touching counts)."""
    n = len(geoms)
    if n == 0:
        return []
    ii, jj = shapely.STRtree(geoms).query(geoms, predicate="intersects")
    _, comp = connected_components(coo_matrix((np.ones(len(ii)), (ii, jj)), shape=(n, n)), directed=False)
    order = np.argsort(comp, kind="stable")
    return np.split(order, np.flatnonzero(np.diff(comp[order])) + 1)


def disjoint_union(geoms: np.ndarray, deadline: Deadline = NO_DEADLINE,
                   stage: str = STAGE) -> tuple[list[shapely.Geometry], list[np.ndarray]]:
    """Union of polygons computed cluster by cluster: only geometries that intersect are overlaid
    (overlay is the expensive part).  Returns the pairwise disjoint cluster shapes and members."""
    geoms = np.asarray(geoms, dtype=object)
    groups = clusters(geoms)
    shapes = []
    for g in groups:
        if len(g) > 1:
            deadline.check(stage)
        shapes.append(geoms[g[0]] if len(g) == 1 else shapely.union_all(geoms[g]))
    return shapes, groups


def as_multipolygon(shapes) -> shapely.Geometry:
    """Pairwise disjoint (polygonal) shapes as one MultiPolygon, without an overlay."""
    if not len(shapes):
        return shapely.Polygon()
    return shapely.multipolygons(shapely.get_parts(np.asarray(shapes, dtype=object)))


def ring_edges(geoms) -> tuple[np.ndarray, np.ndarray]:
    """Start and end points (m, 2) of every edge of every ring (outer and holes) of the polygons in
    ``geoms`` (a geometry or an array of them; other kinds of geometry are left out).

    >>> a, b = ring_edges(shapely.box(0, 0, 2, 1))
    >>> len(a), a[0].tolist(), b[0].tolist()
    (4, [2.0, 0.0], [2.0, 1.0])
    """
    parts = shapely.get_parts(np.asarray(geoms, dtype=object))
    polys = parts[shapely.get_type_id(parts) == 3] if len(parts) else parts  # 3 = Polygon
    if not len(polys):
        return np.zeros((0, 2)), np.zeros((0, 2))
    xy, ring = shapely.get_coordinates(shapely.get_rings(polys), return_index=True)
    same = ring[1:] == ring[:-1]  # rings are closed: consecutive coordinates of one ring are an edge
    return xy[:-1][same], xy[1:][same]


def merge_obstacles(polygons: list[shapely.Polygon], box: shapely.Polygon, deadline: Deadline = NO_DEADLINE
                    ) -> tuple[list[shapely.Geometry], list[tuple[int, ...]]]:
    """Obstacles that touch or overlap unioned into merged obstacles (clipped to the box).
    Returns the merged shapes, pairwise disjoint, and for each the scenario obstacle indices it
    holds (sorted), in increasing order of their smallest index."""
    if not polygons:
        return [], []
    merged, members = disjoint_union(np.asarray(polygons, dtype=object), deadline)
    groups = [tuple(int(m) for m in np.sort(g)) for g in members]
    merged = np.asarray(merged, dtype=object)
    out = ~shapely.within(merged, box)  # only obstacles that stick out of the box need clipping
    if out.any():
        merged[out] = shapely.intersection(merged[out], box)
    order = np.argsort([g[0] for g in groups], kind="stable")  # ids increase with the merged index
    return [merged[k] for k in order], [groups[k] for k in order]


def decompose(scenario, deadline: Deadline = NO_DEADLINE) -> Decomposition:
    """Triangulate the free space of a scenario (box minus the union of its obstacles)."""
    return decompose_polygons([np.asarray(p, dtype=float) for p in scenario.obstacles], tuple(scenario.bounds),
                              deadline)


def decompose_polygons(polygons: list[np.ndarray], bounds, deadline: Deadline = NO_DEADLINE) -> Decomposition:
    xmin, ymin, xmax, ymax = (float(v) for v in bounds)
    box = shapely.box(xmin, ymin, xmax, ymax)
    obstacles = [shapely.Polygon(p) for p in polygons]
    solids, groups = merge_obstacles(obstacles, box, deadline)
    solid_ids = np.array([g[0] for g in groups], dtype=int)
    obstacle_solid = np.empty(len(obstacles), dtype=int)
    for m, g in enumerate(groups):
        obstacle_solid[list(g)] = m
    deadline.check(STAGE)
    # merged obstacles are pairwise disjoint (not even touching), so their parts form a valid MultiPolygon
    blocked = [s for s in solids if not s.is_empty]
    free = shapely.normalize(shapely.difference(box, as_multipolygon(blocked)) if blocked else box)
    deadline.check(STAGE)

    tri_geoms = np.asarray(shapely.get_parts(shapely.constrained_delaunay_triangles(free)), dtype=object)
    deadline.check(STAGE)
    tri_geoms = tri_geoms[shapely.area(tri_geoms) > 0] if len(tri_geoms) else tri_geoms
    if len(tri_geoms):
        rings = shapely.get_coordinates(shapely.get_exterior_ring(tri_geoms)).reshape(len(tri_geoms), 4, 2)[:, :3]
        # CDT vertices are the input vertices bit for bit, so exact row matching finds the shared ones
        flat = np.ascontiguousarray(rings.reshape(-1, 2))
        _, first, inverse = np.unique(flat.view(np.dtype((np.void, 16))).ravel(), return_index=True,
                                      return_inverse=True)
        vertices = flat[first]
        triangles = inverse.reshape(-1, 3).astype(int)
        P = vertices[triangles]
        cross = ((P[:, 1, 0] - P[:, 0, 0]) * (P[:, 2, 1] - P[:, 0, 1])
                 - (P[:, 1, 1] - P[:, 0, 1]) * (P[:, 2, 0] - P[:, 0, 0]))
        triangles[cross < 0] = triangles[cross < 0][:, ::-1]
        tri_geoms = shapely.polygons(vertices[triangles])
    else:
        vertices = np.zeros((0, 2))
        triangles = np.zeros((0, 3), dtype=int)

    vertex_obstacle = _vertex_obstacles(vertices, obstacles, solid_ids[obstacle_solid], (xmin, ymin, xmax, ymax))
    tri_obs = vertex_obstacle[triangles] if len(triangles) else np.zeros((0, 3), dtype=int)
    s = np.sort(tri_obs, axis=1)
    tri_class = (1 + (s[:, 1] != s[:, 0]) + (s[:, 2] != s[:, 1])).astype(int)
    neighbors = _triangle_neighbors(triangles)
    tree = shapely.STRtree(tri_geoms)
    deadline.check(STAGE)
    return Decomposition((xmin, ymin, xmax, ymax), obstacles, solids, solid_ids, groups, obstacle_solid, free,
                         vertices, triangles, vertex_obstacle, tri_obs, tri_class, neighbors, tree, tri_geoms)


def _vertex_obstacles(vertices: np.ndarray, obstacles, merged_id: np.ndarray, bounds) -> np.ndarray:
    """Merged obstacle id of every triangulation vertex: that of a (scenario) obstacle it lies on
    (crossings of overlapping obstacles and of the box edge are within rounding of the obstacle's
    boundary); anything else is the boundary."""
    out = np.full(len(vertices), BOUNDARY, dtype=int)
    if not len(vertices) or not len(obstacles):
        return out
    scale = max(bounds[2] - bounds[0], bounds[3] - bounds[1])
    tol = 1e-9 * scale
    qi, oi = shapely.STRtree(obstacles).query(shapely.points(vertices), predicate="dwithin", distance=tol)
    out[qi] = merged_id[oi]  # obstacles a vertex lies on all belong to one merged obstacle
    return out


def _triangle_neighbors(triangles: np.ndarray) -> np.ndarray:
    """(T, 3): the triangle sharing the edge opposite vertex i, or -1 (an obstacle or box edge)."""
    T = len(triangles)
    nb = np.full((T, 3), -1, dtype=int)
    if not T:
        return nb
    e = np.stack([triangles[:, [1, 2]], triangles[:, [2, 0]], triangles[:, [0, 1]]], axis=1).reshape(-1, 2)
    e.sort(axis=1)
    _, inv, counts = np.unique(np.ascontiguousarray(e).view(np.dtype((np.void, e.itemsize * 2))).ravel(),
                               return_inverse=True, return_counts=True)
    inv = inv.ravel()
    order = np.argsort(inv, kind="stable")
    shared = counts[inv[order]] == 2
    pairs = order[shared].reshape(-1, 2)  # the two half-edges of every interior edge, adjacent after sorting
    a, b = pairs[:, 0], pairs[:, 1]
    nb[a // 3, a % 3] = b // 3
    nb[b // 3, b % 3] = a // 3
    return nb
