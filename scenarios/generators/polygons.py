"""Random polygon worlds (the paper's): a box of random convex and star-shaped polygons.

:func:`random_polygons` places the obstacles (:func:`_place_polygons`, also used by the corridor's
clutter) and then draws start and goal: random valid states that the conservative disc free space
connects key point by key point (:func:`_disc_regions`), and for a fixed base two states of one
component of a small certified roadmap (:func:`_fixed_base_pair`).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import shapely

from ..model import Scenario
from ..world import World
from .common import (
    MAX_TRIES,
    NARROW_MAX_WIDTHS,
    GeneratorError,
    _chain_name,
    _draft,
    _finish,
    _rnd,
    _sample_state,
    _setup,
)


def _fixed_base_pair(rng: np.random.Generator, world: World, b: np.ndarray, far: float, nontrivial: bool,
                     samples: int = 150, k: int = 8) -> tuple[np.ndarray, np.ndarray] | None:
    """Start and goal for a fixed base at ``b``, solvable by construction.

    A small roadmap of random valid states (k nearest neighbours in key-point distance, motions
    checked at the judge's resolution) is the certificate: start and goal are two of its states
    in one connected component whose tips are at least ``far`` apart.
    """
    chain = world.chain
    Q = []
    for _ in range(samples):
        q = _sample_state(rng, world, (b[0], b[1], b[0], b[1]), tries=2, batch=64)
        if q is None:
            break
        Q.append(q)
    if len(Q) < 10:
        return None
    Q = np.asarray(Q)
    P = chain.keypoints(Q)
    diff = P[:, None] - P[None]
    D = np.sqrt(diff[..., 0] * diff[..., 0] + diff[..., 1] * diff[..., 1]).sum(-1)  # == norm(diff, axis=-1).sum(-1)
    parent = np.arange(len(Q))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    near = np.argsort(D, axis=1)[:, 1 : k + 1]
    mine = np.broadcast_to(np.arange(len(Q))[:, None], near.shape)
    edges = np.unique(np.minimum(mine, near) * len(Q) + np.maximum(mine, near))  # sorted (i, j) pairs, i < j
    for i, j in zip((edges // len(Q)).tolist(), (edges % len(Q)).tolist()):
        if root(i) != root(j) and world.check_motion(Q[i], Q[j]):
            parent[root(i)] = root(j)
    roots = np.array([root(i) for i in range(len(Q))])
    tips = P[:, -1]
    ii, jj = np.triu_indices(len(Q), 1)
    cand = np.flatnonzero((roots[ii] == roots[jj]) & (np.linalg.norm(tips[ii] - tips[jj], axis=1) >= far))
    for c in rng.permutation(cand)[:20]:
        if not nontrivial or not world.check_motion(Q[ii[c]], Q[jj[c]]):
            return Q[ii[c]], Q[jj[c]]
    return None


def _random_polygon(rng: np.random.Generator, center: np.ndarray, radius: float, convex: bool) -> np.ndarray:
    k = int(rng.integers(5, 9)) if convex else int(rng.integers(6, 11))
    ang = np.sort(rng.uniform(0, 2 * math.pi, k))
    if np.min(np.diff(np.append(ang, ang[0] + 2 * math.pi))) < 0.25:  # avoid slivers
        ang = np.linspace(0, 2 * math.pi, k, endpoint=False) + rng.uniform(0, 2 * math.pi)
    if convex:
        rad = radius * rng.uniform(0.75, 1.0, k)
    else:  # star-shaped about the centre, hence simple; alternate in/out so it is clearly non-convex
        rad = radius * np.where(np.arange(k) % 2 == 0, rng.uniform(0.8, 1.0, k), rng.uniform(0.3, 0.6, k))
    pts = center + np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)
    if convex:
        hull = shapely.orient_polygons(shapely.convex_hull(shapely.polygons(pts)))
        pts = shapely.get_coordinates(shapely.get_exterior_ring(hull))[:-1]
    return _rnd(pts)


def _place_polygons(rng: np.random.Generator, region: shapely.Polygon, count: int, radius, nonconvex: float,
                    gap: float, avoid: list[shapely.Geometry] = (),
                    existing: list[shapely.Polygon] = ()) -> list[np.ndarray]:
    """Place ``count`` random polygons inside ``region``, at least ``gap`` from each other, from
    ``existing`` polygons and from the region's boundary, and clear of the ``avoid`` shapes."""
    inner = region.buffer(-gap)
    shapely.prepare(inner)
    ix0, iy0, ix1, iy1 = inner.bounds
    placed: list[np.ndarray] = []
    shapes = list(existing)
    avoid = np.asarray(avoid, dtype=object)
    xmin, ymin, xmax, ymax = region.bounds
    attempts = 0
    while len(placed) < count:
        attempts += 1
        if attempts > 300 * max(count, 1):
            raise GeneratorError(f"could place only {len(placed)} of {count} obstacles with gap {gap}; "
                                 "use fewer or smaller obstacles or a bigger workspace")
        R = rng.uniform(*radius)
        c = np.array([rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)])
        pts = _random_polygon(rng, c, R, convex=bool(rng.random() >= nonconvex))
        x, y = pts[:, 0], pts[:, 1]
        if x.min() < ix0 or x.max() > ix1 or y.min() < iy0 or y.max() > iy1:  # a vertex outside: not contained
            continue
        poly = shapely.polygons(pts)
        if not shapely.is_valid(poly) or not shapely.contains(inner, poly):
            continue
        if (shapely.distance(poly, shapes) < gap).any() or shapely.intersects(poly, avoid).any():
            continue
        placed.append(pts)
        shapes.append(poly)
    return placed


def _disc_regions(bounds, obstacles: list[np.ndarray], r: float) -> Callable[[np.ndarray, np.ndarray], bool]:
    """``same(P, Q)``: whether every disc P[i] can move to Q[i] (the conservative disc roadmap's
    verdict, without building it).

    The free space of a disc is the box shrunk by r minus the obstacles grown conservatively
    (:func:`scenarios.geometry.grow_radius`); two points are joined by a disc path exactly when
    they lie in one connected piece of it.  That equals the roadmap's finite shortest path when
    no grown obstacle reaches the shrunk box edge (the roadmap does not bend at such contact
    points), which holds where this is used: ``random_polygons`` keeps every obstacle more than
    a width from the box edge.
    """
    from ..geometry import EPS, QUAD_SEGS, grow_radius  # geometry imports scipy: only when a world is built

    x0, y0, x1, y1 = bounds
    box = shapely.box(x0 + r, y0 + r, x1 - r, y1 - r)
    rr = grow_radius(r, True)
    grown = shapely.union_all([shapely.Polygon(p).buffer(rr, quad_segs=QUAD_SEGS) for p in obstacles])
    if not grown.is_empty:
        grown = grown.buffer(-EPS, join_style="mitre")  # touching a grown obstacle is allowed, as in the roadmap
    pieces = list(shapely.get_parts(box.difference(grown)))
    for piece in pieces:
        shapely.prepare(piece)

    def piece_of(p: np.ndarray) -> int:
        hits = [i for i, piece in enumerate(pieces) if shapely.intersects_xy(piece, p[0], p[1])]
        return hits[0] if hits else -1

    def same(P: np.ndarray, Q: np.ndarray) -> bool:
        for p, q in zip(P, Q):
            i = piece_of(p)
            if i < 0 or i != piece_of(q):
                return False
        return True

    return same


def random_polygons(seed: int, links: int = 4, width: float | None = None, base: str = "mobile", *,
                    link_length: float = 0.9, size: tuple[float, float] = (12.0, 12.0), count: int = 12,
                    radius: tuple[float, float] = (0.6, 1.6), nonconvex: float = 0.5, gap: float = 0.8,
                    min_separation: float | None = None, nontrivial: bool = True,
                    name: str | None = None, tags: list[str] | None = None) -> Scenario:
    """A box of ``size`` with ``count`` random polygons (the paper's random polygonal worlds).

    Parameters
    ----------
    seed, links, width, base, link_length, name, tags
        The parameters every generator takes (:mod:`scenarios.generators`).
    size : (float, float)
        Width and height of the box.
    count : int
        Number of obstacles.
    radius : (float, float)
        (min, max) circumradius of an obstacle.
    nonconvex : float
        Probability that an obstacle is a non-convex star polygon (else convex).
    gap : float
        Minimum distance between any two obstacles and between obstacles and the box edge, i.e.
        the narrowest free gap of the world; ``gap <= 2.5 * width`` tags the scenario
        ``narrow_passage``, a sparse world (``count <= 4``, wide gaps) is tagged ``open``.
    min_separation : float, optional
        Minimum distance between start and goal base (default: 0.4 of the box diagonal; for a
        fixed base, the tips must be at least one chain length apart instead).
    nontrivial : bool
        Reject start/goal pairs whose direct linear motion is already valid.

    Returns
    -------
    Scenario

    Notes
    -----
    Start and goal are random valid states (relative joint angles within +-0.9 rad) whose key
    points the conservative disc roadmap connects pairwise.  With a fixed base (placed at least
    0.3 chain lengths from the box edge) they are moreover connected by a small certificate
    roadmap of valid motions (:func:`_fixed_base_pair`).

    Examples
    --------
    >>> s = random_polygons(1, links=1, size=(8.0, 8.0), count=3, gap=1.0)
    >>> s.name, len(s.obstacles), s.tags
    ('random_polygons_rod_s1', 3, ['open', 'random_polygons'])
    """
    params, rng, robot = _setup(dict(locals()))
    width = robot.width
    W, H = (float(v) for v in size)
    if not 0 < radius[0] <= radius[1]:
        raise GeneratorError("radius must be (min, max) with 0 < min <= max")
    if gap <= width:
        raise GeneratorError(f"gap {gap} must be wider than the width {width}")
    bounds = (0.0, 0.0, W, H)
    obstacles = _place_polygons(rng, shapely.box(*bounds), int(count), radius, float(nonconvex), float(gap))
    world = World(_draft("draft", bounds, obstacles, robot))
    chain = world.chain
    same_region = _disc_regions(bounds, obstacles, robot.radius)
    reach = chain.lengths.sum()
    sep = (0.4 * math.hypot(W, H) if min_separation is None else float(min_separation))
    margin = robot.radius + 1e-3
    start = goal = None
    for _ in range(MAX_TRIES):
        if base == "mobile":
            start = _sample_state(rng, world, (margin, margin, W - margin, H - margin))
            if start is None:
                continue
            goal = _sample_state(rng, world, (margin, margin, W - margin, H - margin),
                                 keep=lambda P, s=start: np.hypot(*(P[:, 0] - s[:2]).T) >= sep)
        else:
            b = _rnd([rng.uniform(reach * 0.3, W - reach * 0.3), rng.uniform(reach * 0.3, H - reach * 0.3)])
            far = reach if min_separation is None else float(min_separation)
            pair = _fixed_base_pair(rng, world, b, far, nontrivial)
            if pair is None:
                continue
            start, goal = pair
        if goal is None:
            continue
        if nontrivial and base == "mobile" and world.check_motion(start, goal):  # a fixed-base pair is not direct
            continue
        ps, pg = chain.keypoints(start)[0], chain.keypoints(goal)[0]
        if same_region(ps, pg):
            break
    else:
        raise GeneratorError("no connected valid start/goal pair found; the world may be too cluttered")
    tags_ = ["random_polygons"] + (["narrow_passage"] if gap <= NARROW_MAX_WIDTHS * width + 1e-12 else [])
    if count <= 4 and gap > NARROW_MAX_WIDTHS * width:
        tags_.append("open")
    kind = "non-convex and convex" if 0 < nonconvex < 1 else ("non-convex" if nonconvex >= 1 else "convex")
    desc = (f"{_chain_name(links)} arm, {base} base, among {count} random {kind} polygons "
            f"(narrowest gap {gap:g} = {gap / width:.2g} widths) in a {W:g} x {H:g} box")
    return _finish("random_polygons", seed, params, bounds, obstacles, robot, start, goal, tags_, desc, name, tags)
