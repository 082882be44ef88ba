"""Free regions, their Gödel-numbered labels and the region adjacency graph G_A.

Paper: Section 3, "The categorization process ..." and the next paragraph ("Based on the
categorization, we can assign a label to each free region ... construct an adjacency graph
G_A among the free regions"), steps 1 and 2 of the list that follows.

Regions.  Every triangle of :mod:`wsplan.workspace.decomposition` is adjacent to the set of obstacles of
its three vertices (merged obstacles: polygons that touch or overlap count as one; the boundary
is obstacle ``-1``).

* Triangles adjacent to the same one or two obstacles that share an edge form one region (a
  corridor between two obstacles, or along one obstacle and the wall).
* Triangles adjacent to three obstacles that share an edge form one region, adjacent to the union
  of their obstacles ("merge these free regions if they share common boundaries"): a junction.
* Departure: a connected group of one-obstacle triangles -- the bay of a concave obstacle (the
  inside of a C-shaped wall, a bug trap's chamber, the notch between two overlapping polygons)
  or a box corner -- is folded into the neighbouring region it shares the longest edge with: it
  is a dead end (or, where it opens onto several regions, a passage whose other openings stay
  portals), so it adds no topology, and the region it joins is adjacent to that obstacle anyway.
  A group without any neighbouring region (the free space inside a ring of walls, an empty box)
  is a region of its own.  Every free triangle belongs to exactly one region, so a point in a
  bay is located in a region like any other.
* Regions are not cut further: a corridor that closes around an obstacle (one obstacle in a box
  gives a single ring-shaped region) stays one region.  The paper's "approximately convex"
  claim does not hold for such rings; the disc paths of :mod:`wsplan.workspace.disc_paths` do not need it.

Labels (Gödel numbering).  A region adjacent to the obstacles ``o_1 < ... < o_k`` (ids as in
:mod:`wsplan.workspace.decomposition`: ``-1`` boundary, else the smallest scenario index of the merged
obstacle; a concave obstacle is one obstacle) gets ``label = 2**k * prod_j P[o_j + 2]`` with
``P = (2, 3, 5, 7, 11, ...)``: the count of adjacent obstacles in the exponent of 2 and one
distinct odd prime per obstacle (boundary -> 3, obstacle 0 -> 5, obstacle 1 -> 7, ...).  Unique factorisation makes it
decodable (see :func:`decode_label`).  Two regions can share a label (two separate corridors between the same
two obstacles); the region id is the unique key.  Labels are Python ints of any size.

Portals and clearance.  Two regions are adjacent when a triangle of one shares an edge with a
triangle of the other; the portal is the set of those edges (``segments``, (k, 2, 2)).  Each
portal edge joins two triangulation vertices, which are obstacle or boundary points, so a disc
crossing the portal crosses exactly one edge, and crossing edge ``uv`` needs a centre ``c`` on
``uv`` with ``dist(c, obstacles and walls) >= r``.  The clearance of an edge is therefore the
width ``2 * max_{c in uv} dist(c, ...)`` (<= ``|uv|``, equal to it when the end points are the
nearest obstacle points); the clearance of a chain of edges is the **max** over its edges (the
openings are side by side, not in series).  The max is found on 17 samples plus a golden-section
refinement around every sampled local maximum (never an over-estimate; it can miss a peak
narrower than 1/16 of the edge, which only makes the clearance conservative).  Clearance is a
necessary condition for passing, not a sufficient one: the inside of a region can be narrower
than its portals (the corridor disc path finds that out).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import shapely
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from wsplan.core.budget import NO_DEADLINE, Deadline
from wsplan.workspace.decomposition import STAGE, Decomposition, decompose_polygons, ring_edges

GOLDEN_STEPS = 16
SAMPLES = 17


@dataclass
class Region:
    id: int
    label: int  # Gödel number of the adjacent obstacles (module docstring)
    triangles: np.ndarray  # triangle indices into the decomposition
    obstacles: tuple[int, ...]  # adjacent obstacle ids, sorted; -1 = boundary
    point: np.ndarray  # (2,) representative point for cost estimates: mean of its portal crossings

    @property
    def junction(self) -> bool:
        """Adjacent to three or more obstacles."""
        return len(self.obstacles) >= 3


@dataclass
class Portal:
    a: int  # region ids, a < b
    b: int
    segments: np.ndarray  # (k, 2, 2) shared triangle edges
    segment_clearance: np.ndarray  # (k,) widest disc diameter through each edge
    crossing: np.ndarray  # (2,) centre of the widest disc on the portal
    clearance: float  # widest disc diameter through the portal = max of segment_clearance

    def other(self, region: int) -> int:
        return self.b if region == self.a else self.a


@dataclass
class RegionGraph:
    decomposition: Decomposition
    regions: list[Region]
    edges: list[Portal]
    triangle_region: np.ndarray  # (T,) region of every triangle
    _adjacency: dict[int, dict[int, int]] = field(repr=False)  # region -> {neighbour: edge index}
    _polygons: dict[int, shapely.Geometry] = field(default_factory=dict, repr=False)
    _edge_arrays: tuple | None = field(default=None, repr=False)

    def neighbors(self, region: int) -> list[int]:
        return sorted(self._adjacency.get(region, {}))

    def portal(self, a: int, b: int) -> Portal | None:
        k = self._adjacency.get(a, {}).get(b)
        return None if k is None else self.edges[k]

    def locate(self, xy) -> int | None:
        """Region containing the point, None off the free space (inside an obstacle, off the box)."""
        t = self.decomposition.locate(np.asarray(xy, dtype=float))
        return None if t < 0 else int(self.triangle_region[t])

    def locate_nearest(self, xy) -> int | None:
        """Region containing the point; a point off the free space maps to the region of the
        nearest triangle.  None only without triangles."""
        t = self.decomposition.locate_nearest(np.asarray(xy, dtype=float))
        return None if t < 0 else int(self.triangle_region[t])

    def polygon(self, region: int) -> shapely.Geometry:
        """Union of the region's triangles (cached)."""
        poly = self._polygons.get(region)
        if poly is None:
            poly = self.union(self.regions[region].triangles)
            self._polygons[region] = poly
        return poly


    def union(self, triangles: np.ndarray) -> shapely.Geometry:
        """Union of the given triangles (a coverage: edge-matched, so the fast coverage union applies)."""
        return shapely.coverage_union_all(self.decomposition._tri_geoms[triangles])

    def corridor_polygon(self, regions) -> shapely.Geometry:
        """Union of the triangles of the given regions."""
        mask = np.isin(self.triangle_region, np.fromiter(regions, dtype=int))
        return self.union(np.flatnonzero(mask))

    @property
    def edge_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Portal end regions a, b (E,), crossings (E, 2) and clearances (E,) as arrays."""
        if self._edge_arrays is None:
            E = len(self.edges)
            self._edge_arrays = (np.array([e.a for e in self.edges], dtype=int).reshape(E),
                                 np.array([e.b for e in self.edges], dtype=int).reshape(E),
                                 np.array([e.crossing for e in self.edges], dtype=float).reshape(E, 2),
                                 np.array([e.clearance for e in self.edges], dtype=float).reshape(E))
        return self._edge_arrays


def godel_label(obstacles) -> int:
    """``2**k * prod P[o + 2]`` for the k adjacent obstacle ids (module docstring)."""
    return _godel(tuple(sorted(set(int(o) for o in obstacles))))


@lru_cache(maxsize=4096)
def _godel(obstacles: tuple[int, ...]) -> int:
    label = 2 ** len(obstacles)
    for o in obstacles:
        label *= nth_prime(o + 2)
    return label


def decode_label(label: int) -> tuple[int, ...]:
    """Inverse of :func:`godel_label`: the sorted obstacle ids."""
    k = 0
    while label % 2 == 0:
        label //= 2
        k += 1
    out = []
    i = 1
    while label > 1:
        p = nth_prime(i)
        if label % p == 0:
            label //= p
            out.append(i - 2)
        i += 1
    if len(out) != k:
        raise ValueError("not a region label")
    return tuple(out)


_PRIMES: list[int] = [2, 3, 5, 7, 11, 13]


def nth_prime(i: int) -> int:
    """P[i] with P = (2, 3, 5, ...), 0-based."""
    if i >= len(_PRIMES):
        n = i + 1
        bound = max(20, int(n * (math.log(n) + math.log(math.log(n)))) + 10)
        sieve = np.ones(bound + 1, dtype=bool)
        sieve[:2] = False
        for p in range(2, int(bound**0.5) + 1):
            if sieve[p]:
                sieve[p * p :: p] = False
        _PRIMES[:] = np.flatnonzero(sieve).tolist()
    return _PRIMES[i]


def build_region_graph(decomposition: Decomposition, deadline: Deadline = NO_DEADLINE) -> RegionGraph:
    """Regions, labels and portals of a decomposition (module docstring); the deadline is checked
    between the steps (stage ``decomposition``)."""
    d = decomposition
    T = d.n_triangles
    tri_obs = np.sort(d.triangle_obstacles, axis=1)
    cls = d.triangle_class
    # interior edges, each once
    t_idx = np.repeat(np.arange(T), 3)
    nb = d.neighbors.ravel()
    half = nb > t_idx
    ta, tb, side = t_idx[half], nb[half], np.tile(np.arange(3), T)[half]
    same_pair = ((cls[ta] <= 2) & (cls[tb] <= 2) & (tri_obs[ta, 0] == tri_obs[tb, 0])
                 & (tri_obs[ta, 2] == tri_obs[tb, 2]))
    junction = (cls[ta] == 3) & (cls[tb] == 3)
    join = same_pair | junction
    comp = _components(T, ta[join], tb[join])
    comp = _absorb_single_obstacle(d, comp, ta, tb, side)
    deadline.check(STAGE)

    # regions numbered by their smallest triangle, so ids are stable for a given triangulation
    _, first = np.unique(comp, return_index=True)
    order = np.argsort(first)
    relabel = np.empty(comp.max() + 1 if T else 0, dtype=int)
    relabel[np.unique(comp)[order]] = np.arange(len(order))
    triangle_region = relabel[comp] if T else np.zeros(0, dtype=int)

    # portals: interior edges between different regions
    ra, rb = triangle_region[ta], triangle_region[tb]
    cut = ra != rb
    lo, hi = np.minimum(ra[cut], rb[cut]), np.maximum(ra[cut], rb[cut])
    eu = d.triangles[ta[cut], (side[cut] + 1) % 3]
    ev = d.triangles[ta[cut], (side[cut] + 2) % 3]
    segs = np.stack([d.vertices[eu], d.vertices[ev]], axis=1)  # (E, 2, 2)
    deadline.check(STAGE)
    seg_clear, seg_centre = _segment_clearance(d, segs)
    deadline.check(STAGE)
    edges: list[Portal] = []
    adjacency: dict[int, dict[int, int]] = {}
    n_regions = len(order)
    if len(lo):
        # group portal edges by region pair; within a group, widest edge first
        korder = np.lexsort((-seg_clear, lo * (n_regions + 1) + hi))
        key = (lo * (n_regions + 1) + hi)[korder]
        bounds = np.r_[0, np.flatnonzero(np.diff(key)) + 1, len(key)].tolist()
        lo_l, hi_l = lo[korder].tolist(), hi[korder].tolist()
        for k in range(len(bounds) - 1):
            i, j = bounds[k], bounds[k + 1]
            members = korder[i:j]
            a, b = lo_l[i], hi_l[i]
            edges.append(Portal(a, b, segs[members], seg_clear[members], seg_centre[members[0]],
                                float(seg_clear[members[0]])))
            adjacency.setdefault(a, {})[b] = k
            adjacency.setdefault(b, {})[a] = k

    # per region: triangles, adjacent obstacles, representative point (mean of portal crossings)
    torder = np.argsort(triangle_region, kind="stable")
    tb_ = np.r_[0, np.searchsorted(triangle_region[torder], np.arange(1, n_regions)), T].tolist()
    pairs = np.unique(np.stack([np.repeat(triangle_region, 3), d.triangle_obstacles.ravel()], axis=1), axis=0) \
        if T else np.zeros((0, 2), dtype=int)
    ob_ = np.r_[0, np.searchsorted(pairs[:, 0], np.arange(1, n_regions)), len(pairs)].tolist()
    pair_obs = pairs[:, 1].tolist()
    psum = np.zeros((n_regions, 2))
    pcount = np.zeros(n_regions)
    if edges:
        ea = np.array([e.a for e in edges])
        eb = np.array([e.b for e in edges])
        ec = np.array([e.crossing for e in edges])
        for ends in (ea, eb):
            np.add.at(psum, ends, ec)
            np.add.at(pcount, ends, 1)
    cent = d.vertices[d.triangles].mean(axis=1) if T else np.zeros((0, 2))
    areas = d.triangle_areas()
    lonely = pcount == 0
    point = psum / np.where(lonely, 1.0, pcount)[:, None]
    for rid in np.flatnonzero(lonely):
        tris = torder[tb_[rid]:tb_[rid + 1]]
        point[rid] = np.average(cent[tris], axis=0, weights=areas[tris])
    regions = []
    for rid in range(n_regions):
        obs = tuple(pair_obs[ob_[rid]:ob_[rid + 1]])
        regions.append(Region(rid, godel_label(obs), torder[tb_[rid]:tb_[rid + 1]], obs, point[rid]))
    return RegionGraph(d, regions, edges, triangle_region, adjacency)


def _components(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    if n == 0:
        return np.zeros(0, dtype=int)
    g = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
    return connected_components(g, directed=False)[1]


def _absorb_single_obstacle(d: Decomposition, comp: np.ndarray, ta, tb, side) -> np.ndarray:
    """Fold every component made only of one-obstacle triangles into the neighbouring component it
    shares the longest edge length with."""
    if not len(comp):
        return comp
    single = np.zeros(comp.max() + 1, dtype=bool)
    single[np.unique(comp)] = True
    np.logical_and.at(single, comp, d.triangle_class == 1)
    cross = comp[ta] != comp[tb]
    if not single.any() or not cross.any():
        return comp
    u = d.vertices[d.triangles[ta, (side + 1) % 3]]
    v = d.vertices[d.triangles[ta, (side + 2) % 3]]
    length = np.linalg.norm(u - v, axis=1)
    target = np.arange(len(single))
    best = np.zeros(len(single))
    for ca, cb, w in ((comp[ta], comp[tb], length), (comp[tb], comp[ta], length)):
        m = cross & single[ca] & ~single[cb]
        # accumulate shared length per (single component, neighbour) pair, keep the longest
        pair = np.stack([ca[m], cb[m]], axis=1)
        if not len(pair):
            continue
        up, inv = np.unique(pair, axis=0, return_inverse=True)
        tot = np.bincount(inv.ravel(), weights=w[m])
        for (s, t), wt in zip(up, tot):
            if wt > best[s]:
                best[s], target[s] = wt, t
    return target[comp]


def _segment_clearance(d: Decomposition, segs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Widest disc diameter whose centre lies on each segment, and that centre (module docstring)."""
    E = len(segs)
    if E == 0:
        return np.zeros(0), np.zeros((0, 2))
    dist = _DistanceAlong(d, segs)
    rows = np.arange(E)
    ts = np.linspace(0.0, 1.0, SAMPLES)  # SAMPLES is odd: the midpoint is a sample
    dv = dist(np.broadcast_to(ts, (E, SAMPLES)))
    i = np.argmax(dv, axis=1)
    best_t, best_d = ts[i], dv[rows, i]
    # The usual case: the end points are the nearest obstacle points, the midpoint is the best
    # centre and the width is |uv| exactly.  Refine only the others.
    length = np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1)
    todo = best_d < 0.5 * length * (1 - 1e-12)
    # The envelope can have several peaks (a long edge along a wall passes several obstacles):
    # refine around every sampled local maximum of the segments that need it.
    peak = np.zeros_like(dv, dtype=bool)
    peak[:, 1:-1] = (dv[:, 1:-1] >= dv[:, :-2]) & (dv[:, 1:-1] >= dv[:, 2:]) & (dv[:, 1:-1] > 0)
    # f is 1-Lipschitz in arc length, so between samples a and b it stays below (f_a + f_b + h) / 2:
    # refine only the peaks that can beat the best sample of their segment.
    h = (length / (SAMPLES - 1))[:, None]
    bound = np.zeros_like(dv)
    bound[:, 1:-1] = 0.5 * (np.maximum(dv[:, :-2], dv[:, 2:]) + dv[:, 1:-1] + h)
    rows, j = np.nonzero(peak & todo[:, None] & (bound > best_d[:, None] * (1 + 1e-12)))
    if len(rows):
        sub = dist.subset(rows)
        t_ref, d_ref = _golden_max(lambda x: sub(x[:, None])[:, 0], ts[j - 1], ts[j + 1])
        for r, t_r, d_r in zip(rows.tolist(), t_ref.tolist(), d_ref.tolist()):
            if d_r > best_d[r]:
                best_t[r], best_d[r] = t_r, d_r
    centre = segs[:, 0] + best_t[:, None] * (segs[:, 1] - segs[:, 0])
    return 2.0 * best_d, centre


class _DistanceAlong:
    """Distance to the obstacles and walls of points ``u + t (v - u)`` on given segments uv.

    Only obstacle edges within |uv| / 2 of a segment can be nearest to one of its points (every
    point is within |uv| / 2 of u or v, which are obstacle or boundary points), so each segment
    is paired once with the edges in its bounding box grown by |uv| / 2."""

    def __init__(self, d: Decomposition, segs: np.ndarray):
        self.segs = segs
        self.bounds = d.bounds
        e0, e1 = _obstacle_edges(d)
        if len(e0) and len(segs):
            tree = shapely.STRtree(shapely.linestrings(np.stack([e0, e1], axis=1)))
            half = 0.5 * np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1) * (1 + 1e-9) + 1e-12
            lo, hi = segs.min(axis=1) - half[:, None], segs.max(axis=1) + half[:, None]
            pi, ej = tree.query(shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1]))
            order = np.argsort(pi, kind="stable")
            pi, ej = pi[order], ej[order]
        else:
            pi = ej = np.zeros(0, dtype=int)
        # per pair: P(t) - a = alpha + t w, projected on the edge a + s ab at s = c0 + t c1
        ab = e1[ej] - e0[ej]
        ab2 = np.maximum(ab[:, 0] ** 2 + ab[:, 1] ** 2, 1e-300)
        alpha = segs[pi, 0] - e0[ej]
        w = segs[pi, 1] - segs[pi, 0]
        self._set_pairs(pi, alpha, w, ab, (alpha * ab).sum(1) / ab2, (w * ab).sum(1) / ab2)

    def _set_pairs(self, pi, alpha, w, ab, c0, c1) -> None:
        self.pi, self.alpha, self.w, self.ab, self.c0, self.c1 = pi, alpha, w, ab, c0, c1
        self.upi, self.starts, self.counts = np.unique(pi, return_index=True, return_counts=True)

    def subset(self, rows: np.ndarray) -> "_DistanceAlong":
        """The same function on segments ``segs[rows]`` (rows may repeat), without a new search."""
        sub = object.__new__(_DistanceAlong)
        sub.segs, sub.bounds = self.segs[rows], self.bounds
        first = np.zeros(len(self.segs), dtype=int)
        count = np.zeros(len(self.segs), dtype=int)
        first[self.upi], count[self.upi] = self.starts, self.counts
        c = count[rows]
        new_pi = np.repeat(np.arange(len(rows)), c)
        take = np.repeat(first[rows] - np.cumsum(c) + c, c) + np.arange(c.sum())
        sub._set_pairs(new_pi, self.alpha[take], self.w[take], self.ab[take], self.c0[take], self.c1[take])
        return sub

    def __call__(self, t: np.ndarray) -> np.ndarray:
        """t: (E, m) parameters, one row per segment -> (E, m) distances."""
        segs = self.segs
        xmin, ymin, xmax, ymax = self.bounds
        px = segs[:, None, 0, 0] + t * (segs[:, None, 1, 0] - segs[:, None, 0, 0])
        py = segs[:, None, 0, 1] + t * (segs[:, None, 1, 1] - segs[:, None, 0, 1])
        out = np.minimum(np.minimum(px - xmin, xmax - px), np.minimum(py - ymin, ymax - py))
        if len(self.pi):
            tp = t[self.pi]
            s = np.clip(self.c0[:, None] + tp * self.c1[:, None], 0.0, 1.0)
            dx = self.alpha[:, 0:1] + tp * self.w[:, 0:1] - s * self.ab[:, 0:1]
            dy = self.alpha[:, 1:2] + tp * self.w[:, 1:2] - s * self.ab[:, 1:2]
            d2 = np.minimum.reduceat(dx * dx + dy * dy, self.starts, axis=0)
            out[self.upi] = np.minimum(out[self.upi], np.sqrt(d2))
        return np.maximum(out, 0.0)


def _golden_max(f, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Golden-section search for the max of the vectorized ``f`` on each [lo, hi]; returns the best
    point seen and its value."""
    best_t, best_d = lo.copy(), np.full(len(lo), -np.inf)
    g = (math.sqrt(5) - 1) / 2
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(GOLDEN_STEPS):
        left = f1 > f2  # the max is in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        nx1 = np.where(left, hi - g * (hi - lo), x2)
        nx2 = np.where(left, x1, lo + g * (hi - lo))
        fn = f(np.where(left, nx1, nx2))
        f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
        x1, x2 = nx1, nx2
        for x, fx in ((x1, f1), (x2, f2)):
            better = fx > best_d
            best_t, best_d = np.where(better, x, best_t), np.where(better, fx, best_d)
    return best_t, best_d


def _obstacle_edges(d: Decomposition) -> tuple[np.ndarray, np.ndarray]:
    """Start and end points (m, 2) of every edge of the merged obstacles (their union's boundary:
    the nearest obstacle point of a free point lies on it, and edges buried inside overlapping
    obstacles are left out)."""
    return ring_edges(d.solids)


@lru_cache(maxsize=32)
def _cached_graph(key) -> RegionGraph:
    polys, bounds = key
    return build_region_graph(decompose_polygons([np.asarray(p) for p in polys], bounds))


def region_graph(scenario) -> RegionGraph:
    """The region graph of a scenario, built once and shared by every caller (cached by geometry)."""
    key = (tuple(tuple(map(tuple, np.asarray(p, dtype=float))) for p in scenario.obstacles),
           tuple(float(v) for v in scenario.bounds))
    return _cached_graph(key)
