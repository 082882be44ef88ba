"""Compiled kernels of the corridor disc paths (numba, ``@njit(cache=True)``).

:mod:`wsplan.workspace.disc_paths` searches the shortest path of a disc inside a corridor's free space
``A`` (a closed polygonal set, possibly with holes and several parts) with a lazy A* over the
reflex vertices of ``A``.  Its edge test, "the segment lies in the closed set A", was
``shapely.covers(A, segment)``; here it is :func:`covers_segment`, and the whole search (the
heap, the stream of offers of each closed node, the tangency filter and the batches of lazily
tested edges) is :func:`astar_run`, so that a query makes a handful of calls from Python instead
of thousands.

Packing (:func:`pack_space`, once per corridor): every boundary edge of ``A`` (all rings, every
part) in one ``(m, 4)`` array, a uniform grid over the edges' box whose cells list the edges
whose box grown by ``tol`` meets them, and the rows of that grid listing the edges whose y-range
meets them (the point-in-polygon rays).  ``tol = TOL * extent`` of the world.

Segment test p -> q (:func:`covers_segment`): the segment is in A iff

* no boundary edge crosses it properly (the interiors of both meet at one point, every end point
  farther than ``tol`` from the other's line: the segment passes from one side of the boundary
  to the other, and A lies on one side of an edge only), and
* the midpoint of every sub-interval between the parameters where the segment may meet the
  boundary (p, q, edge end points within ``tol`` of its line, intersections of its line with the
  edges it comes within ``tol`` of) lies in A: a sub-interval meets the boundary nowhere, so it is
  in A or out of A as a whole.  A point within ``tol`` of an edge counts as in A (the boundary is
  part of the closed set); otherwise the parity of the crossings of a ray to +x decides.

So touching the boundary, running along an edge and passing through a vertex are allowed, and
leaving A by more than about ``tol`` is not.  The end points of visibility edges are vertices of
A: the edges at those vertices meet the segment at exactly its end points (cross products are
exactly zero there), which the rule above treats as contacts, not crossings.  Near-degenerate
cases (a vertex within ``tol`` of a segment, which GEOS decides exactly) may differ from
``shapely.covers``; the path through such a vertex is as long up to ``tol``-squared terms.

The search is resumable: :func:`astar_run` returns after ``max_pops`` heap pops (the caller checks
its deadline), when the offer pool is full (the caller grows it) or when a batch holds edges at
an end point inside the conservative margin (``loose``), whose exact test (distance to the true
obstacles, :meth:`wsplan.workspace.disc_paths.DiscPathFinder._exact_clear`) stays in shapely; the caller
writes the results into the pool and resumes.  Compilation happens at import (:func:`_compile`).

Paper: Section 3's disc shortest paths, compiled: the same paths as the shapely reference, no
departure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
import shapely

from wsplan.core.compiled import at_import
from wsplan.workspace.decomposition import ring_edges

TOL = 1e-9  # relative to the world's extent: distances below TOL * extent count as contact
CELL_EDGES = 4.0  # edges per grid cell on average (the grid has about m / CELL_EDGES cells)

# A* status codes (astar_run's return value)
NOT_FOUND, FOUND, PAUSED, FULL, EXACT = 0, 1, 2, 3, 4
# fields of the A* state's integer array ``ist``
POOL_USED, HEAP_N, STARTED, RESUME, CUR_U, CUR_K, TESTS, N_PENDING = range(8)
N_IST = 8


@dataclass
class PackedSpace:
    """The boundary of a free space ``A`` packed for :func:`covers_segment` (module docstring)."""

    edges: np.ndarray  # (m, 4) x0, y0, x1, y1 of every boundary edge
    grid: np.ndarray  # float64 [x0, y0, x1, y1, cell width, cell height, tol]
    dims: np.ndarray  # int64 [nx, ny]
    cell_start: np.ndarray  # (nx * ny + 1,) CSR offsets into cell_edges
    cell_edges: np.ndarray
    row_start: np.ndarray  # (ny + 1,) CSR offsets into row_edges
    row_edges: np.ndarray
    stamp: np.ndarray  # (m + 1,) scratch: the last query that looked at each edge; [m] = query counter
    params: np.ndarray  # (3 m + 3,) scratch: a segment's contact parameters

    def args(self) -> tuple:
        return (self.edges, self.grid, self.dims, self.cell_start, self.cell_edges, self.row_start,
                self.row_edges, self.stamp, self.params)


def pack_space(space: shapely.Geometry, extent: float) -> PackedSpace:
    """Pack the boundary edges of the polygons of ``space`` (module docstring); ``extent`` is the
    world's size, which sets the contact tolerance ``TOL * extent``."""
    tol = TOL * float(extent)
    edges = np.ascontiguousarray(np.hstack(ring_edges(space)), dtype=np.float64)
    m = len(edges)
    if m:
        x0 = min(edges[:, 0].min(), edges[:, 2].min()) - 2 * tol
        y0 = min(edges[:, 1].min(), edges[:, 3].min()) - 2 * tol
        x1 = max(edges[:, 0].max(), edges[:, 2].max()) + 2 * tol
        y1 = max(edges[:, 1].max(), edges[:, 3].max()) + 2 * tol
    else:
        x0 = y0 = 0.0
        x1 = y1 = 1.0
    w, h = x1 - x0, y1 - y0
    cells = max(1.0, m / CELL_EDGES)
    nx = max(1, min(int(round(math.sqrt(cells * w / h))), 256))
    ny = max(1, min(int(round(cells / nx)), 256))
    grid = np.array([x0, y0, x1, y1, w / nx, h / ny, tol])
    dims = np.array([nx, ny], dtype=np.int64)
    cell_start, cell_edges, row_start, row_edges = _fill_grid(edges, grid, dims)
    return PackedSpace(edges, grid, dims, cell_start, cell_edges, row_start, row_edges,
                       np.zeros(m + 1, dtype=np.int64), np.zeros(3 * m + 3))


# ----------------------------------------------------------------------------- grid


@nb.njit(cache=True, inline="always")
def _cell(v, lo, size, n):
    """Grid index of coordinate v (clamped): the same monotone formula for edges and points, so a
    point within an edge's grown box lands in one of that edge's cells."""
    i = int(math.floor((v - lo) / size))
    return 0 if i < 0 else (n - 1 if i >= n else i)


@nb.njit(cache=True, inline="always")
def _edge_cells(edges, e, grid, dims):
    """Cell ranges ix0, ix1, iy0, iy1 of edge e's box grown by tol."""
    x0, y0, cw, ch, tol = grid[0], grid[1], grid[4], grid[5], grid[6]
    ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
    return (_cell(min(ax, bx) - tol, x0, cw, dims[0]), _cell(max(ax, bx) + tol, x0, cw, dims[0]),
            _cell(min(ay, by) - tol, y0, ch, dims[1]), _cell(max(ay, by) + tol, y0, ch, dims[1]))


@nb.njit(cache=True)
def _fill_grid(edges, grid, dims):
    """CSR lists of the edges of each cell (boxes grown by tol) and of each row (y-ranges)."""
    nx, ny = dims[0], dims[1]
    m = edges.shape[0]
    cell_start = np.zeros(nx * ny + 1, dtype=np.int64)
    row_start = np.zeros(ny + 1, dtype=np.int64)
    for e in range(m):
        ix0, ix1, iy0, iy1 = _edge_cells(edges, e, grid, dims)
        for iy in range(iy0, iy1 + 1):
            row_start[iy + 1] += 1
            for ix in range(ix0, ix1 + 1):
                cell_start[iy * nx + ix + 1] += 1
    cell_start = np.cumsum(cell_start)
    row_start = np.cumsum(row_start)
    cell_edges = np.empty(cell_start[-1], dtype=np.int64)
    row_edges = np.empty(row_start[-1], dtype=np.int64)
    cell_fill = cell_start[:-1].copy()
    row_fill = row_start[:-1].copy()
    for e in range(m):
        ix0, ix1, iy0, iy1 = _edge_cells(edges, e, grid, dims)
        for iy in range(iy0, iy1 + 1):
            row_edges[row_fill[iy]] = e
            row_fill[iy] += 1
            for ix in range(ix0, ix1 + 1):
                c = iy * nx + ix
                cell_edges[cell_fill[c]] = e
                cell_fill[c] += 1
    return cell_start, cell_edges, row_start, row_edges


# ----------------------------------------------------------------------------- tests


@nb.njit(cache=True)
def point_in_space(px, py, edges, grid, dims, cell_start, cell_edges, row_start, row_edges):
    """Whether the point lies in the closed set A: within tol of an edge, or inside by ray parity."""
    x0, y0, x1, y1, cw, ch, tol = grid[0], grid[1], grid[2], grid[3], grid[4], grid[5], grid[6]
    if not (px >= x0 and px <= x1 and py >= y0 and py <= y1):
        return False  # off the grid: farther than tol from every edge and outside all rings
    nx, ny = dims[0], dims[1]
    ix, iy = _cell(px, x0, cw, nx), _cell(py, y0, ch, ny)
    c = iy * nx + ix
    tol2 = tol * tol
    for j in range(cell_start[c], cell_start[c + 1]):
        e = cell_edges[j]
        ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
        ex, ey = bx - ax, by - ay
        L2 = ex * ex + ey * ey
        t = 0.0 if L2 == 0.0 else ((px - ax) * ex + (py - ay) * ey) / L2
        t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
        dx, dy = ax + t * ex - px, ay + t * ey - py
        if dx * dx + dy * dy <= tol2:
            return True
    inside = False
    for j in range(row_start[iy], row_start[iy + 1]):
        e = row_edges[j]
        ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
        if (ay > py) != (by > py):  # half-open rule: a vertex on the ray is counted once
            if px < ax + (py - ay) * (bx - ax) / (by - ay):
                inside = not inside
    return inside


@nb.njit(cache=True, inline="always")
def _side(o, limit):
    return 0 if abs(o) <= limit else (1 if o > 0.0 else -1)


@nb.njit(cache=True)
def covers_segment(px, py, qx, qy, edges, grid, dims, cell_start, cell_edges, row_start, row_edges, stamp, params):
    """Whether the segment p -> q lies in the closed set A (``shapely.covers(A, segment)`` up to
    contacts within tol; module docstring)."""
    x0, y0, cw, ch, tol = grid[0], grid[1], grid[4], grid[5], grid[6]
    nx, ny = dims[0], dims[1]
    dx, dy = qx - px, qy - py
    L2 = dx * dx + dy * dy
    if L2 == 0.0:
        return point_in_space(px, py, edges, grid, dims, cell_start, cell_edges, row_start, row_edges)
    L = math.sqrt(L2)
    tl = tol * L  # |cross(d, v - p)| <= tl: v within tol of the segment's line
    m = edges.shape[0]
    stamp[m] += 1
    query = stamp[m]
    params[0], params[1] = 0.0, 1.0
    n = 2
    slack = tol / L  # parameter tolerance of a contact at an end
    iy0 = _cell(min(py, qy) - tol, y0, ch, ny)
    iy1 = _cell(max(py, qy) + tol, y0, ch, ny)
    for iy in range(iy0, iy1 + 1):
        # the cells of this row that the segment (grown by tol) passes through
        if dy == 0.0:
            xa, xb = min(px, qx), max(px, qx)
        else:
            ta = (y0 + iy * ch - tol - py) / dy
            tb = (y0 + (iy + 1) * ch + tol - py) / dy
            if ta > tb:
                ta, tb = tb, ta
            ta, tb = max(ta, 0.0), min(tb, 1.0)
            if ta > tb:
                continue
            xa, xb = px + ta * dx, px + tb * dx
            if xa > xb:
                xa, xb = xb, xa
        ix0 = _cell(xa - tol, x0, cw, nx)
        ix1 = _cell(xb + tol, x0, cw, nx)
        for ix in range(ix0, ix1 + 1):
            c = iy * nx + ix
            for j in range(cell_start[c], cell_start[c + 1]):
                e = cell_edges[j]
                if stamp[e] == query:
                    continue
                stamp[e] = query
                ax, ay, bx, by = edges[e, 0], edges[e, 1], edges[e, 2], edges[e, 3]
                sa = _side(dx * (ay - py) - dy * (ax - px), tl)
                sb = _side(dx * (by - py) - dy * (bx - px), tl)
                if sa * sb > 0:
                    continue  # the edge keeps farther than tol to one side of the line
                ex, ey = bx - ax, by - ay
                le = math.sqrt(ex * ex + ey * ey)
                sp = _side(ex * (py - ay) - ey * (px - ax), tol * le)
                sq = _side(ex * (qy - ay) - ey * (qx - ax), tol * le)
                if sp * sq > 0 and le > 0.0:
                    continue
                if sa * sb < 0 and sp * sq < 0:
                    return False  # a proper crossing: the segment passes to A's other side
                # a contact near an end point of one of the two: record where it may be
                if sa == 0:
                    t = ((ax - px) * dx + (ay - py) * dy) / L2
                    if t > -slack and t < 1.0 + slack:
                        params[n] = min(max(t, 0.0), 1.0)
                        n += 1
                if sb == 0:
                    t = ((bx - px) * dx + (by - py) * dy) / L2
                    if t > -slack and t < 1.0 + slack:
                        params[n] = min(max(t, 0.0), 1.0)
                        n += 1
                den = dx * ey - dy * ex
                if den != 0.0:
                    t = ((ax - px) * ey - (ay - py) * ex) / den
                    if t > 0.0 and t < 1.0:
                        params[n] = t
                        n += 1
    # insertion sort of the few contact parameters
    for i in range(1, n):
        v = params[i]
        j = i - 1
        while j >= 0 and params[j] > v:
            params[j + 1] = params[j]
            j -= 1
        params[j + 1] = v
    for i in range(n - 1):
        ta, tb = params[i], params[i + 1]
        if (tb - ta) * L <= tol:
            continue  # a sub-interval this short is within tol of its contacts: in A
        tm = 0.5 * (ta + tb)
        if not point_in_space(px + tm * dx, py + tm * dy, edges, grid, dims, cell_start, cell_edges,
                              row_start, row_edges):
            return False
    return True


@nb.njit(cache=True)
def covers_batch(a, b, edges, grid, dims, cell_start, cell_edges, row_start, row_edges, stamp, params):
    """:func:`covers_segment` of the segments a[i] -> b[i] ((m, 2) arrays)."""
    out = np.empty(a.shape[0], dtype=np.bool_)
    for i in range(a.shape[0]):
        out[i] = covers_segment(a[i, 0], a[i, 1], b[i, 0], b[i, 1], edges, grid, dims, cell_start, cell_edges,
                                row_start, row_edges, stamp, params)
    return out


# ----------------------------------------------------------------------------- A*


@nb.njit(cache=True, inline="always")
def _tangent(dx, dy, px, py, qx, qy):
    """The line along (dx, dy) through a vertex keeps its arms p and q on one side (as
    :func:`wsplan.workspace.disc_paths._tangent`)."""
    c1 = dx * py - dy * px
    c2 = dx * qy - dy * qx
    return c1 * c2 >= -1e-12 * (dx * dx + dy * dy)


@nb.njit(cache=True, inline="always")
def _less(fa, ua, ka, fb, ub, kb):
    return fa < fb or (fa == fb and (ua < ub or (ua == ub and ka < kb)))


@nb.njit(cache=True)
def _heap_push(heap_f, heap_u, heap_k, ist, f, u, k):
    """Push (f, u, k) on the binary min-heap (lexicographic order, as heapq's tuples)."""
    i = ist[HEAP_N]
    ist[HEAP_N] = i + 1
    while i > 0:
        p = (i - 1) >> 1
        if not _less(f, u, k, heap_f[p], heap_u[p], heap_k[p]):
            break
        heap_f[i], heap_u[i], heap_k[i] = heap_f[p], heap_u[p], heap_k[p]
        i = p
    heap_f[i], heap_u[i], heap_k[i] = f, u, k


@nb.njit(cache=True)
def _heap_pop(heap_f, heap_u, heap_k, ist):
    """Pop the least (f, u, k) of the heap (not empty)."""
    f, u, k = heap_f[0], heap_u[0], heap_k[0]
    n = ist[HEAP_N] - 1
    ist[HEAP_N] = n
    if n > 0:
        lf, lu, lk = heap_f[n], heap_u[n], heap_k[n]
        i = 0
        while True:
            c = 2 * i + 1
            if c >= n:
                break
            if c + 1 < n and _less(heap_f[c + 1], heap_u[c + 1], heap_k[c + 1], heap_f[c], heap_u[c], heap_k[c]):
                c += 1
            if not _less(heap_f[c], heap_u[c], heap_k[c], lf, lu, lk):
                break
            heap_f[i], heap_u[i], heap_k[i] = heap_f[c], heap_u[c], heap_k[c]
            i = c
        heap_f[i], heap_u[i], heap_k[i] = lf, lu, lk
    return f, u, k


@nb.njit(cache=True)
def _close(u, gu, pu, goal, pts, prv, nxt, loose, h, g, parent, closed, off, cnt, pool_w, pool_f, pool_v,
           heap_f, heap_u, heap_k, ist):
    """Close node u with cost gu from pu and put its offers (open nodes passing the tangency
    filter, in increasing f, stable) in the pool, its first offer on the heap."""
    closed[u] = 1
    g[u] = gu
    parent[u] = pu
    if u == goal:
        return
    m = pts.shape[0]
    o = ist[POOL_USED]
    c = 0
    ux, uy = pts[u, 0], pts[u, 1]
    for w in range(m):
        if closed[w]:
            continue
        dx, dy = pts[w, 0] - ux, pts[w, 1] - uy
        if not loose[u] and not loose[w]:
            if not (_tangent(dx, dy, prv[u, 0], prv[u, 1], nxt[u, 0], nxt[u, 1])
                    and _tangent(dx, dy, prv[w, 0], prv[w, 1], nxt[w, 0], nxt[w, 1])):
                continue
        pool_w[o + c] = w
        pool_f[o + c] = gu + math.sqrt(dx * dx + dy * dy) + h[w]
        c += 1
    off[u] = o
    cnt[u] = c
    if c == 0:
        return
    order = np.argsort(pool_f[o:o + c], kind="mergesort")
    ws = pool_w[o:o + c].copy()
    fs = pool_f[o:o + c].copy()
    for i in range(c):
        pool_w[o + i] = ws[order[i]]
        pool_f[o + i] = fs[order[i]]
        pool_v[o + i] = -1
    ist[POOL_USED] = o + c
    _heap_push(heap_f, heap_u, heap_k, ist, pool_f[o], u, 0)


@nb.njit(cache=True)
def astar_run(pts, prv, nxt, loose, start, goal, batch, max_pops, h, g, parent, closed, off, cnt,
              pool_w, pool_f, pool_v, heap_f, heap_u, heap_k, ist, pending,
              edges, grid, dims, cell_start, cell_edges, row_start, row_edges, stamp, params):
    """Run (or resume) the lazy A* of :func:`wsplan.workspace.disc_paths._lazy_astar` on the state arrays.

    Returns FOUND (``g[goal]``, ``parent``), NOT_FOUND, PAUSED after ``max_pops`` pops, FULL when
    the pool may not hold one more node's offers (grow it and resume), or EXACT when the batch
    being tested has ``ist[N_PENDING]`` edges at a loose point, whose pool positions are in
    ``pending``: write their results (0/1) into ``pool_v`` and resume.
    """
    m = pts.shape[0]
    if not ist[STARTED]:
        if m > pool_w.shape[0]:
            return FULL  # the start's offers would not fit
        ist[STARTED] = 1
        _close(start, 0.0, -1, goal, pts, prv, nxt, loose, h, g, parent, closed, off, cnt, pool_w, pool_f,
               pool_v, heap_f, heap_u, heap_k, ist)
    pops = 0
    while True:
        if ist[RESUME]:
            ist[RESUME] = 0
            u, k = ist[CUR_U], ist[CUR_K]
        else:
            if ist[HEAP_N] == 0:
                return NOT_FOUND
            if pops >= max_pops:
                return PAUSED
            if ist[POOL_USED] + m > pool_w.shape[0]:
                return FULL
            pops += 1
            _, u, k = _heap_pop(heap_f, heap_u, heap_k, ist)
            o = off[u]
            if k + 1 < cnt[u]:
                _heap_push(heap_f, heap_u, heap_k, ist, pool_f[o + k + 1], u, k + 1)
            if closed[pool_w[o + k]]:
                continue
            if pool_v[o + k] < 0:
                # this offer and the next untested ones of u to open nodes, together
                npend = 0
                done = 0
                for j in range(o + k, o + cnt[u]):
                    if done == batch:
                        break
                    w = pool_w[j]
                    if pool_v[j] >= 0 or closed[w]:
                        continue
                    done += 1
                    if loose[u] or loose[w]:
                        pending[npend] = j
                        npend += 1
                    else:
                        ok = covers_segment(pts[u, 0], pts[u, 1], pts[w, 0], pts[w, 1], edges, grid, dims,
                                            cell_start, cell_edges, row_start, row_edges, stamp, params)
                        pool_v[j] = 1 if ok else 0
                ist[TESTS] += done
                if npend:
                    ist[N_PENDING] = npend
                    ist[RESUME] = 1
                    ist[CUR_U], ist[CUR_K] = u, k
                    return EXACT
        j = off[u] + k
        if pool_v[j] == 0:
            continue
        w = pool_w[j]
        dx, dy = pts[w, 0] - pts[u, 0], pts[w, 1] - pts[u, 1]
        _close(w, g[u] + math.sqrt(dx * dx + dy * dy), u, goal, pts, prv, nxt, loose, h, g, parent, closed, off,
               cnt, pool_w, pool_f, pool_v, heap_f, heap_u, heap_k, ist)
        if w == goal:
            return FOUND


class AStarState:
    """The arrays of one resumable :func:`astar_run` search over ``m`` points; ``capacity``: the
    offer pool's initial size (default ``max(1024, 8 m)``; :meth:`grow` doubles it)."""

    def __init__(self, pts: np.ndarray, goal: int, batch: int, capacity: int | None = None):
        m = len(pts)
        self.h = np.linalg.norm(pts - pts[goal], axis=1)  # as _lazy_astar's heuristic
        self.g = np.full(m, np.inf)
        self.parent = np.full(m, -1, dtype=np.int64)
        self.closed = np.zeros(m, dtype=np.uint8)
        self.off = np.zeros(m, dtype=np.int64)
        self.cnt = np.zeros(m, dtype=np.int64)
        cap = max(1024, 8 * m) if capacity is None else max(1, int(capacity))
        self.pool_w = np.zeros(cap, dtype=np.int64)
        self.pool_f = np.zeros(cap)
        self.pool_v = np.zeros(cap, dtype=np.int8)
        self.heap_f = np.zeros(m + 1)
        self.heap_u = np.zeros(m + 1, dtype=np.int64)
        self.heap_k = np.zeros(m + 1, dtype=np.int64)
        self.ist = np.zeros(N_IST, dtype=np.int64)
        self.pending = np.zeros(max(1, batch), dtype=np.int64)

    def grow(self) -> None:
        """Double the offer pool (astar_run returned FULL)."""
        cap = 2 * len(self.pool_w)
        for name in ("pool_w", "pool_f", "pool_v"):
            old = getattr(self, name)
            new = np.zeros(cap, dtype=old.dtype)
            new[:len(old)] = old
            setattr(self, name, new)

    def args(self) -> tuple:
        return (self.h, self.g, self.parent, self.closed, self.off, self.cnt, self.pool_w, self.pool_f, self.pool_v,
                self.heap_f, self.heap_u, self.heap_k, self.ist, self.pending)


def _compile() -> None:
    """Compile (or load from numba's cache) the kernels at import, outside ``plan()``."""
    space = shapely.difference(shapely.box(0, 0, 4, 4), shapely.box(1, 1, 2, 2))
    packed = pack_space(space, 4.0)
    covers_batch(np.zeros((1, 2)), np.ones((1, 2)), *packed.args())
    covers_segment(0.5, 0.5, 3.0, 3.0, *packed.args())
    pts = np.array([[0.5, 0.5], [3.0, 3.0]])
    state = AStarState(pts, 1, 4)
    zero = np.zeros((2, 2))
    astar_run(pts, zero, zero, np.zeros(2, dtype=np.bool_), 0, 1, 4, 100, *state.args(), *packed.args())


at_import(__name__, _compile)
