"""The packed layout of one planar-chain world: the two flat arrays ``F`` (float64) and ``I``
(int64) every kernel takes, :func:`pack` that builds them (with the uniform broad-phase grid of
edge and polygon lists and its summed-area table), and the accessors callers outside the kernel use
instead of offsets."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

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


# ---------------------------------------------------------------------------- accessors
# What callers outside the kernel read of a packed world: compiled callers through the inlined
# accessors, Python callers through the functions below them; nobody outside indexes F or I.


@nb.njit(cache=True, inline="always")
def n_links(I):
    """The number of links of the packed chain."""
    return I[N_LINKS]


@nb.njit(cache=True, inline="always")
def wraps(I, j):
    """Whether angle ``j`` of the packed chain (0 = the first link's) wraps round (is interpolated
    the short way round)."""
    return I[I[O_WRAPS] + j] != 0


@nb.njit(cache=True, inline="always")
def _scratch(F, I):
    """Views of F's scratch slots for the key points (the GIL serializes every caller)."""
    o, m = int(F[O_SCRATCH]), I[N_LINKS] + 1
    return F[o : o + m], F[o + m : o + 2 * m]


def checks(I: np.ndarray) -> int:
    """How many states the kernel has checked on this packed world (each call adds its count)."""
    return int(I[COUNT])


def reset_checks(I: np.ndarray) -> None:
    """Start the check count of this packed world again from zero."""
    I[COUNT] = 0
