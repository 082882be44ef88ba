"""Exact distances between capsule axes (segments) of planar chains: numpy batches
(:func:`segment_distances`, the shapely and fcl backends' own), the compiled kernel's
(:func:`link_distances`, for planners) and plain floats (:func:`segments_within`, the shapely
backend's single-state check)."""

from __future__ import annotations

import numpy as np


def segment_distances(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> np.ndarray:
    """Distance between segments a0a1 and b0b1, element-wise over broadcast batches of 2-D points.

    Exact (Ericson, Real-Time Collision Detection 5.1.9): crossing segments give 0, degenerate
    segments are handled as points.
    """
    d1 = a1 - a0
    d2 = b1 - b0
    r = a0 - b0
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    f = np.einsum("...i,...i", d2, r)
    c = np.einsum("...i,...i", d1, r)
    b = np.einsum("...i,...i", d1, d2)
    eps = 1e-18
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > eps, np.clip((b * f - c * e) / np.where(denom > eps, denom, 1), 0, 1), 0.0)
        s = np.where(a <= eps, 0.0, s)
        # b is a point: the closest point of a to it (the clamping below never fires for t = 0)
        s = np.where((e <= eps) & (a > eps), np.clip(-c / np.where(a > eps, a, 1), 0, 1), s)
        t = np.where(e > eps, (b * s + f) / np.where(e > eps, e, 1), 0.0)
        # t outside [0, 1]: clamp it and recompute s for the clamped t
        t_c = np.clip(t, 0, 1)
        s_re = np.where(a > eps, np.clip((t_c * b - c) / np.where(a > eps, a, 1), 0, 1), 0.0)
        s = np.where((t < 0) | (t > 1), s_re, s)
        t = t_c
    p = a0 + s[..., None] * d1
    q = b0 + t[..., None] * d2
    return np.linalg.norm(p - q, axis=-1)


def link_distances(P: np.ndarray, ii: np.ndarray, jj: np.ndarray) -> np.ndarray:
    """Distance between the axes of links ``ii[p]`` and ``jj[p]`` of each chain of key points
    ``P`` ``(T, n+1, 2)`` -> ``(T, len(ii))``, computed by the compiled kernel.

    The same distances as ``segment_distances(P[:, ii], P[:, ii + 1], P[:, jj], P[:, jj + 1])``
    (to rounding) at a fraction of the cost, for planners; the shapely and fcl backends keep the
    numpy version so that they stay independent of the kernel.

    Examples
    --------
    >>> import numpy as np
    >>> P = np.array([[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]])  # three links, a U
    >>> link_distances(P, np.array([0]), np.array([2])).round(6).tolist()
    [[1.0]]
    """
    from . import kernel

    P = np.ascontiguousarray(P, dtype=float)
    ii = np.ascontiguousarray(ii, dtype=np.int64)
    jj = np.ascontiguousarray(jj, dtype=np.int64)
    out = np.empty((P.shape[0], len(ii)))
    kernel.link_distances(P, ii, jj, out)
    return out


def point_segment_d2(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Squared distance from point p to segment ab (ab of non-zero length)."""
    ux, uy = bx - ax, by - ay
    t = ((px - ax) * ux + (py - ay) * uy) / (ux * ux + uy * uy)
    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
    ex, ey = ax + t * ux - px, ay + t * uy - py
    return ex * ex + ey * ey


def segments_within(ax, ay, bx, by, cx, cy, dx, dy, d2: float) -> bool:
    """Whether segments ab and cd come within distance sqrt(d2) (exact, plain floats).

    Two segments that do not cross are closest at an end point of one of them, so the distance
    is 0 for a proper crossing and otherwise the least of four point-segment distances.
    """
    o1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    o2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    o3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    o4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    if ((o1 > 0 > o2) or (o1 < 0 < o2)) and ((o3 > 0 > o4) or (o3 < 0 < o4)):
        return True
    return (point_segment_d2(ax, ay, cx, cy, dx, dy) <= d2 or point_segment_d2(bx, by, cx, cy, dx, dy) <= d2
            or point_segment_d2(cx, cy, ax, ay, bx, by) <= d2 or point_segment_d2(dx, dy, ax, ay, bx, by) <= d2)
