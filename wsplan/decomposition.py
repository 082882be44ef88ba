"""Workspace decomposition: convex hulls, merged hulls and a constrained Delaunay triangulation
of the free space, each triangle classified by the obstacles its vertices touch.

Paper: Section 3 ("Workspace Initial Paths"), the paragraph "The categorization process can be
described as follows": triangulate the free space on the obstacle vertices, after taking the
convex hull of every obstacle and merging intersecting hulls, and label every triangle by the
(one, two, three) obstacles its vertices come from; the box boundary counts as an obstacle.

How it is done here, and where it departs from the paper:

* The triangulation is the exact constrained Delaunay triangulation (GEOS, via
  ``shapely.constrained_delaunay_triangles``) of the free polygon ``box - union(hulls)``.  Its
  vertices are the hull vertices, the box corners and the points where hulls cross the box edge;
  every hull edge and every box edge is a triangle edge.
* Merging: hulls that intersect (touching counts) form one *merged obstacle* whose shape is the
  **union** of their hulls, not the hull of the union.  The paper does not say which; the hull of
  the union swallows free space (the inside of a ring of touching walls, a start position between
  two walls that meet at a corner) and would need iterating to a fixpoint.  The price: a merged
  obstacle can be concave, and the triangles in its pockets have all three vertices on it
  (class 1); :mod:`wsplan.regions` folds those into the neighbouring region.
* Departure: a free part of a hull that opens onto the outside at two or more places (a channel
  between interlocking obstacles, ``quick_zigzag_4r``) is given back to the free space; only bays
  (one opening) stay blocked.  Blocking channels would cut the world in two.
* Ids: a vertex keeps the index of the scenario obstacle it lies on (the lower one where two
  touch), so a channel between two merged obstacles is a two-obstacle corridor; a vertex made by
  the union of merged hulls gets the merged obstacle's id (its smallest scenario index).  The
  boundary is ``-1``; a vertex on an obstacle *and* the box edge belongs to the obstacle.
* Key points can sit inside a hull but outside the obstacle (a pocket of a concave obstacle); the
  triangulation does not cover pockets, so :meth:`Decomposition.locate` answers ``-1`` there and
  :meth:`Decomposition.locate_nearest` maps a pocket to the triangle across its mouth.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

BOUNDARY = -1


@dataclass
class Decomposition:
    """The triangulated free space of a scenario (independent of the robot)."""

    bounds: tuple[float, float, float, float]
    obstacles: list[shapely.Polygon]  # the scenario's obstacles as given
    hulls: list[shapely.Geometry]  # blocked shapes: union of intersecting hulls minus channels, clipped to the box
    hull_ids: np.ndarray  # (M,) id of each merged obstacle = smallest scenario index in it
    groups: list[tuple[int, ...]]  # scenario obstacle indices of each merged obstacle
    obstacle_hull: np.ndarray  # (n_obstacles,) merged obstacle (index into hulls) of each scenario obstacle
    free: shapely.Geometry  # box minus the merged hulls (Polygon or MultiPolygon)
    pockets: list[shapely.Geometry]  # free but blocked parts of the hulls (bays: one opening)
    vertices: np.ndarray  # (V, 2)
    triangles: np.ndarray  # (T, 3) int, counter-clockwise
    vertex_obstacle: np.ndarray  # (V,) obstacle id of each vertex, -1 = boundary
    triangle_obstacles: np.ndarray  # (T, 3) obstacle id of each triangle's vertices
    triangle_class: np.ndarray  # (T,) number of distinct obstacles among the vertices: 1, 2 or 3
    neighbors: np.ndarray  # (T, 3) triangle across the edge opposite vertex i, -1 = hull or box edge
    _tree: shapely.STRtree = field(repr=False)
    _tri_geoms: np.ndarray = field(repr=False)

    @property
    def n_triangles(self) -> int:
        return len(self.triangles)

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
        ``-1`` outside the triangulated free space.  One point -> int, (m, 2) -> (m,) array."""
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
        """Like :meth:`locate` for one point, but a point in a hull pocket maps to the triangle across
        the pocket's mouth, and any other point off the free space to the nearest triangle."""
        p = np.asarray(xy, dtype=float)
        t = self.locate(p)
        if t >= 0 or not len(self.triangles):
            return t
        pt = shapely.Point(p)
        for hull, members in zip(self.hulls, self.groups):
            if not hull.covers(pt):
                continue
            pocket_space = hull.difference(shapely.union_all([self.obstacles[i] for i in members]))
            for pocket in shapely.get_parts(pocket_space):
                if not pocket.covers(pt):
                    continue
                mouth = pocket.boundary.intersection(hull.boundary)
                pieces = [g for g in shapely.get_parts(shapely.line_merge(mouth) if mouth.length > 0 else mouth)
                          if g.length > 0]
                if pieces:
                    best = max(pieces, key=lambda g: g.length)
                    t = self.locate(np.asarray(best.interpolate(0.5, normalized=True).coords[0]))
                    if t >= 0:
                        return t
        return int(self._tree.nearest(pt))


def clusters(geoms: np.ndarray) -> list[np.ndarray]:
    """Groups of geometries (indices) connected by intersection (touching counts)."""
    n = len(geoms)
    if n == 0:
        return []
    ii, jj = shapely.STRtree(geoms).query(geoms, predicate="intersects")
    _, comp = connected_components(coo_matrix((np.ones(len(ii)), (ii, jj)), shape=(n, n)), directed=False)
    order = np.argsort(comp, kind="stable")
    return np.split(order, np.flatnonzero(np.diff(comp[order])) + 1)


def disjoint_union(geoms: np.ndarray) -> tuple[list[shapely.Geometry], list[np.ndarray]]:
    """Union of polygons computed cluster by cluster: only geometries that intersect are overlaid
    (overlay is the expensive part).  Returns the pairwise disjoint cluster shapes and members."""
    geoms = np.asarray(geoms, dtype=object)
    groups = clusters(geoms)
    return [geoms[g[0]] if len(g) == 1 else shapely.union_all(geoms[g]) for g in groups], groups


def as_multipolygon(shapes) -> shapely.Geometry:
    """Pairwise disjoint (polygonal) shapes as one MultiPolygon, without an overlay."""
    if not len(shapes):
        return shapely.Polygon()
    return shapely.multipolygons(shapely.get_parts(np.asarray(shapes, dtype=object)))


def merge_hulls(polygons: list[shapely.Polygon], box: shapely.Polygon) -> tuple[list[shapely.Geometry], list[tuple[int, ...]]]:
    """Convex hull of every obstacle, intersecting hulls merged into their union (clipped to the box).
    Returns the merged shapes and, for each, the scenario obstacle indices it holds (sorted)."""
    if not polygons:
        return [], []
    hulls = shapely.convex_hull(np.asarray(polygons, dtype=object))
    merged, members = disjoint_union(hulls)
    groups = [tuple(int(m) for m in np.sort(g)) for g in members]
    merged = np.asarray(merged, dtype=object)
    out = ~shapely.within(merged, box)  # only obstacles that stick out of the box need clipping
    if out.any():
        merged[out] = shapely.intersection(merged[out], box)
    order = np.argsort([g[0] for g in groups], kind="stable")  # ids increase with the merged index
    return [merged[k] for k in order], [groups[k] for k in order]


def decompose(scenario) -> Decomposition:
    """Triangulate the free space of a scenario (box minus merged obstacle hulls)."""
    return decompose_polygons([np.asarray(p, dtype=float) for p in scenario.obstacles], tuple(scenario.bounds))


def decompose_polygons(polygons: list[np.ndarray], bounds) -> Decomposition:
    xmin, ymin, xmax, ymax = (float(v) for v in bounds)
    box = shapely.box(xmin, ymin, xmax, ymax)
    obstacles = [shapely.Polygon(p) for p in polygons]
    hulls, groups = merge_hulls(obstacles, box)
    hull_ids = np.array([g[0] for g in groups], dtype=int)
    obstacle_hull = np.empty(len(obstacles), dtype=int)
    for m, g in enumerate(groups):
        obstacle_hull[list(g)] = m
    # Pockets: the free parts of a hull.  A bay (one mouth) stays blocked, as the paper wants; a
    # channel (two or more mouths, e.g. between two interlocking obstacles) is given back to the
    # free space, or the hulls would cut the world in two.
    pockets = []
    for m, members in enumerate(groups):
        # a single convex obstacle equals its hull; everything else may leave free space inside the hull
        if len(members) == 1 and hulls[m].area <= obstacles[members[0]].area * (1 + 1e-9):
            continue
        solid = obstacles[members[0]] if len(members) == 1 else shapely.union_all([obstacles[i] for i in members])
        channels = []
        for part in shapely.get_parts(shapely.difference(hulls[m], solid)):
            if part.area <= 1e-12 * box.area:
                continue
            (channels if _mouths(part, hulls[m], box) >= 2 else pockets).append(part)
        if channels:
            hulls[m] = shapely.difference(hulls[m], shapely.union_all(channels))
    # merged hulls are pairwise disjoint (not even touching), so their parts form a valid MultiPolygon
    blocked = as_multipolygon(hulls)
    free = shapely.difference(box, blocked) if hulls else box
    free = shapely.normalize(free)

    tri_geoms = np.asarray(shapely.get_parts(shapely.constrained_delaunay_triangles(free)), dtype=object)
    tri_geoms = tri_geoms[shapely.area(tri_geoms) > 0] if len(tri_geoms) else tri_geoms
    if len(tri_geoms):
        rings = shapely.get_coordinates(shapely.get_exterior_ring(tri_geoms)).reshape(len(tri_geoms), 4, 2)[:, :3]
        # CDT vertices are the input vertices bit for bit, so exact row matching finds the shared ones
        flat = np.ascontiguousarray(rings.reshape(-1, 2))
        _, first, inverse = np.unique(flat.view(np.dtype((np.void, 16))).ravel(), return_index=True, return_inverse=True)
        vertices = flat[first]
        triangles = inverse.reshape(-1, 3).astype(int)
        P = vertices[triangles]
        cross = (P[:, 1, 0] - P[:, 0, 0]) * (P[:, 2, 1] - P[:, 0, 1]) - (P[:, 1, 1] - P[:, 0, 1]) * (P[:, 2, 0] - P[:, 0, 0])
        triangles[cross < 0] = triangles[cross < 0][:, ::-1]
        tri_geoms = shapely.polygons(vertices[triangles])
    else:
        vertices = np.zeros((0, 2))
        triangles = np.zeros((0, 3), dtype=int)

    vertex_obstacle = _vertex_obstacles(vertices, obstacles, hulls, hull_ids, (xmin, ymin, xmax, ymax))
    tri_obs = vertex_obstacle[triangles] if len(triangles) else np.zeros((0, 3), dtype=int)
    s = np.sort(tri_obs, axis=1)
    tri_class = (1 + (s[:, 1] != s[:, 0]) + (s[:, 2] != s[:, 1])).astype(int)
    neighbors = _triangle_neighbors(triangles)
    tree = shapely.STRtree(tri_geoms)
    return Decomposition((xmin, ymin, xmax, ymax), obstacles, hulls, hull_ids, groups, obstacle_hull, free, pockets,
                         vertices, triangles, vertex_obstacle, tri_obs, tri_class, neighbors, tree, tri_geoms)


def _mouths(pocket: shapely.Geometry, hull: shapely.Geometry, box: shapely.Polygon) -> int:
    """Number of separate openings of a pocket onto the free space outside its hull (openings onto
    the box edge lead nowhere and do not count)."""
    mouth = shapely.intersection(pocket.boundary, hull.boundary)
    mouth = shapely.difference(mouth, box.exterior.buffer(1e-9 * max(box.bounds[2] - box.bounds[0], 1.0)))
    pieces = [g for g in shapely.get_parts(shapely.line_merge(shapely.union_all(
        [g for g in shapely.get_parts(mouth) if g.length > 0]))) if g.length > 0] if mouth.length > 0 else []
    return len(pieces)


def _vertex_obstacles(vertices: np.ndarray, obstacles, hulls, hull_ids: np.ndarray, bounds) -> np.ndarray:
    """Obstacle id of every triangulation vertex: the (scenario) obstacle it lies on; a point made
    by the union of merged hulls gets the merged id; anything else is the boundary."""
    out = np.full(len(vertices), BOUNDARY, dtype=int)
    if not len(vertices) or not hulls:
        return out
    scale = max(bounds[2] - bounds[0], bounds[3] - bounds[1])
    tol = 1e-9 * scale  # vertices made by clipping/union are within rounding of the hull boundary
    pts = shapely.points(vertices)
    qi, hi = shapely.STRtree(hulls).query(pts, predicate="dwithin", distance=tol)
    out[qi] = hull_ids[hi]
    qi, oi = shapely.STRtree(obstacles).query(pts, predicate="dwithin", distance=tol)
    order = np.lexsort((-oi, qi))  # on two touching obstacles: the lower index wins (written last)
    out[qi[order]] = oi[order]
    return out


def _triangle_neighbors(triangles: np.ndarray) -> np.ndarray:
    """(T, 3): the triangle sharing the edge opposite vertex i, or -1 (a hull or box edge)."""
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
