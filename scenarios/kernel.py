"""The compiled collision kernel of the planar-chain world (numba, ``@njit(cache=True)``).

One world is packed into two flat arrays, ``F`` (float64) and ``I`` (int64), so that a call
from Python passes three arrays and nothing else: numba's dispatcher costs ~0.1 us per
argument, more than the check itself on an open world.  :func:`pack` builds them;
:class:`scenarios.World` (backend ``"kernel"``, the default) holds them and calls
:func:`valid_one`, :func:`valid_batch`, :func:`check_motion` and :func:`clearance_batch`;
:func:`link_distances` serves planners that measure gaps between a chain's own links, and
:func:`nearest_obstacle_points` those that measure (and push along) the way to the nearest obstacle,
:func:`disc_contact` and :func:`obstacle_nearest` those that push key-point discs out of contact,
:func:`segment_clear` those that place discs and link capsules with a clearance of their own,
:func:`step_toward` those that grow trees of states, and :func:`check_paths` and
:func:`motion_sweeps` those that check and measure whole waypoint paths by the judge's rule.

The predicate is exactly the one of DESIGN.md and of the shapely backend:

* joint limits (``lo - 1e-9 <= a <= hi + 1e-9``; NaN fails);
* every key point strictly inside the bounds shrunk by r (a capsule is the hull of its end
  discs; NaN and infinite coordinates fail);
* no two non-adjacent links within 2r (exact segment distance);
* no link axis within r of an obstacle: within r of one of its edges, or -- when no edge is
  near -- key point 0 inside a polygon (a connected chain that meets no edge is inside an
  obstacle entirely or not at all).

Broad phase: a uniform grid over the bounds; each cell lists the edges whose box meets it and
the polygons whose box meets it (CSR arrays), and a summed-area table of the cells some polygon
box meets clears a box in four look-ups.  A chain whose box grown by r meets no such cell
touches no obstacle; otherwise each link whose grown box meets one looks at the edges of the
cells it covers (grown by r + cap for capped clearances).

Inlining: the small helpers of the validity test are ``inline="always"`` (numba does not inline
across its functions by itself; this halves the cost of a valid state on an open world with no
compile-time cost).  ``_valid`` and the edge query are not: inlined at their seven call sites they
would make a cold compile three to six times longer.

Every state checked adds one to ``I[COUNT]``, which :attr:`World.checks` reads, so counting
costs nothing on the Python side.

Compilation happens at import, from numba's on-disk cache when it is there and fresh (numba
recompiles a stale entry by itself; a corrupt one is deleted and recompiled);
:func:`compile_seconds` is the one-off cost the benchmark records in ``environment.json``.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

_T0 = time.perf_counter()

import numba as nb  # noqa: E402 -- after _T0, so that compile_seconds() counts numba's import

# --- I header (int64)
N_LINKS, N_PAIRS, N_EDGES, N_POLYS, NX, NY, COUNT = 0, 1, 2, 3, 4, 5, 6
O_PAIRS, O_CELL_EDGE_START, O_CELL_EDGES, O_CELL_POLY_START, O_CELL_POLYS, O_POLY_EDGE_START, O_WRAPS = (
    7, 8, 9, 10, 11, 12, 13)
HAS_LIMITS, O_SAT, O_STAMP, QUERY = 14, 15, 16, 17
I_HEADER = 18
# --- F header (float64)
R, DELTA, XMIN, YMIN, XMAX, YMAX, GX0, GY0, INV_C = 0, 1, 2, 3, 4, 5, 6, 7, 8
O_LENGTHS, O_LO, O_HI, O_EDGES, O_POLY_BOX, O_SCRATCH = 9, 10, 11, 12, 13, 14
F_HEADER = 16

# The limits tolerance of PlanarChain.within_limits and of the shapely backend.
LIMIT_TOL = 1e-9


def pack(lengths: np.ndarray, radius: float, delta: float, bounds: np.ndarray, polygons: list[np.ndarray],
         pairs: np.ndarray, wraps: np.ndarray, limits: np.ndarray | None,
         max_cells: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """Pack one world into the kernel's ``(F, I)`` arrays.

    Parameters
    ----------
    lengths : (n,) link lengths.
    radius, delta : capsule radius and the motion resolution (no key point moves more than delta
        between two checked states).
    bounds : (4,) ``xmin, ymin, xmax, ymax``.
    polygons : obstacle rings, each ``(k, 2)`` without the closing vertex.
    pairs : (P, 2) non-adjacent link pairs to test for self-collision (empty: none).
    wraps : (n,) which angles wrap (interpolated the short way round).
    limits : (n-1, 2) joint limits of a2..an, or None.
    max_cells : the broad-phase grid has at most this many cells.
    """
    n = len(lengths)
    xmin, ymin, xmax, ymax = (float(v) for v in bounds)
    rings = [np.asarray(p, dtype=float).reshape(-1, 2) for p in polygons]
    if any(len(r) == 0 for r in rings):
        raise ValueError("an obstacle ring has no vertices")
    # every ring's edges at once: vertex v to the next one of its ring (the last back to the first)
    sizes = np.array([len(r) for r in rings], dtype=np.int64)
    ends = np.cumsum(sizes)
    V = np.concatenate(rings) if rings else np.zeros((0, 2))
    nxt = np.arange(1, len(V) + 1)
    nxt[ends - 1] = ends - sizes
    keep = np.hypot(*(V[nxt] - V).T) > 0.0  # zero-length edges carry no geometry
    E = np.hstack([V, V[nxt]])[keep]
    kept = np.bincount(np.repeat(np.arange(len(rings)), sizes)[keep], minlength=len(rings))
    poly_edge_start = np.r_[0, np.cumsum(kept)]
    poly_box = (np.hstack([np.minimum.reduceat(V, ends - sizes), np.maximum.reduceat(V, ends - sizes)]) if rings
                else np.zeros((0, 4)))
    # Cells of at least 2r: a cell smaller than a capsule only adds look-ups.
    w, h = xmax - xmin, ymax - ymin
    c = max(math.sqrt(w * h / max_cells), 2.0 * radius, 1e-9)
    nx, ny = max(1, math.ceil(w / c)), max(1, math.ceil(h / c))
    edge_box = np.c_[np.minimum(E[:, 0], E[:, 2]), np.minimum(E[:, 1], E[:, 3]),
                     np.maximum(E[:, 0], E[:, 2]), np.maximum(E[:, 1], E[:, 3])]
    cell_edge_start, cell_edges = _cells_of_boxes(edge_box, xmin, ymin, 1.0 / c, nx, ny)
    cell_poly_start, cell_polys = _cells_of_boxes(poly_box, xmin, ymin, 1.0 / c, nx, ny)
    lo = np.full(n, -np.inf)
    hi = np.full(n, np.inf)
    if limits is not None and n > 1:
        lo[1:] = np.asarray(limits, dtype=float)[:, 0] - LIMIT_TOL
        hi[1:] = np.asarray(limits, dtype=float)[:, 1] + LIMIT_TOL

    # the last part is scratch space for the key points (xs, ys), so that no call allocates
    fparts = [np.asarray(lengths, dtype=float), lo, hi, E.ravel(), poly_box.ravel(), np.zeros(2 * (n + 1))]
    F = np.zeros(F_HEADER + sum(len(p) for p in fparts))
    F[[R, DELTA, XMIN, YMIN, XMAX, YMAX, GX0, GY0, INV_C]] = [radius, delta, xmin, ymin, xmax, ymax, xmin, ymin,
                                                              1.0 / c]
    off = F_HEADER
    for slot, part in zip((O_LENGTHS, O_LO, O_HI, O_EDGES, O_POLY_BOX, O_SCRATCH), fparts):
        F[slot] = off
        F[off : off + len(part)] = part
        off += len(part)

    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    occupied = (np.diff(cell_poly_start) > 0).reshape(ny, nx).astype(np.int64)
    sat = np.zeros((ny + 1, nx + 1), dtype=np.int64)
    sat[1:, 1:] = occupied.cumsum(0).cumsum(1)
    iparts = [pairs.ravel(), cell_edge_start, cell_edges, cell_poly_start, cell_polys,
              np.asarray(poly_edge_start, dtype=np.int64), np.asarray(wraps, dtype=np.int64), sat.ravel(),
              np.full(len(E), -1, dtype=np.int64)]  # per edge: the last query that tested it
    I = np.zeros(I_HEADER + sum(len(p) for p in iparts), dtype=np.int64)
    I[[N_LINKS, N_PAIRS, N_EDGES, N_POLYS, NX, NY, COUNT, HAS_LIMITS]] = [n, len(pairs), len(E), len(rings), nx, ny, 0,
                                                                          int(limits is not None and n > 1)]
    off = I_HEADER
    for slot, part in zip((O_PAIRS, O_CELL_EDGE_START, O_CELL_EDGES, O_CELL_POLY_START, O_CELL_POLYS,
                           O_POLY_EDGE_START, O_WRAPS, O_SAT, O_STAMP), iparts):
        I[slot] = off
        I[off : off + len(part)] = part
        off += len(part)
    return F, I


def _cells_of_boxes(boxes: np.ndarray, x0: float, y0: float, inv_c: float, nx: int,
                    ny: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR lists of the boxes (index) meeting each grid cell (row-major, clamped to the grid)."""
    if len(boxes) == 0:
        return np.zeros(nx * ny + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    i0 = np.clip(np.floor((boxes[:, 0] - x0) * inv_c).astype(np.int64), 0, nx - 1)
    i1 = np.clip(np.floor((boxes[:, 2] - x0) * inv_c).astype(np.int64), 0, nx - 1)
    j0 = np.clip(np.floor((boxes[:, 1] - y0) * inv_c).astype(np.int64), 0, ny - 1)
    j1 = np.clip(np.floor((boxes[:, 3] - y0) * inv_c).astype(np.int64), 0, ny - 1)
    return _fill_cells(i0, i1, j0, j1, nx, ny)


@nb.njit(cache=True)
def _fill_cells(i0, i1, j0, j1, nx, ny):
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for b in range(len(i0)):
        for j in range(j0[b], j1[b] + 1):
            for i in range(i0[b], i1[b] + 1):
                start[j * nx + i + 1] += 1
    for k in range(nx * ny):
        start[k + 1] += start[k]
    fill = start[:-1].copy()
    items = np.empty(start[-1], dtype=np.int64)
    for b in range(len(i0)):
        for j in range(j0[b], j1[b] + 1):
            for i in range(i0[b], i1[b] + 1):
                items[fill[j * nx + i]] = b
                fill[j * nx + i] += 1
    return start, items


# ---------------------------------------------------------------------------- geometry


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


@nb.njit(cache=True, inline="always")
def _keypoints(q, F, I, xs, ys):
    """Forward kinematics into xs, ys (n+1); False when a coordinate is not finite."""
    n = I[N_LINKS]
    lo = int(F[O_LENGTHS])
    x, y, th = q[0], q[1], 0.0
    xs[0], ys[0] = x, y
    for k in range(n):
        th += q[2 + k]
        x += F[lo + k] * math.cos(th)
        y += F[lo + k] * math.sin(th)
        xs[k + 1], ys[k + 1] = x, y
    return math.isfinite(x) and math.isfinite(y) and math.isfinite(q[0]) and math.isfinite(q[1])


@nb.njit(cache=True, inline="always")
def _limits_ok(q, F, I):
    if I[HAS_LIMITS] == 0:
        return True
    n = I[N_LINKS]
    olo, ohi = int(F[O_LO]), int(F[O_HI])
    for k in range(1, n):
        a = q[2 + k]
        if not (F[olo + k] <= a <= F[ohi + k]):  # NaN fails
            return False
    return True


@nb.njit(cache=True, inline="always")
def _walls_ok(xs, ys, n, F):
    r = F[R]
    x0, y0, x1, y1 = F[XMIN] + r, F[YMIN] + r, F[XMAX] - r, F[YMAX] - r
    for k in range(n + 1):
        if not (x0 < xs[k] < x1 and y0 < ys[k] < y1):  # NaN fails
            return False
    return True


@nb.njit(cache=True, inline="always")
def _self_ok(xs, ys, F, I):
    P = I[N_PAIRS]
    if P == 0:
        return True
    d2 = 4.0 * F[R] * F[R]
    g = 2.0 * F[R]
    op = I[O_PAIRS]
    for p in range(P):
        i, j = I[op + 2 * p], I[op + 2 * p + 1]
        # boxes farther apart than 2r cannot touch
        if (min(xs[i], xs[i + 1]) - max(xs[j], xs[j + 1]) > g or min(xs[j], xs[j + 1]) - max(xs[i], xs[i + 1]) > g
                or min(ys[i], ys[i + 1]) - max(ys[j], ys[j + 1]) > g
                or min(ys[j], ys[j + 1]) - max(ys[i], ys[i + 1]) > g):
            continue
        if segment_distance2(xs[i], ys[i], xs[i + 1], ys[i + 1], xs[j], ys[j], xs[j + 1], ys[j + 1]) <= d2:
            return False
    return True


@nb.njit(cache=True, inline="always")
def _cell_range(a0, a1, g0, inv_c, m):
    i0 = int(math.floor((a0 - g0) * inv_c))
    i1 = int(math.floor((a1 - g0) * inv_c))
    return max(0, min(m - 1, i0)), max(0, min(m - 1, i1))


@nb.njit(cache=True, inline="always")
def _box_occupied(x0, y0, x1, y1, F, I):
    """Whether the box meets a grid cell that some obstacle's box meets (summed-area table)."""
    nx, ny = I[NX], I[NY]
    i0, i1 = _cell_range(x0, x1, F[GX0], F[INV_C], nx)
    j0, j1 = _cell_range(y0, y1, F[GY0], F[INV_C], ny)
    o, w = I[O_SAT], nx + 1
    return I[o + (j1 + 1) * w + i1 + 1] - I[o + j0 * w + i1 + 1] - I[o + (j1 + 1) * w + i0] + I[o + j0 * w + i0] > 0


@nb.njit(cache=True, inline="always")
def _link_edges_min_d2(ax, ay, bx, by, grow, F, I, stop_d2):
    """Least squared distance from segment ab to the obstacle edges, exact when at most ``grow**2``
    (:func:`_nearest_edge`)."""
    return _nearest_edge(ax, ay, bx, by, grow, F, I, stop_d2)[0]


@nb.njit(cache=True)
def _nearest_edge(ax, ay, bx, by, grow, F, I, stop_d2):
    """Least squared distance from segment ab to the edges listed in the cells its box grown by
    ``grow`` covers, when it is at most ``grow**2`` (else a value above it, inf when no edge
    comes that close), and that edge (-1: none); returns early once below ``stop_d2``.

    An edge listed in several of those cells is tested once (a stamp per edge), only when its
    box meets the grown box, and only when it could come closer than both ``grow`` and the best
    so far: an edge whose two ends lie on one side of ab's line, both farther from it than that,
    is skipped on two cross products."""
    best, best_edge = np.inf, -1
    if I[N_EDGES] == 0:
        return best, best_edge
    nx, ny = I[NX], I[NY]
    ux, uy = bx - ax, by - ay
    L2, g2 = ux * ux + uy * uy, grow * grow
    x0, x1, y0, y1 = min(ax, bx) - grow, max(ax, bx) + grow, min(ay, by) - grow, max(ay, by) + grow
    i0, i1 = _cell_range(x0, x1, F[GX0], F[INV_C], nx)
    j0, j1 = _cell_range(y0, y1, F[GY0], F[INV_C], ny)
    cs, ce, oe, st = I[O_CELL_EDGE_START], I[O_CELL_EDGES], int(F[O_EDGES]), I[O_STAMP]
    I[QUERY] += 1
    query = I[QUERY]
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            cell = j * nx + i
            for k in range(I[cs + cell], I[cs + cell + 1]):
                edge = I[ce + k]
                if I[st + edge] == query:
                    continue
                I[st + edge] = query
                e = oe + 4 * edge
                ex0, ey0, ex1, ey1 = F[e], F[e + 1], F[e + 2], F[e + 3]
                if min(ex0, ex1) > x1 or max(ex0, ex1) < x0 or min(ey0, ey1) > y1 or max(ey0, ey1) < y0:
                    continue
                o1 = ux * (ey0 - ay) - uy * (ex0 - ax)  # |o| / |ab|: an end's distance to ab's line
                o2 = ux * (ey1 - ay) - uy * (ex1 - ax)
                # the slack keeps the prune from deciding at rounding level (segment_distance2 does)
                if o1 * o2 > 0.0 and min(o1 * o1, o2 * o2) > min(best, g2) * L2 * (1.0 + 1e-12):
                    continue
                d2 = segment_distance2(ax, ay, bx, by, ex0, ey0, ex1, ey1)
                if d2 < best:
                    best, best_edge = d2, edge
                    if best <= stop_d2:
                        return best, best_edge
    return best, best_edge


@nb.njit(cache=True)
def _inside_any_polygon(px, py, F, I):
    """Whether point p lies inside (or on) one of the obstacle polygons (crossing number)."""
    if I[N_POLYS] == 0:
        return False
    nx, ny = I[NX], I[NY]
    i, _ = _cell_range(px, px, F[GX0], F[INV_C], nx)
    j, _ = _cell_range(py, py, F[GY0], F[INV_C], ny)
    cell = j * nx + i
    cs, cp, pes, oe, ob = (I[O_CELL_POLY_START], I[O_CELL_POLYS], I[O_POLY_EDGE_START], int(F[O_EDGES]),
                           int(F[O_POLY_BOX]))
    for k in range(I[cs + cell], I[cs + cell + 1]):
        m = I[cp + k]
        b = ob + 4 * m
        if not (F[b] <= px <= F[b + 2] and F[b + 1] <= py <= F[b + 3]):
            continue
        inside = False
        for e in range(I[pes + m], I[pes + m + 1]):
            o = oe + 4 * e
            x0, y0, x1, y1 = F[o], F[o + 1], F[o + 2], F[o + 3]
            if (y0 > py) != (y1 > py):
                if px < x0 + (py - y0) * (x1 - x0) / (y1 - y0):
                    inside = not inside
        if inside:
            return True
    return False


@nb.njit(cache=True, inline="always")
def _chain_box(xs, ys, n):
    """Bounding box of the key points 0..n (a loop: numba's ``.min()`` on a view costs ~25 ns)."""
    x0 = x1 = xs[0]
    y0 = y1 = ys[0]
    for k in range(1, n + 1):
        x0, x1 = min(x0, xs[k]), max(x1, xs[k])
        y0, y1 = min(y0, ys[k]), max(y1, ys[k])
    return x0, y0, x1, y1


@nb.njit(cache=True, inline="always")
def _obstacles_ok(xs, ys, n, F, I):
    if I[N_POLYS] == 0:
        return True
    r = F[R]
    r2 = r * r
    x0, y0, x1, y1 = _chain_box(xs, ys, n)
    if not _box_occupied(x0 - r, y0 - r, x1 + r, y1 + r, F, I):
        return True
    for k in range(n):
        ax, ay, bx, by = xs[k], ys[k], xs[k + 1], ys[k + 1]
        if not _box_occupied(min(ax, bx) - r, min(ay, by) - r, max(ax, bx) + r, max(ay, by) + r, F, I):
            continue
        if _link_edges_min_d2(ax, ay, bx, by, r, F, I, r2) <= r2:
            return False
    return not _inside_any_polygon(xs[0], ys[0], F, I)


@nb.njit(cache=True)
def _valid(q, F, I, xs, ys):
    if not _limits_ok(q, F, I):
        return False
    n = I[N_LINKS]
    if not _keypoints(q, F, I, xs, ys):
        return False
    if not _walls_ok(xs, ys, n, F):
        return False
    if not _self_ok(xs, ys, F, I):
        return False
    return _obstacles_ok(xs, ys, n, F, I)


# ---------------------------------------------------------------------------- public kernels


@nb.njit(cache=True, inline="always")
def _scratch(F, I):
    """Views of F's scratch slots for the key points (the GIL serializes every caller)."""
    o, m = int(F[O_SCRATCH]), I[N_LINKS] + 1
    return F[o : o + m], F[o + m : o + 2 * m]


# One exact signature (:data:`VALID_ONE_SIGNATURE`, compiled by :func:`warm_up`; compiling is
# disabled after the import's warm-up): the dispatcher rejects (TypeError) anything but a C-contiguous float64
# vector instead of compiling a new specialization, so a caller may pass its argument unchecked
# and convert only on that error.  Not given to the decorator: an eager signature compiles (or
# loads a cache entry) at import, outside the recovery from a corrupt cache below.
@nb.njit(cache=True)
def valid_one(q, F, I):
    """Validity of one configuration ``q`` (2+n); counts one check.  A wrong length raises ValueError."""
    if q.shape[0] != 2 + I[N_LINKS]:
        raise ValueError("wrong configuration length")
    I[COUNT] += 1
    xs, ys = _scratch(F, I)
    return _valid(q, F, I, xs, ys)


@nb.njit(cache=True)
def valid_batch(Q, F, I, out):
    """Validity of every row of ``Q`` (N, 2+n) into ``out`` (N,) bool; counts N checks."""
    xs, ys = _scratch(F, I)
    I[COUNT] += Q.shape[0]
    for s in range(Q.shape[0]):
        out[s] = _valid(Q[s], F, I, xs, ys)


@nb.njit(cache=True, inline="always")
def wrap(a):
    """An angle mapped to [-pi, pi) (:func:`scenarios.wrap_angle`, for compiled callers)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@nb.njit(cache=True, inline="always")
def _motion_sweep(qa, qb, F, I, d):
    """Fills ``d`` with the step qb - qa (wrapping angles the short way round) and returns the
    bound on any key point's travel along it (:meth:`PlanarChain.sweep_bound`)."""
    n = I[N_LINKS]
    ow, ol = I[O_WRAPS], int(F[O_LENGTHS])
    for k in range(2 + n):
        d[k] = qb[k] - qa[k]
    for k in range(n):
        if I[ow + k]:
            d[2 + k] = wrap(d[2 + k])
    sweep = math.hypot(d[0], d[1])
    heading = 0.0
    for k in range(n):
        heading += d[2 + k]
        sweep += F[ol + k] * abs(heading)
    return sweep


@nb.njit(cache=True)
def motion_steps(qa, qb, F, I, d):
    """The judge's resolution rule: fills ``d`` with the step qb - qa (wrapping angles the short
    way round) and returns the number of equal sub-steps m so that no key point moves more than
    delta in one (as :meth:`PlanarChain.steps_for`); -1 when the step is not finite."""
    sweep = _motion_sweep(qa, qb, F, I, d)
    if not sweep < 1e300:  # a non-finite step: no resolution rule applies
        return -1
    return max(1, int(math.ceil(sweep / F[DELTA] - 1e-12)))


@nb.njit(cache=True)
def step_toward(qa, qb, max_sweep, F, I, q, pts):
    """The state ``q`` at most ``max_sweep`` (:meth:`PlanarChain.sweep_bound`) along the linear
    motion qa -> qb (qb itself when that is near enough), and its key points into ``pts``
    (``2(n+1)``: the x coordinates, then the y); returns whether qb was reached.  For planners
    that grow trees of states (a zero step gives a state's key points).  Not a state check."""
    n = I[N_LINKS]
    d = np.empty(2 + n)
    sweep = _motion_sweep(qa, qb, F, I, d)
    reached = sweep <= max_sweep
    t = 1.0 if reached else max_sweep / sweep
    for k in range(2 + n):
        q[k] = qb[k] if reached else qa[k] + t * d[k]
    _keypoints(q, F, I, pts[: n + 1], pts[n + 1 :])
    return reached


@nb.njit(cache=True)
def check_motion(qa, qb, F, I):
    """Whether every state of the judge's interpolation qa -> qb is valid (both ends included).

    The end, then the start, then the interior coarse to fine (odd multiples of 2^k, k
    decreasing), stopping at the first invalid state; counts the states it checks.
    """
    dof = 2 + I[N_LINKS]
    if qa.shape[0] != dof or qb.shape[0] != dof:
        return False
    d = np.empty(dof)
    q = np.empty(dof)
    xs, ys = _scratch(F, I)
    m = motion_steps(qa, qb, F, I, d)
    I[COUNT] += 1
    if m < 0:
        return False
    if not _valid(qb, F, I, xs, ys):
        return False
    I[COUNT] += 1
    if not _valid(qa, F, I, xs, ys):
        return False
    stride = 1
    while stride * 2 < m:
        stride *= 2
    while stride >= 1:
        for i in range(stride, m, 2 * stride):
            t = i / m
            for k in range(dof):
                q[k] = qa[k] + t * d[k]
            I[COUNT] += 1
            if not _valid(q, F, I, xs, ys):
                return False
        stride //= 2
    return True


# ---------------------------------------------------------------------------- certified motions
# out[0] of certify_motion: why a motion is not certified
CERTIFIED, COLLIDES, TOUCHES, LIMITS, NOT_FINITE = 0, 1, 2, 3, 4
# out[1]: which test failed: link k (0..n-1) against obstacles and walls, or n + p for pair p
CERT_STACK = 96  # bisection depth: 2^-96 of a motion is far below any floor


@nb.njit(cache=True)
def _state_clearances(q, F, I, xs, ys, cap, row):
    """row[k], k < n: link k's clearance to the walls and obstacles (axis distance - r, capped at
    ``cap``, -r when its axis meets an obstacle); row[n + p]: pair p's distance - 2r."""
    n = I[N_LINKS]
    r = F[R]
    if not _keypoints(q, F, I, xs, ys):
        row[:] = -np.inf
        return
    # an uncapped search looks at every cell
    grow = r + min(cap, (F[XMAX] - F[XMIN]) + (F[YMAX] - F[YMIN]))
    inside = I[N_POLYS] > 0 and _inside_any_polygon(xs[0], ys[0], F, I)
    for k in range(n):
        ax, ay, bx, by = xs[k], ys[k], xs[k + 1], ys[k + 1]
        c = min(cap, ax - F[XMIN] - r, F[XMAX] - ax - r, ay - F[YMIN] - r, F[YMAX] - ay - r,
                bx - F[XMIN] - r, F[XMAX] - bx - r, by - F[YMIN] - r, F[YMAX] - by - r)
        if inside:
            c = min(c, -r)
        elif I[N_EDGES] > 0 and _box_occupied(min(ax, bx) - grow, min(ay, by) - grow,
                                              max(ax, bx) + grow, max(ay, by) + grow, F, I):
            d2 = _link_edges_min_d2(ax, ay, bx, by, grow, F, I, -1.0)
            c = min(c, math.sqrt(d2) - r)
        row[k] = c
    op = I[O_PAIRS]
    for p in range(I[N_PAIRS]):
        i, j = I[op + 2 * p], I[op + 2 * p + 1]
        row[n + p] = math.sqrt(segment_distance2(xs[i], ys[i], xs[i + 1], ys[i + 1],
                                                 xs[j], ys[j], xs[j + 1], ys[j + 1])) - 2.0 * r


@nb.njit(cache=True)
def clearance_batch(Q, F, I, cap, out):
    """Per row of ``Q``: out[s, 0] the clearance to the walls and obstacles (capsule distance, r
    subtracted; <= -r when a link axis meets an obstacle; capped at ``cap``), out[s, 1] the least
    distance between non-adjacent capsules (2r subtracted; inf without pairs).  Counts N checks."""
    xs, ys = _scratch(F, I)
    n = I[N_LINKS]
    row = np.empty(n + I[N_PAIRS])
    I[COUNT] += Q.shape[0]
    for s in range(Q.shape[0]):
        _state_clearances(Q[s], F, I, xs, ys, cap, row)
        out[s, 0] = row[:n].min()
        out[s, 1] = row[n:].min() if row.shape[0] > n else np.inf


@nb.njit(cache=True)
def _first_blocked(row, m):
    for k in range(m):
        if not row[k] > 0.0:  # NaN too
            return k
    return -1


@nb.njit(cache=True)
def certify_motion(qa, qb, F, I, floor, out):
    """Certify the linear motion qa -> qb (the judge's interpolation) free of collision, by
    conservative advancement; True when certified.

    Over a piece [t0, t1] of the motion (length h) every point of link k moves at most
    ``V[k+1] h``, with ``V[i] = |d base| + sum_{j<i} l_j |d heading_j|`` the speed bound of key
    point i (it moves on arcs of those radii), and the distance between links i < j changes
    at most ``W_ij h``, ``W_ij = sum_{m=i..j} l_m |d heading_m|`` (only the headings from i to j
    move one relative to the other).  So the piece is free of obstacles and walls for link k
    when ``c_k(t0) + c_k(t1) > V[k+1] h`` (clearances with r subtracted), and free of
    self-contact for the pair when ``s_ij(t0) + s_ij(t1) > W_ij h`` (distance - 2r).  A piece
    whose test fails is bisected; one whose travel bound ``V[n] h`` falls below ``floor``
    is not certified: the motion touches or crosses there.  Joint limits hold throughout when
    they hold at both ends (a linear motion is monotone in every angle).  The pieces are taken
    in order, so the failure reported is the first along the motion.

    ``out`` (3,) receives the outcome (:data:`CERTIFIED`, :data:`COLLIDES` -- a state of the
    motion is invalid, :data:`TOUCHES` -- the floor was reached, :data:`LIMITS`,
    :data:`NOT_FINITE`), the test that failed (link k, or n + pair index; -1 for none) and
    the motion parameter t where it failed.  Each state evaluated counts one check.
    """
    n, P = I[N_LINKS], I[N_PAIRS]
    dof = 2 + n
    m = n + P
    out[0], out[1], out[2] = CERTIFIED, -1.0, 0.0
    d = np.empty(dof)
    if qa.shape[0] != dof or qb.shape[0] != dof or motion_steps(qa, qb, F, I, d) < 0 or not (
            math.isfinite(qa[0]) and math.isfinite(qa[1])):
        out[0] = NOT_FINITE
        return False
    for end, t in ((qa, 0.0), (qb, 1.0)):
        if not _limits_ok(end, F, I):
            out[0], out[2] = LIMITS, t
            return False
    # speed bounds of the key points and of the pairs' relative motion
    ol = int(F[O_LENGTHS])
    V = np.empty(n + 1)
    arm = np.empty(n)
    V[0] = math.hypot(d[0], d[1])
    heading = 0.0
    for k in range(n):
        heading += d[2 + k]
        arm[k] = F[ol + k] * abs(heading)
        V[k + 1] = V[k] + arm[k]
    rate = np.empty(m)
    for k in range(n):
        rate[k] = V[k + 1]
    op = I[O_PAIRS]
    for p in range(P):
        i, j = I[op + 2 * p], I[op + 2 * p + 1]
        w = 0.0
        for k in range(i, j + 1):
            w += arm[k]
        rate[n + p] = w
    # a clearance above the whole motion's travel is as good as any larger one
    cap = V[n] * (1.0 + 1e-9) + 1e-12
    xs, ys = _scratch(F, I)
    q = np.empty(dof)
    left = np.empty(m)
    stack_t = np.empty(CERT_STACK)
    stack = np.empty((CERT_STACK, m))
    # the ends first with the cheap boolean test, which stops at the first violation: a motion
    # towards an invalid state fails without computing a clearance (each end counts once)
    for end, t in ((qb, 1.0), (qa, 0.0)):
        I[COUNT] += 1
        if not _valid(end, F, I, xs, ys):
            _state_clearances(end, F, I, xs, ys, cap, left)
            out[0], out[1], out[2] = COLLIDES, max(0, _first_blocked(left, m)), t
            return False
    _state_clearances(qa, F, I, xs, ys, cap, left)
    _state_clearances(qb, F, I, xs, ys, cap, stack[0])
    for row, t in ((left, 0.0), (stack[0], 1.0)):
        k = _first_blocked(row, m)
        if k >= 0:
            out[0], out[1], out[2] = COLLIDES, k, t
            return False
    t_left, top = 0.0, 0
    stack_t[0] = 1.0
    while top >= 0:
        t_right = stack_t[top]
        h = t_right - t_left
        right = stack[top]
        failed = -1
        for k in range(m):
            if left[k] + right[k] <= rate[k] * h:
                failed = k
                break
        if failed < 0:  # certified up to t_right: advance
            for k in range(m):
                left[k] = right[k]
            t_left = t_right
            top -= 1
            continue
        if V[n] * h <= floor or top + 1 >= CERT_STACK:
            out[0], out[1], out[2] = TOUCHES, failed, 0.5 * (t_left + t_right)
            return False
        t_mid = 0.5 * (t_left + t_right)
        for k in range(dof):
            q[k] = qa[k] + t_mid * d[k]
        top += 1
        stack_t[top] = t_mid
        I[COUNT] += 1
        # the midpoint only enters tests over pieces of length h / 2, which need no clearance
        # above V[n] h / 2: capping there keeps the edge search near the chain
        _state_clearances(q, F, I, xs, ys, 0.5 * V[n] * h * (1.0 + 1e-9) + 1e-12, stack[top])
        k = _first_blocked(stack[top], m)
        if k >= 0:
            out[0], out[1], out[2] = COLLIDES, k, t_mid
            return False
    return True


@nb.njit(cache=True)
def check_motion_certified(qa, qb, F, I, floor, out):
    """The planners' certified motion check: the δ samples first (:func:`check_motion`, whose
    boolean tests stop at the first invalid state, so most colliding motions are rejected
    cheaply), then the certificate (:func:`certify_motion`) of a motion whose samples pass.
    True exactly when the motion is certified."""
    if not check_motion(qa, qb, F, I):
        out[0], out[1], out[2] = COLLIDES, -1.0, 0.0
        return False
    return certify_motion(qa, qb, F, I, floor, out)


@nb.njit(cache=True)
def certify_motions(QA, QB, F, I, floor, out):
    """:func:`certify_motion` of every motion ``QA[s] -> QB[s]`` (rows of (N, 2+n) arrays) in one
    call, each outcome into ``out[s]`` ((N, 3), as ``out`` of :func:`certify_motion`); returns
    how many are certified.  Counts the states it evaluates."""
    certified = 0
    for s in range(QA.shape[0]):
        certified += certify_motion(QA[s], QB[s], F, I, floor, out[s])
    return certified


UNCHECKED, VALID, INVALID = 0, 1, 2  # what check_paths knows of a waypoint


@nb.njit(cache=True, inline="always")
def _sample(qa, qb, d, j, m, q):
    """Sample j of the m steps of the judge's interpolation qa -> qb (``d``: its step,
    :func:`motion_steps`) into ``q``: ``qa + (j / m) d``, the end exactly qb."""
    if j == m:
        q[:] = qb
    else:
        t = j / m
        for k in range(q.shape[0]):
            q[k] = qa[k] + t * d[k]


@nb.njit(cache=True)
def check_paths(W, starts, F, I, floor, ok, bad_q):
    """The judge's check of every motion of several waypoint paths: path k is
    ``W[starts[k] : starts[k + 1]]``, and its motions fill ``ok`` and ``bad_q`` (one row a
    motion, the paths' motions in order).

    A motion is ok when each of its δ samples (:func:`motion_steps`, both ends included) is valid
    and :func:`certify_motion` certifies it.  The samples are taken in order along the path, each
    waypoint once, stopping at a motion's first invalid one, which goes to ``bad_q`` (else the
    state where the certificate failed); rows of ok motions are left as they are.  Counts the
    states it evaluates."""
    dof = 2 + I[N_LINKS]
    xs, ys = _scratch(F, I)
    d = np.empty(dof)
    q = np.empty(dof)
    out = np.empty(3)
    row = 0
    for p in range(len(starts) - 1):
        start = UNCHECKED  # what is known of the motion's first waypoint (the last one's end)
        for w in range(starts[p], starts[p + 1] - 1):
            qa, qb = W[w], W[w + 1]
            m = motion_steps(qa, qb, F, I, d)
            first_bad = -1  # sample index of the first invalid one, m = the end waypoint
            if m < 0:  # a non-finite step: the non-finite end is the failing state
                first_bad = 0
                q[:] = qb if math.isfinite(qa.sum()) else qa
            elif start == INVALID:
                first_bad = 0
                q[:] = qa
            for j in range(0 if start == UNCHECKED else 1, m + 1):
                if first_bad >= 0:
                    break
                _sample(qa, qb, d, j, m, q)
                I[COUNT] += 1
                if not _valid(q, F, I, xs, ys):
                    first_bad = j
            start = VALID if first_bad < 0 else (INVALID if first_bad == m else UNCHECKED)
            if first_bad >= 0:
                ok[row] = False
                bad_q[row] = q
            elif certify_motion(qa, qb, F, I, floor, out):
                ok[row] = True
            else:
                ok[row] = False
                t = out[2]
                for k in range(dof):
                    bad_q[row, k] = qa[k] + t * d[k]
            row += 1


@nb.njit(cache=True)
def motion_sweeps(W, starts, F, I, out):
    """The key points' summed travel along each motion of several waypoint paths (path k is
    ``W[starts[k] : starts[k + 1]]``; one row of ``out`` a motion, in order): the sum over its
    δ samples (:func:`motion_steps`, both ends) of every key point's move from the sample before,
    whose total over a path is the judge's sweep length.  Not a state check: not counted."""
    n = I[N_LINKS]
    dof = 2 + n
    d = np.empty(dof)
    q = np.empty(dof)
    xs, ys = np.empty((2, n + 1)), np.empty((2, n + 1))
    row = 0
    for p in range(len(starts) - 1):
        for w in range(starts[p], starts[p + 1] - 1):
            qa, qb = W[w], W[w + 1]
            m = motion_steps(qa, qb, F, I, d)
            _keypoints(qa, F, I, xs[0], ys[0])
            total = 0.0
            for j in range(1, m + 1):
                _sample(qa, qb, d, j, m, q)
                cur, prev = j % 2, 1 - j % 2
                _keypoints(q, F, I, xs[cur], ys[cur])
                for k in range(n + 1):
                    total += math.hypot(xs[cur, k] - xs[prev, k], ys[cur, k] - ys[prev, k])
            out[row] = total if m >= 1 else np.nan
            row += 1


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


# The inlined helpers that compiled callers in other modules build on (wsplan's unfolding of
# self-crossings): the joint-limit test, forward kinematics into x and y arrays, and the sweep
# bound of a motion (with its step into ``d``).
limits_ok, keypoints_xy, motion_sweep = _limits_ok, _keypoints, _motion_sweep


VALID_ONE_SIGNATURE = (nb.float64[::1], nb.float64[::1], nb.int64[::1])


def warm_up() -> float:
    """Compile (or load from the cache) every kernel on a tiny world; returns the seconds taken."""
    t0 = time.perf_counter()
    if not valid_one.signatures:  # a second warm-up (after a corrupt cache) finds it compiled
        valid_one.compile(VALID_ONE_SIGNATURE)
    F, I = pack(np.array([1.0, 1.0]), 0.1, 0.05, np.array([0.0, 0.0, 4.0, 4.0]),
                [np.array([[3.0, 3.0], [3.5, 3.0], [3.5, 3.5]])], np.zeros((0, 2)), np.array([True, True]), None)
    q = np.array([1.0, 1.0, 0.0, 0.5])
    valid_one(q, F, I)
    valid_batch(q[None], F, I, np.empty(1, dtype=np.bool_))
    check_motion(q, q + 0.1, F, I)
    clearance_batch(q[None], F, I, np.inf, np.empty((1, 2)))
    certify_motion(q, q + 0.1, F, I, 1e-9, np.empty(3))
    check_motion_certified(q, q + 0.1, F, I, 1e-9, np.empty(3))
    certify_motions(q[None], q[None] + 0.1, F, I, 1e-9, np.empty((1, 3)))
    link_distances(np.zeros((1, 3, 2)), np.zeros(1, dtype=np.int64), np.ones(1, dtype=np.int64), np.empty((1, 1)))
    nearest_obstacle_points(np.ones((1, 2)), np.ones((1, 2)), 1.0, F, I, np.empty((1, 5)))
    segments_clear(np.ones((1, 2)), np.ones((1, 2)), 0.1, F, I, np.empty(1, dtype=np.bool_))
    segment_clear(1.0, 1.0, 1.0, 1.0, 0.1, F, I)
    disc_contact(3.2, 3.1, F, I)
    obstacle_nearest(2.9, 3.1, 0.5, F, I)
    step_toward(q, q + 1.0, 0.5, F, I, np.empty_like(q), np.empty(2 * (len(q) - 1)))
    return time.perf_counter() - t0


def _dispatchers() -> list:
    return [v for v in globals().values() if isinstance(v, nb.core.registry.CPUDispatcher)]


def _drop_cache() -> None:
    """Forget the on-disk cache of every kernel: delete its files, else stop using it."""
    from numba.core.caching import NullCache

    for d in _dispatchers():
        path = getattr(getattr(d, "_cache", None), "_cache_path", None)
        try:
            for f in os.listdir(path) if path else ():
                if f.startswith("kernel.") and f.endswith((".nbi", ".nbc")):
                    os.remove(os.path.join(path, f))
        except OSError:
            d._cache = NullCache()


try:
    warm_up()
except Exception:  # noqa: BLE001 -- a corrupt cache entry: numba raises while loading it
    _drop_cache()
    warm_up()
valid_one.disable_compile()  # its one signature only, as an eager one would (see valid_one)
_COMPILE_S = time.perf_counter() - _T0


def compile_seconds() -> float:
    """One-off cost of importing numba and compiling or loading the kernels in this process."""
    return _COMPILE_S
