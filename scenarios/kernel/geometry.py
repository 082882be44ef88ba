"""Exact segment geometry of the kernel: projections, point-segment and segment-segment distances,
closest points (compiled, inlined where the validity test calls them)."""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def _project(px, py, ax, ay, bx, by):
    """The point of segment ab nearest to p."""
    ux, uy = bx - ax, by - ay
    L2 = ux * ux + uy * uy
    t = 0.0
    if L2 > 0.0:
        t = ((px - ax) * ux + (py - ay) * uy) / L2
        t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
    return ax + t * ux, ay + t * uy


@nb.njit(cache=True, inline="always")
def _point_segment_d2(px, py, ax, ay, bx, by):
    qx, qy = _project(px, py, ax, ay, bx, by)
    return (qx - px) * (qx - px) + (qy - py) * (qy - py)


@nb.njit(cache=True, inline="always")
def _crossing(ax, ay, bx, by, cx, cy, dx, dy):
    """Whether segments ab and cd cross properly, and where along ab (t in (0, 1); else -1)."""
    o1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    o2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    o3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    o4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    if ((o1 > 0.0 > o2) or (o1 < 0.0 < o2)) and ((o3 > 0.0 > o4) or (o3 < 0.0 < o4)):
        return True, o3 / (o3 - o4)
    return False, -1.0


@nb.njit(cache=True)
def segment_distance2(ax, ay, bx, by, cx, cy, dx, dy):
    """Squared distance between segments ab and cd (exact: 0 for a proper crossing, else the
    least of the four end-point-to-segment distances)."""
    if _crossing(ax, ay, bx, by, cx, cy, dx, dy)[0]:
        return 0.0
    d = _point_segment_d2(ax, ay, cx, cy, dx, dy)
    d = min(d, _point_segment_d2(bx, by, cx, cy, dx, dy))
    d = min(d, _point_segment_d2(cx, cy, ax, ay, bx, by))
    return min(d, _point_segment_d2(dx, dy, ax, ay, bx, by))


@nb.njit(cache=True)
def _closest_points(ax, ay, bx, by, cx, cy, dx, dy):
    """A nearest pair of points of segments ab and cd: (on ab, on cd)."""
    crosses, t = _crossing(ax, ay, bx, by, cx, cy, dx, dy)
    if crosses:
        x, y = ax + t * (bx - ax), ay + t * (by - ay)
        return x, y, x, y
    best = np.inf
    px = py = qx = qy = 0.0
    for k in range(4):
        if k < 2:  # an end of ab against cd
            ux, uy = (ax, ay) if k == 0 else (bx, by)
            vx, vy = _project(ux, uy, cx, cy, dx, dy)
        else:  # an end of cd against ab
            vx, vy = (cx, cy) if k == 2 else (dx, dy)
            ux, uy = _project(vx, vy, ax, ay, bx, by)
        d2 = (ux - vx) * (ux - vx) + (uy - vy) * (uy - vy)
        if d2 < best:
            best, px, py, qx, qy = d2, ux, uy, vx, vy
    return px, py, qx, qy
