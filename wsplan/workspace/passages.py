"""Narrow passages on a disc path, and the straight way through them (a departure: not in the paper).

Algorithm 1 drags the followers along the leader's path.  A shortest disc path takes a narrow
passage -- a door between a wall's end and the box edge, a gap between two polygons -- on the
diagonal that cuts its corners, and turns right at its mouth; the followers' links then cut the
passage's corners.  A chain gets through such a passage by lying along its *axis* while it is in
it (as the rooms generator's certificate does).  :func:`narrow_passages` finds the passages a path
takes (the narrowest chord through a point of the path is shorter than a limit) with their axis,
and :func:`straight_through` gives the ends of the straight leg through each, so that the leader's
path can be asked for via them: any turn of the trail is then made a link length or more away from
the passage, where there is room.

The planner uses these only in a retry of its trails, where the trails and the FindNextState
attempts have found no path or the FindNextState second opinion has found none
(``TrailOptions.axis_width``): on every plan, the straight legs cost time everywhere and
shorten paths in some families, lengthen them in others.

>>> import numpy as np, shapely
>>> wall = shapely.box(4.0, 0.0, 4.2, 3.6)   # a wall from the floor, 0.4 short of the ceiling
>>> walls = build_walls((0.0, 0.0, 8.0, 4.0), wall)
>>> path = np.array([[1.0, 1.0], [4.1, 3.8], [7.0, 1.0]])   # the diagonal over the wall's end
>>> (p,) = narrow_passages(walls, path, width_limit=0.6, step=0.1)
>>> bool(4.0 <= p.centre[0] <= 4.2), round(float(p.centre[1]), 2), round(p.width, 2)
(True, 3.8, 0.4)
>>> (np.round(p.axis, 2) + 0.0).tolist()   # across the wall's end, left to right
[1.0, 0.0]
>>> A, B = straight_through(walls, p, radius=0.15, lead=1.0)
>>> np.round(B - A, 2).tolist(), round(float(A[1]), 2)
([2.0, 0.0], 3.8)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from wsplan.core.polyline import arclength, point_at
from wsplan.workspace.decomposition import ring_edges


@dataclass
class Passage:
    """A narrow passage a path takes."""

    centre: np.ndarray  # (2,) the middle of its narrowest chord
    axis: np.ndarray  # (2,) unit, perpendicular to that chord, in the path's direction of travel
    width: float  # the chord's length


@dataclass
class Walls:
    """The obstacles and the outside of the box as one geometry, with its boundary's edges for
    casting rays."""

    geometry: shapely.Geometry  # prepared: for distances
    edges: np.ndarray  # (k, 2, 2) the segments of every ring of ``geometry``
    tree: shapely.STRtree  # over ``edges``, as line strings


def build_walls(bounds: tuple[float, float, float, float], solid=None) -> Walls:
    """The obstacles (a shapely geometry or None) and the outside of the box ``bounds`` as
    :class:`Walls`, so that rays and distances see the box edges like any obstacle."""
    xmin, ymin, xmax, ymax = bounds
    m = 1.0 + max(xmax - xmin, ymax - ymin)
    frame = shapely.Polygon([(xmin - m, ymin - m), (xmax + m, ymin - m), (xmax + m, ymax + m), (xmin - m, ymax + m)],
                            [[(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)]])
    geometry = frame if solid is None else shapely.union(frame, solid)
    shapely.prepare(geometry)
    edges = np.stack(ring_edges(geometry), axis=1)
    return Walls(geometry, edges, shapely.STRtree(shapely.linestrings(edges)))


def ray_lengths(walls: Walls, origins: np.ndarray, directions: np.ndarray, reach: float) -> np.ndarray:
    """Distance from each of ``origins`` (n, 2) along its unit direction (n, 2) to the first edge
    of ``walls`` it meets, at most ``reach``.  The origins are free points (outside the walls)."""
    origins, directions = np.asarray(origins, dtype=float), np.asarray(directions, dtype=float)
    out = np.full(len(origins), float(reach))
    rays = shapely.linestrings(np.stack([origins, origins + reach * directions], axis=1))
    ri, ei = walls.tree.query(rays)  # pairs whose boxes meet
    if len(ri) == 0:
        return out
    o, u = origins[ri], directions[ri]
    p, e = walls.edges[ei, 0], walls.edges[ei, 1] - walls.edges[ei, 0]
    w = p - o
    den = u[:, 0] * e[:, 1] - u[:, 1] * e[:, 0]
    ok = np.abs(den) > 1e-15  # a ray along an edge meets the edges at its ends
    den = np.where(ok, den, 1.0)
    t = (w[:, 0] * e[:, 1] - w[:, 1] * e[:, 0]) / den
    s = (w[:, 0] * u[:, 1] - w[:, 1] * u[:, 0]) / den
    # a ray through a vertex meets both its edges, up to rounding: GEOS counts a touch as a hit
    hit = ok & (s >= -1e-9) & (s <= 1.0 + 1e-9) & (t >= 0.0) & (t < reach)
    np.minimum.at(out, ri[hit], t[hit])
    return out


def _chords(walls: Walls, c: np.ndarray, reach: float, n_dir: int = 36):
    """Directions (n_dir, 2) over a half turn and the free extent of the line through c along
    each, forwards and backwards."""
    th = np.linspace(0.0, np.pi, n_dir, endpoint=False)
    U = np.stack([np.cos(th), np.sin(th)], axis=1)
    t = ray_lengths(walls, np.repeat(c[None], 2 * n_dir, axis=0), np.vstack([U, -U]), reach)
    return U, t[:n_dir], t[n_dir:]


def narrow_passages(walls: Walls, path: np.ndarray, width_limit: float, step: float) -> list[Passage]:
    """The passages narrower than ``width_limit`` that ``path`` (m, 2) goes through, in order.

    Points every ``step`` along the path are narrow where the line from the nearest wall point
    through them meets another wall within ``width_limit`` (hugging one wall is not narrow); each
    run of narrow points is one passage, centred on the narrowest chord (over a half turn of
    directions) through its narrowest point, recentred twice.
    """
    c = arclength(path)
    if len(path) < 2 or c[-1] <= 0:
        return []
    pts = point_at(path, c, np.arange(0.0, c[-1], step))
    near = shapely.get_coordinates(shapely.shortest_line(shapely.points(pts), walls.geometry)).reshape(-1, 2, 2)[:, 1]
    d = np.linalg.norm(near - pts, axis=1)
    width = np.full(len(pts), np.inf)
    cand = np.flatnonzero((d < 0.5 * width_limit) & (d > 1e-12))
    if len(cand):
        away = (pts[cand] - near[cand]) / d[cand, None]
        width[cand] = d[cand] + ray_lengths(walls, pts[cand], away, width_limit)
    narrow = np.r_[False, width < width_limit, False]
    starts, ends = np.flatnonzero(np.diff(narrow.astype(int)) == 1), np.flatnonzero(np.diff(narrow.astype(int)) == -1)
    out = []
    for i, j in zip(starts, ends):  # points i .. j-1
        m = i + int(np.argmin(width[i:j]))
        centre = pts[m]
        for _ in range(2):  # onto the middle of the narrowest chord
            U, ahead, back = _chords(walls, centre, 2 * width_limit)
            a = int(np.argmin(ahead + back))
            centre = centre + 0.5 * (ahead[a] - back[a]) * U[a]
        U, ahead, back = _chords(walls, centre, 2 * width_limit)
        a = int(np.argmin(ahead + back))
        if ahead[a] + back[a] >= width_limit:  # a corner, not a passage
            continue
        axis = np.array([-U[a][1], U[a][0]])
        travel = pts[min(m + 1, len(pts) - 1)] - pts[max(m - 1, 0)]
        out.append(Passage(centre, axis if axis @ travel >= 0 else -axis, float(ahead[a] + back[a])))
    return out


def straight_through(walls: Walls, passage: Passage, radius: float, lead: float) -> tuple[np.ndarray, np.ndarray]:
    """The ends (A, B) of the straight leg along ``passage``'s axis: ``lead`` before and after
    its centre, or as far as a disc of ``radius`` (at most half the passage's width) stays free."""
    rad = min(radius, 0.5 * passage.width * (1 - 1e-3))

    def reach(u: np.ndarray) -> float:
        def free(t: float) -> bool:
            g = shapely.LineString([passage.centre, passage.centre + t * u]) if t > 0 else shapely.Point(passage.centre)
            return bool(shapely.distance(g, walls.geometry) >= rad)

        if free(lead):
            return lead
        lo, hi = 0.0, lead
        for _ in range(10):  # to lead / 1024
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if free(mid) else (lo, mid)
        return lo

    return passage.centre - reach(-passage.axis) * passage.axis, passage.centre + reach(passage.axis) * passage.axis
