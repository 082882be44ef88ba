"""The kernel's services for planners: discs and link capsules kept clear of obstacles, the nearest
obstacle points of segments, disc contacts and the distances between a chain's own links."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .geometry import _closest_points, _project, segment_distance2
from .layout import N_POLYS, O_EDGES, O_POLY_BOX, O_POLY_EDGE_START, XMAX, XMIN, YMAX, YMIN, R
from .validity import _box_occupied, _inside_any_polygon, _link_edges_min_d2, _nearest_edge


@nb.njit(cache=True)
def segment_clear(ax, ay, bx, by, clear, F, I):
    """Whether segment ab (a point when a == b) keeps more than ``clear`` from the walls and from
    every obstacle (outside it, with no edge within ``clear``): a capsule or disc of radius
    ``clear`` around it is free.  NaN coordinates are not clear.  Not counted as a state check."""
    x0, y0, x1, y1 = F[XMIN] + clear, F[YMIN] + clear, F[XMAX] - clear, F[YMAX] - clear
    if not (x0 < ax < x1 and y0 < ay < y1 and x0 < bx < x1 and y0 < by < y1):  # the box is convex
        return False
    if I[N_POLYS] == 0 or not _box_occupied(min(ax, bx) - clear, min(ay, by) - clear, max(ax, bx) + clear,
                                            max(ay, by) + clear, F, I):
        return True
    c2 = clear * clear
    if _link_edges_min_d2(ax, ay, bx, by, clear, F, I, c2) <= c2:
        return False
    return not _inside_any_polygon(ax, ay, F, I)


@nb.njit(cache=True)
def segments_clear(A, B, clear, F, I, out):
    """:func:`segment_clear` of every segment ``A[m] -> B[m]`` into ``out[m]``."""
    for m in range(A.shape[0]):
        out[m] = segment_clear(A[m, 0], A[m, 1], B[m, 0], B[m, 1], clear, F, I)


@nb.njit(cache=True)
def nearest_obstacle_points(A, B, cutoff, F, I, out):
    """For each segment ``A[m] -> B[m]`` (a point when they are equal), the nearest point of an
    obstacle edge or of a side of the bounds, when it is within ``cutoff``:
    ``out[m] = (distance, x, y on the segment, x, y on the obstacle)``; distance inf (and NaN
    points) when nothing is that close.  ``cutoff`` may be inf."""
    x0, y0, x1, y1 = F[XMIN], F[YMIN], F[XMAX], F[YMAX]
    grow = min(cutoff, math.hypot(x1 - x0, y1 - y0))  # a finite box for the grid
    c2 = cutoff * cutoff
    oe = int(F[O_EDGES])
    for m in range(A.shape[0]):
        ax, ay, bx, by = A[m, 0], A[m, 1], B[m, 0], B[m, 1]
        best, edge = _nearest_edge(ax, ay, bx, by, grow, F, I, -1.0)
        cx = cy = dx = dy = 0.0
        if edge >= 0 and best <= c2:
            o = oe + 4 * edge
            cx, cy, dx, dy = F[o], F[o + 1], F[o + 2], F[o + 3]
        else:
            best = np.inf
        for w in range(4):  # the sides of the bounds, counter-clockwise from (x0, y0)
            wx0, wy0 = (x0 if w in (0, 3) else x1), (y0 if w in (0, 1) else y1)
            wx1, wy1 = (x1 if w in (0, 1) else x0), (y0 if w in (0, 3) else y1)
            d2 = segment_distance2(ax, ay, bx, by, wx0, wy0, wx1, wy1)
            if d2 < best and d2 <= c2:
                best, cx, cy, dx, dy = d2, wx0, wy0, wx1, wy1
        if best == np.inf:
            out[m, 0] = np.inf
            out[m, 1:] = np.nan
            continue
        px, py, qx, qy = _closest_points(ax, ay, bx, by, cx, cy, dx, dy)
        out[m, 0] = math.sqrt(best)
        out[m, 1], out[m, 2], out[m, 3], out[m, 4] = px, py, qx, qy


@nb.njit(cache=True)
def disc_contact(px, py, F, I):
    """The deepest contact of a disc of radius r at p with the walls and the obstacles, as
    :meth:`scenarios.World.keypoint_penetration` defines it: ``(depth, dx, dy)``, depth 0 when
    free, and the unit direction that pushes the disc out (0, 0 when none applies).

    Walls: depth ``r - distance to the wall``, inwards.  An obstacle within r of p (or around
    it) at boundary distance d: ``r - d`` away from its nearest point from outside, ``r + d``
    towards it from inside, and r along the outward normal of that edge on the boundary.  The
    deepest wins; on a tie, the first contact that has a direction."""
    r = F[R]
    walls = (r - (px - F[XMIN]), r - (py - F[YMIN]), r - (F[XMAX] - px), r - (F[YMAX] - py))
    w = 0
    for k in range(1, 4):
        if walls[k] > walls[w]:
            w = k
    depth, dx, dy = max(walls[w], 0.0), 0.0, 0.0
    if walls[w] >= 0.0:
        dx, dy = ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[w]
    pes, oe, ob = I[O_POLY_EDGE_START], int(F[O_EDGES]), int(F[O_POLY_BOX])
    for m in range(I[N_POLYS]):
        b = ob + 4 * m
        if px < F[b] - r or px > F[b + 2] + r or py < F[b + 1] - r or py > F[b + 3] + r:
            continue
        best, nx_, ny_, ex, ey, area2 = np.inf, 0.0, 0.0, 0.0, 0.0, 0.0
        inside = False
        for e in range(I[pes + m], I[pes + m + 1]):
            o = oe + 4 * e
            x0, y0, x1, y1 = F[o], F[o + 1], F[o + 2], F[o + 3]
            area2 += x0 * y1 - x1 * y0
            if (y0 > py) != (y1 > py) and px < x0 + (py - y0) * (x1 - x0) / (y1 - y0):
                inside = not inside
            qx, qy = _project(px, py, x0, y0, x1, y1)
            d2 = (qx - px) * (qx - px) + (qy - py) * (qy - py)
            if d2 < best:
                best, nx_, ny_, ex, ey = d2, qx, qy, x1 - x0, y1 - y0
        d = math.sqrt(best)
        if not inside and d > r:  # farther than r: no contact (dwithin r fails)
            continue
        if d <= 1e-15:  # on the boundary: out along the edge's outward normal
            L = math.hypot(ex, ey)
            s = 1.0 if area2 > 0.0 else -1.0  # counter-clockwise ring: the normal is (ey, -ex)
            dd, vx, vy = r, s * ey / L, -s * ex / L
        elif inside:
            dd, vx, vy = r + d, (nx_ - px) / d, (ny_ - py) / d
        else:
            dd, vx, vy = max(r - d, 0.0), (px - nx_) / d, (py - ny_) / d
        if dd > depth or (dd == depth and dx == 0.0 and dy == 0.0):
            depth, dx, dy = dd, vx, vy
    return depth, dx, dy


@nb.njit(cache=True)
def obstacle_nearest(px, py, cutoff, F, I):
    """Distance from p to the obstacles (0 inside one) and the nearest obstacle point, when
    within ``cutoff`` (finite): ``(d, x, y)``; ``(inf, nan, nan)`` when none is that close.
    The walls do not count (:func:`nearest_obstacle_points` has them)."""
    if I[N_POLYS] == 0:
        return np.inf, np.nan, np.nan
    if _inside_any_polygon(px, py, F, I):
        return 0.0, px, py
    best, edge = _nearest_edge(px, py, px, py, cutoff, F, I, -1.0)
    if edge < 0 or best > cutoff * cutoff:
        return np.inf, np.nan, np.nan
    o = int(F[O_EDGES]) + 4 * edge
    qx, qy = _project(px, py, F[o], F[o + 1], F[o + 2], F[o + 3])
    return math.sqrt(best), qx, qy


@nb.njit(cache=True)
def link_distances(P, ii, jj, out):
    """out[t, p]: the distance between the axes of links ii[p] and jj[p] of the chain whose key
    points are P[t] (T, K, 2) -- the exact segment distance of the validity test, batched."""
    for t in range(P.shape[0]):
        for p in range(ii.shape[0]):
            i, j = ii[p], jj[p]
            out[t, p] = math.sqrt(segment_distance2(P[t, i, 0], P[t, i, 1], P[t, i + 1, 0], P[t, i + 1, 1],
                                                    P[t, j, 0], P[t, j, 1], P[t, j + 1, 0], P[t, j + 1, 1]))
