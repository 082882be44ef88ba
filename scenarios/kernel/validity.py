"""The validity predicate of DESIGN.md, compiled: joint limits, walls, self-collision between
non-adjacent links and obstacles through the broad-phase grid, for one state, a batch, and the
sampled motion check; every state checked adds one to the packed world's check count."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .geometry import segment_distance2
from .layout import (
    COUNT,
    DELTA,
    GX0,
    GY0,
    HAS_LIMITS,
    INV_C,
    N_EDGES,
    N_LINKS,
    N_PAIRS,
    N_POLYS,
    NX,
    NY,
    O_CELL_EDGE_START,
    O_CELL_EDGES,
    O_CELL_POLY_START,
    O_CELL_POLYS,
    O_EDGES,
    O_HI,
    O_LENGTHS,
    O_LO,
    O_PAIRS,
    O_POLY_BOX,
    O_POLY_EDGE_START,
    O_SAT,
    O_STAMP,
    O_WRAPS,
    QUERY,
    XMAX,
    XMIN,
    YMAX,
    YMIN,
    R,
    _scratch,
)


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
