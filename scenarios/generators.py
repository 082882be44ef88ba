"""Seeded scenario generators: random polygon worlds and five narrow-passage families.

Every generator is ``gen(seed, links=4, width=None, base="mobile", *, ...) -> Scenario`` and is
byte-for-byte reproducible: all randomness comes from ``numpy.random.default_rng(seed)``, every
coordinate and angle is rounded to :data:`DECIMALS` decimals *before* it is checked, and the
result is passed through :func:`scenarios.model.from_json`, so what a generator returns is
exactly what its file loads as.  ``provenance`` is ``{"generator", "seed", "params"}`` with
every argument but the seed, so ``GENERATORS[g](seed=s, **params)`` regenerates the scenario.

Robots follow the paper: ``links`` equal links (1 to 20) of length ``link_length`` and one
``width`` (1 link = rigid rod, 4 = 4R, 6 = 6R); the width defaults to the paper's 0.2, or to
the same proportion of shorter links (:func:`default_width`).  ``base="fixed"`` pins key point 0
at the start base.

Narrow passages (``door``, ``corridor``, ``zigzag``, ``bugtrap``, ``rooms``) have a free gap of ``gap`` (default
2.2 widths; accepted range ``width < gap <= 2.5 * width``).  Solvability is not left to
chance: each narrow generator builds a *certificate* motion through the narrow part -- the
chain following its leading key point along the passage's centre line ("follow the leader"),
or for a fixed base the last link sliding out of the passage while the rest of the arm keeps
its end on the passage axis -- and checks it densely with the judge's :class:`World`.  Only
the reconfiguration in the open rooms at either end is not certified (the rooms are sized to
several chain lengths so that it is easy); ``bugtrap`` certifies the whole motion from start to
goal.  ``random_polygons`` checks that the conservative disc free space connects every start
key point to its goal key point.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np
import shapely

from .geometry import EPS, QUAD_SEGS, disc_roadmap, grow_radius
from .model import Robot, Scenario, from_json
from .robot import PlanarChain, wrap_angle
from .world import World

DECIMALS = 4
NARROW_MAX_WIDTHS = 2.5  # "narrow" = free gap at most this many link widths
DEFAULT_GAP_WIDTHS = 2.2
MAX_TRIES = 400
MAX_LINKS = 20
DEFAULT_WIDTH = 0.2  # the paper's link width, for its links of 0.9
LINK_WIDTHS = 4.5  # a default-width link is this many widths long (0.9 / 0.2)


class GeneratorError(ValueError):
    """The parameters describe no valid scenario (e.g. too many obstacles for the box)."""


# ----------------------------------------------------------------------------- shared helpers


def _rnd(x) -> np.ndarray:
    # + 0.0 turns -0.0 into 0.0 so that files do not depend on the sign of a rounded zero
    return np.round(np.asarray(x, dtype=float), DECIMALS) + 0.0


def default_width(width: float | None, link_length: float) -> float:
    """The link width to use: ``width`` if given, else the paper's 0.2 for links of 0.9 and longer,
    and for shorter links the same proportion (a link 4.5 widths long), so long chains of short
    links stay thin enough to fold."""
    if width is not None:
        return width
    if not isinstance(link_length, (int, float)) or isinstance(link_length, bool) or not link_length > 0:
        raise GeneratorError(f"link_length must be a positive number, got {link_length!r}")
    return min(DEFAULT_WIDTH, float(_rnd(link_length / LINK_WIDTHS)))


def _robot(links: int, width: float, base: str, link_length: float) -> Robot:
    if not isinstance(links, (int, np.integer)) or not 1 <= links <= MAX_LINKS:
        raise GeneratorError(f"links must be an integer from 1 to {MAX_LINKS}, got {links!r}")
    if not width > 0 or not link_length > 0:
        raise GeneratorError("width and link_length must be positive")
    if base not in ("mobile", "fixed"):
        raise GeneratorError(f"base must be 'mobile' or 'fixed', got {base!r}")
    if link_length <= width:
        raise GeneratorError(f"link_length {link_length} must exceed the width {width}")
    return Robot(tuple([float(link_length)] * int(links)), float(width), base)


def _narrow_gap(gap: float | None, width: float) -> float:
    gap = DEFAULT_GAP_WIDTHS * width if gap is None else float(gap)
    if not width < gap <= NARROW_MAX_WIDTHS * width + 1e-12:
        raise GeneratorError(f"gap {gap} must be wider than the width {width} and at most "
                             f"{NARROW_MAX_WIDTHS} widths ({NARROW_MAX_WIDTHS * width:g})")
    return gap


def _narrow_setup(kind: str, args: dict[str, Any], gap_name: str = "gap"):
    """The common start of a narrow-passage generator, from its ``locals()``: provenance params
    (with the width resolved first, so they record the width used), the seeded RNG, the robot and
    the checked gap.  A fixed base needs 3 links: the arm threads the passage with its last link."""
    args["width"] = default_width(args["width"], args["link_length"])
    params = _params(args)
    robot = _robot(args["links"], args["width"], args["base"], args["link_length"])
    gap = _narrow_gap(args[gap_name], robot.width)
    if args["base"] == "fixed" and args["links"] < 3:
        raise GeneratorError(f"a fixed-base {kind} task needs at least 3 links (the arm must thread the passage)")
    return params, np.random.default_rng(args["seed"]), robot, gap


def _chain_name(links: int) -> str:
    return "rod" if links == 1 else f"{links}r"


def _draft(name, bounds, obstacles, robot, start=None, goal=None) -> Scenario:
    """A scenario shell used for collision checks while the generator is still building it."""
    dof = robot.dof
    s = np.zeros(dof) if start is None else start
    g = np.zeros(dof) if goal is None else goal
    return Scenario(name, tuple(float(b) for b in bounds), [_rnd(p) for p in obstacles], robot, s, g)


def _finish(generator: str, seed: int, params: dict[str, Any], name: str, bounds, obstacles, robot: Robot,
            start: np.ndarray, goal: np.ndarray, tags: list[str], description: str) -> Scenario:
    scenario = Scenario(name, tuple(float(b) for b in bounds), [_rnd(p) for p in obstacles], robot, _rnd(start),
                        _rnd(goal), sorted(set(tags)), description,
                        {"generator": generator, "seed": int(seed), "params": params})
    # through the file parser: polygons, bounds and both end states are validated exactly as on load
    return from_json(scenario.to_json())


def _params(locals_: dict[str, Any], drop=("seed",)) -> dict[str, Any]:
    out = {}
    for k, v in locals_.items():
        if k in drop or k.startswith("_") or (k in ("name", "tags") and v is None):
            continue
        out[k] = list(v) if isinstance(v, tuple) else v
    return out


def _headings_to_q(base: np.ndarray, headings: np.ndarray) -> np.ndarray:
    """Configuration from absolute link headings (a1 absolute, the rest relative, wrapped)."""
    h = np.asarray(headings, dtype=float)
    rel = np.r_[wrap_angle(h[0]), wrap_angle(np.diff(h))]
    return np.r_[base, rel]


def _sample_state(rng: np.random.Generator, world: World, base_box, keep: Callable[[np.ndarray], np.ndarray] | None = None,
                  bend: float = 0.9, batch: int = 256, tries: int = 60) -> np.ndarray | None:
    """A random valid configuration with its base in ``base_box`` (a point for a fixed base).

    Relative joint angles are uniform in [-bend, bend] (moderately bent arms, as in the paper's
    figures); ``keep(P)`` filters by key points ``(N, n+1, 2)``.  Rounded before checking.
    """
    n = world.chain.n
    x0, y0, x1, y1 = base_box
    for _ in range(tries):
        Q = np.empty((batch, 2 + n))
        Q[:, 0] = rng.uniform(x0, x1, batch) if x1 > x0 else x0
        Q[:, 1] = rng.uniform(y0, y1, batch) if y1 > y0 else y0
        Q[:, 2] = rng.uniform(-math.pi, math.pi, batch)
        Q[:, 3:] = rng.uniform(-bend, bend, (batch, n - 1))
        Q = _rnd(Q)
        ok = np.ones(batch, dtype=bool) if keep is None else keep(world.chain.keypoints(Q))
        idx = np.flatnonzero(ok)
        if len(idx):
            valid = world.is_valid_batch(Q[idx])
            if valid.any():
                return Q[idx[np.flatnonzero(valid)[0]]]
    return None


def _norms(V: np.ndarray) -> np.ndarray:
    """Row norms of ``(N, 2)`` vectors, bit-equal to ``np.linalg.norm`` of each row on its own
    (that one is a BLAS dot product, which rounds differently from ``sqrt(x*x + y*y)``)."""
    V = np.ascontiguousarray(V)
    return np.sqrt(np.vecdot(V, V))


def _chord_points(G: np.ndarray, i: np.ndarray, origin: np.ndarray, L: float, window: int, spacing: float):
    """For leaders at grid indices ``i`` with the previous key point at ``origin`` (``(m, 2)``): the
    point of the grid polyline behind ``i`` at chord distance ``L`` from ``origin`` and the grid index
    before it, or ``ok`` False where there is none.

    The crossing is the last grid point at chord >= L within ``window`` points behind ``i`` (chord <=
    arc, so it is usually there), else within the whole prefix; it is linearly refined towards its
    successor, then put at exactly chord L.  Grid points are at most ``spacing`` apart, so the k-th
    point behind ``i`` is within ``|G[i] - origin| + k * spacing`` of the origin: the search starts
    where that bound reaches L and scans a short block of offsets at a time.
    """
    m = len(i)
    rows = np.arange(m)

    def chord(index):  # == np.linalg.norm(G[index] - origin, axis=-1), the same operations
        diff = G[np.maximum(index, 0)] - (origin if index.ndim == 1 else origin[:, None, :])
        return np.sqrt(diff[..., 0] * diff[..., 0] + diff[..., 1] * diff[..., 1])

    first = np.clip(np.floor((L - chord(i)) / spacing).astype(int) - 2, 0, window + 1)  # no hit before
    back = np.full(m, -1)
    todo = rows
    block = 32
    while len(todo):
        offsets = first[todo, None] + np.arange(block)[None, :]
        idx = i[todo, None] - offsets
        diff = G[np.maximum(idx, 0)] - origin[todo, None, :]
        d = np.sqrt(diff[..., 0] * diff[..., 0] + diff[..., 1] * diff[..., 1])
        hit = (d >= L) & (idx >= 0) & (offsets <= window)
        found = hit.any(axis=1)
        back[todo[found]] = offsets[found, hit[found].argmax(axis=1)]
        first[todo] += block
        todo = todo[~found & (first[todo] <= window) & (first[todo] <= i[todo])]
        block *= 4
    ok = back >= 0
    for k in np.flatnonzero(~ok & (i - window > 0)):  # rare: the crossing lies further back
        far = np.flatnonzero(np.linalg.norm(G[: i[k] + 1] - origin[k], axis=1)[::-1] >= L)
        if len(far):
            ok[k], back[k] = True, far[0]
    back = np.maximum(back, 0)
    j = i - back
    dj, dj1 = chord(j), chord(np.minimum(j + 1, i))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(dj == dj1, 0.0, np.clip((dj - L) / (dj - dj1), 0, 1))
    p = G[j] + t[:, None] * (G[np.minimum(j + 1, i)] - G[j])
    p = origin + (p - origin) * (L / np.maximum(_norms(p - origin), 1e-12))[:, None]
    return p, j, ok


def follow_the_leader(chain: PlanarChain, polyline: np.ndarray, step: float | None = None,
                      lead: str = "tip") -> np.ndarray:
    """States of the chain sliding along ``polyline`` with every key point on it.

    The leading key point (the tip, or key point 0 with ``lead="base"``) moves along the
    polyline in steps of ``step`` (default delta); each following key point is the point of
    the polyline behind the previous one at chord distance equal to the link length.  The first
    state has the whole chain on the polyline's start; the last has the leader at its end.
    """
    pts = np.asarray(polyline, dtype=float)
    seg = np.diff(pts, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    arc = np.r_[0.0, np.cumsum(seg_len)]
    h = 0.002  # fine resampling of the polyline; chords are found on this grid then refined
    s_grid = np.arange(0.0, arc[-1] + h / 2, h)
    G = np.c_[np.interp(s_grid, arc, pts[:, 0]), np.interp(s_grid, arc, pts[:, 1])]
    lengths = chain.lengths if lead == "base" else chain.lengths[::-1]
    need = float(np.sum(lengths))
    step = chain.delta if step is None else step
    window_links = 3
    lead_idx = np.unique(np.r_[np.arange(int(round(need / h)), len(G), max(1, int(step / h))), len(G) - 1])
    # the largest distance between neighbouring grid points (h up to rounding), bounding chords by arcs
    spacing = max(h, float(np.max(_norms(np.diff(G, axis=0)), initial=0.0))) * (1 + 1e-9)
    states = []
    for chunk in np.array_split(lead_idx, max(1, len(lead_idx) // 256)):  # all leaders at once, in chunks
        P = np.empty((len(chunk), len(lengths) + 1, 2))
        P[:, 0] = G[chunk]
        i, alive = chunk, np.ones(len(chunk), dtype=bool)
        for k, L in enumerate(lengths):
            P[:, k + 1], i, ok = _chord_points(G, i, P[:, k], L, int(window_links * L / h), spacing)
            alive &= ok
        states.append(P[alive])
    K = np.concatenate(states)
    if not len(K):
        return chain.unwrap_path(chain.from_keypoints(np.asarray([])))
    return chain.unwrap_path(chain.from_keypoints(K if lead == "base" else K[:, ::-1]))


def _certified(world: World, states: np.ndarray) -> bool:
    """Whether the piecewise-linear motion through ``states`` is valid at the judge's resolution."""
    return bool(np.all(world.is_valid_batch(world.chain.densify(states))))


def _side(P: np.ndarray, origin, axis, lo: float = -np.inf, hi: float = np.inf) -> np.ndarray:
    """Mask of key-point sets whose every point has its projection on ``axis`` in (lo, hi)."""
    proj = (P - np.asarray(origin)) @ np.asarray(axis)
    return np.all((proj > lo) & (proj < hi), axis=1)


def _two_link(a: np.ndarray, target: np.ndarray, L: float, elbow: float) -> tuple[float, float] | None:
    """Headings of two links of length L from a to target (elbow = +-1), or None if unreachable."""
    v = target - a
    d = float(np.hypot(*v))
    if d >= 2 * L - 1e-9 or d < 1e-9:
        return None
    beta = math.atan2(v[1], v[0])
    alpha = math.acos(d / (2 * L))
    return beta + elbow * alpha, beta - elbow * alpha


def _threaded_fixed(rng: np.random.Generator, world: World, mouth: np.ndarray, axis: np.ndarray,
                    far_side: Callable[[np.ndarray], np.ndarray]) -> tuple[np.ndarray, np.ndarray] | None:
    """Fixed-base task: the goal threads the last link through a narrow mouth along ``axis``.

    The base sits on the near side.  The goal's joint n-1 lies on the axis just before the mouth
    with the last link along the axis; the certificate slides that joint back along the axis by
    a link length (first n-3 angles frozen, the last two links of the rest solved in closed form,
    same elbow) so that the last link leaves the passage.  The start is a random state with
    every key point on the near side.  Returns ``(start, goal)`` or None.
    """
    chain = world.chain
    n, L, r = chain.n, float(chain.lengths[0]), chain.radius
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    perp = np.array([-axis[1], axis[0]])
    J = mouth - axis * (r + 0.1)
    reach = (n - 1) * L
    for _ in range(MAX_TRIES):
        d = rng.uniform(0.45, 0.8) * reach
        psi = rng.uniform(-1.0, 1.0)
        B = _rnd(J - axis * d * math.cos(psi) + perp * d * math.sin(psi))
        prefix = np.cumsum(np.r_[rng.uniform(-math.pi, math.pi), rng.uniform(-0.9, 0.9, max(n - 4, 0))])[: n - 3]
        a = B + np.sum(L * np.c_[np.cos(prefix), np.sin(prefix)], axis=0) if n > 3 else B
        elbow = rng.choice([-1.0, 1.0])
        slide = np.linspace(0.0, L + r + 0.15, 40)
        Q = []
        for s in slide:
            hs = _two_link(a, J - axis * s, L, elbow)
            if hs is None:
                break
            Q.append(_headings_to_q(B, np.r_[prefix, hs, math.atan2(axis[1], axis[0])]))
        if len(Q) < len(slide):
            continue
        Q = chain.unwrap_path(_rnd(np.asarray(Q)))
        if not _certified(world, Q):
            continue
        start = _sample_state(rng, world, (B[0], B[1], B[0], B[1]), keep=far_side, tries=20)
        if start is None:
            continue
        return start, Q[0]
    return None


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


# ----------------------------------------------------------------------------- random polygons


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
                    gap: float, avoid: list[shapely.Geometry] = (), existing: list[shapely.Polygon] = ()) -> list[np.ndarray]:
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

    * ``radius``: (min, max) circumradius of an obstacle.
    * ``nonconvex``: probability that an obstacle is a non-convex star polygon (else convex).
    * ``gap``: minimum distance between any two obstacles and between obstacles and the box
      edge, i.e. the narrowest free gap of the world; ``gap <= 2.5 * width`` tags the scenario
      ``narrow_passage``, a sparse world (``count <= 4``, wide gaps) is tagged ``open``.
    * ``min_separation``: minimum distance between start and goal base (default: 0.4 of the box
      diagonal; for a fixed base, the tips must be at least one chain length apart instead).
    * ``nontrivial``: reject start/goal pairs whose direct linear motion is already valid.

    Start and goal are random valid states (relative joint angles within +-0.9 rad) whose key
    points the conservative disc roadmap connects pairwise.  With a fixed base (placed at least
    0.3 chain lengths from the box edge) they are moreover connected by a small certificate
    roadmap of valid motions (:func:`_fixed_base_pair`).
    """
    width = default_width(width, link_length)  # before _params: provenance records the width used
    params = _params(dict(locals()))
    rng = np.random.default_rng(seed)
    robot = _robot(links, width, base, link_length)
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
    if base == "fixed":
        tags_.append("fixed_base")
    kind = "non-convex and convex" if 0 < nonconvex < 1 else ("non-convex" if nonconvex >= 1 else "convex")
    desc = (f"{_chain_name(links)} arm, {base} base, among {count} random {kind} polygons "
            f"(narrowest gap {gap:g} = {gap / width:.2g} widths) in a {W:g} x {H:g} box")
    return _finish("random_polygons", seed, params, name or f"random_polygons_{_chain_name(links)}_s{seed}", bounds,
                   obstacles, robot, start, goal, tags_ + list(tags or []), desc)


# ----------------------------------------------------------------------------- door


def door(seed: int, links: int = 4, width: float | None = None, base: str = "mobile", *, link_length: float = 0.9,
         gap: float | None = None, thickness: float = 0.3, size: tuple[float, float] | None = None,
         name: str | None = None, tags: list[str] | None = None) -> Scenario:
    """Two rooms split by a wall across the box, joined by one door of width ``gap``.

    * ``gap``: free width of the door (default 2.2 widths; narrow: ``width < gap <= 2.5 width``).
      Wider doors are accepted with ``gap > 2.5 width`` (tagged ``open`` instead of
      ``narrow_passage``) for easy smoke tests.
    * ``thickness``: wall thickness; ``size``: box (default: rooms 1.3 chain lengths wide).

    Mobile base: start in the left room, goal in the right room; certificate = the straight
    chain sliding through the door.  Fixed base (>= 3 links): the goal reaches through the door
    with the last link.
    """
    width = default_width(width, link_length)  # before _params: provenance records the width used
    params = _params(dict(locals()))
    rng = np.random.default_rng(seed)
    robot = _robot(links, width, base, link_length)
    if gap is not None and float(gap) > NARROW_MAX_WIDTHS * width:
        gap = float(gap)  # an easy, wide door
    else:
        gap = _narrow_gap(gap, width)
    if base == "fixed" and links < 3:
        raise GeneratorError("a fixed-base door task needs at least 3 links (the arm must thread the door)")
    C = links * link_length
    if size is None:
        room = max(4.0, 1.3 * C)
        size = (round(2 * room + thickness, 1), round(max(6.0, 1.6 * C), 1))
    W, H = (float(v) for v in size)
    bounds = (0.0, 0.0, W, H)
    xw = W / 2
    yd = float(_rnd(rng.uniform(0.3 * H, 0.7 * H)))
    x0, x1 = xw - thickness / 2, xw + thickness / 2
    obstacles = [np.array([[x0, 0.0], [x1, 0.0], [x1, yd - gap / 2], [x0, yd - gap / 2]]),
                 np.array([[x0, yd + gap / 2], [x1, yd + gap / 2], [x1, H], [x0, H]])]
    world = World(_draft("draft", bounds, obstacles, robot))
    r = robot.radius
    left = lambda P: np.all(P[..., 0] < x0 - r - 0.05, axis=-1)  # noqa: E731
    right = lambda P: np.all(P[..., 0] > x1 + r + 0.05, axis=-1)  # noqa: E731
    if base == "mobile":
        line = np.array([[x0 - C - r - 0.3, yd], [x1 + C + r + 0.3, yd]])
        if not _certified(world, follow_the_leader(world.chain, line)):
            raise GeneratorError("no straight motion through the door; widen the gap or the box")
        m = r + 1e-3
        start = _sample_state(rng, world, (m, m, x0 - m, H - m), keep=left)
        goal = _sample_state(rng, world, (x1 + m, m, W - m, H - m), keep=right)
        if start is None or goal is None:
            raise GeneratorError("no valid start or goal in the rooms")
    else:
        pair = _threaded_fixed(rng, world, np.array([x0, yd]), np.array([1.0, 0.0]), left)
        if pair is None:
            raise GeneratorError("no fixed-base reach through the door found")
        start, goal = pair
    narrow = gap <= NARROW_MAX_WIDTHS * width + 1e-12
    tags_ = ["door", "narrow_passage" if narrow else "open"] + (["fixed_base"] if base == "fixed" else [])
    what = "reaches through" if base == "fixed" else "passes"
    desc = (f"{_chain_name(links)} arm, {base} base, {what} a door {gap:g} wide "
            f"({gap / width:.2g} widths) in a wall {thickness:g} thick")
    return _finish("door", seed, params, name or f"door_{_chain_name(links)}_s{seed}", bounds, obstacles, robot,
                   start, goal, tags_ + list(tags or []), desc)


# ----------------------------------------------------------------------------- corridor (paper Fig. env1)


def _block(rng: np.random.Generator, x0: float, x1: float, y_edge: float, depth: tuple[float, float], up: bool,
           H: float) -> np.ndarray:
    """A quadrilateral with one exact horizontal edge at ``y_edge`` (the corridor side) from x0
    to x1 and a randomly slanted far edge ``depth`` away (clipped to the box)."""
    s = 1.0 if up else -1.0
    d0, d1 = rng.uniform(*depth, 2)
    far0 = float(np.clip(y_edge + s * d0, 0.0, H))
    far1 = float(np.clip(y_edge + s * d1, 0.0, H))
    pts = [[x0, y_edge], [x1, y_edge], [x1, far1], [x0, far0]]
    return _rnd(pts)


def corridor(seed: int, links: int = 4, width: float | None = None, base: str = "mobile", *, link_length: float = 0.9,
             gap: float | None = None, clutter: int = 2, clutter_gap: float | None = None,
             size: tuple[float, float] | None = None, name: str | None = None,
             tags: list[str] | None = None) -> Scenario:
    """The paper's Fig. env1: the arm starts inside a long dead-end corridor and must reach the
    lower right corner with its orientation reversed.

    Layout: a corridor of width ``gap`` along the upper left, closed by the left wall and open to
    the right; a slot of width ``gap`` along the bottom edge in the lower right, open to the
    left, closed by the right wall; ``clutter`` random polygons in between, at least
    ``clutter_gap`` (default 3 widths) from everything.  The start lies straight in the corridor
    with key point 0 at the mouth, so the arm leaves leading with key point 0; the goal lies
    straight in the slot with key point 0 at the slot's mouth, so the arm must enter tip first:
    it has to turn around in the open middle.  Certificates: sliding out of the corridor and
    into the slot; the disc roadmap connects the middle.

    Fixed base (>= 3 links): the base stands in the open middle and the goal threads the last
    link into the corridor (no reversal).
    """
    params, rng, robot, gap = _narrow_setup("corridor", dict(locals()), "gap")
    width = robot.width
    r = robot.radius
    C = links * link_length
    Lc = C + 2 * r + 0.6  # corridor length: holds the whole chain
    Ls = C + 2 * r + 0.4  # goal slot length
    if size is None:
        size = (round(max(12.0, Lc + Ls + max(3.0, C)), 1), round(max(9.0, 2.3 * C), 1))
    W, H = (float(v) for v in size)
    bounds = (0.0, 0.0, W, H)
    yc = float(_rnd(H - rng.uniform(1.4, 2.0)))
    cg = 3 * width if clutter_gap is None else float(clutter_gap)
    obstacles = [
        _block(rng, 0.0, Lc, yc + gap / 2, (0.8, 1.4), True, H),
        _block(rng, 0.0, Lc, yc - gap / 2, (1.0, 1.6), False, H),
        _block(rng, W - Ls, W, gap, (0.8, 1.3), True, H),
    ]
    # keep the approach lanes in front of both mouths and a turning area free of clutter
    lane_out = shapely.box(Lc - 0.1, yc - gap / 2 - 0.6, Lc + C + 1.0, yc + gap / 2 + 0.6)
    lane_in = shapely.box(W - Ls - C - 1.0, 0.0, W - Ls + 0.1, gap + 0.6)
    turn = shapely.Point(W / 2, H / 2).buffer(0.55 * C + 0.3)
    middle = shapely.box(0.0, 0.0, W, H)
    blocks = [shapely.Polygon(p) for p in obstacles]
    obstacles += _place_polygons(rng, middle, int(clutter), (0.4, 0.9), 0.5, cg, avoid=[lane_out, lane_in, turn],
                                 existing=blocks)
    draft = _draft("draft", bounds, obstacles, robot)
    world = World(draft)
    chain = world.chain
    q_out = q_in = None
    if base == "mobile":
        # start: straight, heading pi (tip towards the dead end), key point 0 just inside the mouth
        start = _rnd(np.r_[Lc - r - 0.1, yc, math.pi, np.zeros(links - 1)])
        out = start.copy()
        out[0] += C + r + 0.4
        goal = _rnd(np.r_[W - r - 0.15 - C, gap / 2, 0.0, np.zeros(links - 1)])
        q_in = goal.copy()
        q_in[0] -= C + r + 0.4
        q_out = out
        if not (_certified(world, np.vstack([start, out])) and _certified(world, np.vstack([q_in, goal]))):
            raise GeneratorError("the corridor or the slot cannot be traversed; widen the gap")
        roadmap = disc_roadmap(draft, conservative=True)
        a, b = chain.keypoints(q_out)[0], chain.keypoints(q_in)[0]
        if not all(math.isfinite(roadmap.shortest_path(p, q)[0]) for p in a for q in b[:1]):
            raise GeneratorError("clutter disconnects the corridor from the goal slot")
    else:
        below = lambda P: ~np.any((P[..., 0] < Lc + r + 0.05) & (P[..., 1] > yc - gap / 2 - 0.2), axis=-1)  # noqa: E731
        pair = _threaded_fixed(rng, world, np.array([Lc, yc]), np.array([-1.0, 0.0]), below)
        if pair is None:
            raise GeneratorError("no fixed-base reach into the corridor found")
        start, goal = pair
    tags_ = ["corridor", "narrow_passage"] + (["fixed_base"] if base == "fixed" else ["reversal"])
    if base == "mobile":
        desc = (f"paper Fig. env1: {_chain_name(links)} arm, mobile base, starts in a dead-end corridor "
                f"{gap:g} wide ({gap / width:.2g} widths); the goal in the lower right slot needs the arm reversed")
    else:
        desc = f"{_chain_name(links)} arm, fixed base, reaches into a dead-end corridor {gap:g} wide"
    return _finish("corridor", seed, params, name or f"corridor_{_chain_name(links)}_s{seed}", bounds, obstacles,
                   robot, start, goal, tags_ + list(tags or []), desc)


# ----------------------------------------------------------------------------- zigzag


def _s_curve(start: np.ndarray, turns_deg: list[float], radius: float, straights: np.ndarray,
             lead: float, step_deg: float = 10.0) -> np.ndarray:
    """Centre line: a straight ``lead``, then arcs of ``radius`` turning by ``turns_deg`` (positive
    = left), separated by ``straights``, then a straight ``lead``; arcs as polylines of at most
    ``step_deg`` per vertex."""
    p = np.asarray(start, dtype=float)
    h = 0.0
    pts = [p, p + lead * np.array([1.0, 0.0])]
    for k, turn in enumerate(turns_deg):
        t = math.radians(turn)
        m = max(1, int(math.ceil(abs(turn) / step_deg)))
        c = pts[-1] + radius * np.array([-math.sin(h), math.cos(h)]) * np.sign(t)  # arc centre
        for i in range(1, m + 1):
            a = h + t * i / m
            pts.append(c - radius * np.array([-math.sin(a), math.cos(a)]) * np.sign(t))
        h += t
        length = straights[k] if k < len(straights) else lead
        pts.append(pts[-1] + length * np.array([math.cos(h), math.sin(h)]))
    return np.asarray(pts)


def zigzag(seed: int, links: int = 4, width: float | None = None, base: str = "mobile", *, link_length: float = 0.9,
           gap: float | None = None, bends: int = 3, turn: float = 60.0, bend_radius: float | None = None,
           room: float | None = None, name: str | None = None, tags: list[str] | None = None) -> Scenario:
    """An S-shaped channel of width ``gap`` between two rooms.

    * ``bends``: number of arcs; the first and the last turn by ``turn`` degrees (0 < turn <= 90),
      the ones between by ``2 * turn``, alternating left and right (the first side is random),
      so the channel enters and leaves horizontally: 2 bends make a step, 3 a zigzag.
    * ``bend_radius``: radius of the arcs (default 1.5 link lengths: a link's chord must fit the
      channel's curvature); straight pieces between arcs are 1.2-2.2 link lengths (random).
    * ``room``: width of each end room (default 1.2 chain lengths, at least 3).

    The channel is cut out of obstacles above and below it that touch the box edges.
    Certificate: follow-the-leader through the whole channel, tip first (a too sharp
    ``bend_radius`` for the gap raises :class:`GeneratorError`).  Fixed base (>= 3 links): the goal
    threads the last link into the channel.
    """
    params, rng, robot, gap = _narrow_setup("zigzag", dict(locals()), "gap")
    width = robot.width
    if bends < 1 or not 0 < turn <= 90:
        raise GeneratorError("zigzag needs bends >= 1 and 0 < turn <= 90 degrees")
    r = robot.radius
    C = links * link_length
    R = 1.5 * link_length if bend_radius is None else float(bend_radius)
    room = max(3.0, 1.2 * C) if room is None else float(room)
    side = 1.0 if rng.random() < 0.5 else -1.0
    turns = [turn if k in (0, bends - 1) else 2 * turn for k in range(bends)] if bends > 1 else [turn]
    turns = [side * t * (1 if k % 2 == 0 else -1) for k, t in enumerate(turns)]
    straights = rng.uniform(1.2, 2.2, max(bends - 1, 0)) * link_length
    centre = _s_curve(np.zeros(2), turns, R, straights, lead=0.4)
    lo, hi = centre[:, 1].min(), centre[:, 1].max()
    margin = max(1.2, 0.4 * C)  # obstacle depth above and below the channel
    H = max(6.0, math.ceil(10 * (hi - lo + gap + 2 * margin)) / 10)
    W = math.ceil(10 * (2 * room + centre[-1, 0])) / 10
    bounds = (0.0, 0.0, W, H)
    y0 = float(_rnd(rng.uniform(margin + gap / 2, H - margin - gap / 2 - (hi - lo)) - lo))
    centre = _rnd(centre + np.array([room, y0]))
    # flat caps extended into both rooms, so the two obstacles end exactly at the room walls
    ext = np.vstack([centre[0] - [1.0, 0.0], centre[1:-1], centre[-1] + [1.0, 0.0]])
    channel = shapely.LineString(ext).buffer(gap / 2, cap_style="flat", join_style="mitre", mitre_limit=10.0)
    middle = shapely.box(room, 0.0, W - room, H)
    pieces = [p for p in shapely.get_parts(shapely.difference(middle, channel)) if p.area > 1e-9]
    obstacles = []
    for p in sorted(pieces, key=lambda p: -p.centroid.y):
        p = shapely.orient_polygons(shapely.simplify(p, 1e-6))
        if len(p.interiors):
            raise GeneratorError("the channel leaves an enclosed pocket; change turn or bends")
        obstacles.append(np.asarray(p.exterior.coords)[:-1])
    draft = _draft("draft", bounds, obstacles, robot)
    world = World(draft)
    line = np.vstack([centre[0] - [C + r + 0.3, 0.0], centre[1:-1], centre[-1] + [C + r + 0.3, 0.0]])
    left = lambda P: np.all(P[..., 0] < room - r - 0.05, axis=-1)  # noqa: E731
    right = lambda P: np.all(P[..., 0] > W - room + r + 0.05, axis=-1)  # noqa: E731
    if base == "mobile":
        if not _certified(world, follow_the_leader(world.chain, line)):
            raise GeneratorError(f"links of {link_length:g} cannot follow bends of radius {R:g} in a channel "
                                 f"{gap:g} wide; raise bend_radius or gap")
        m = r + 1e-3
        start = _sample_state(rng, world, (m, m, room - m, H - m), keep=left)
        goal = _sample_state(rng, world, (W - room + m, m, W - m, H - m), keep=right)
        if start is None or goal is None:
            raise GeneratorError("no valid start or goal in the rooms")
    else:
        pair = _threaded_fixed(rng, world, centre[0], np.array([1.0, 0.0]), left)
        if pair is None:
            raise GeneratorError("no fixed-base reach into the channel found")
        start, goal = pair
    tags_ = ["zigzag", "narrow_passage"] + (["fixed_base"] if base == "fixed" else [])
    desc = (f"{_chain_name(links)} arm, {base} base, through an S-shaped channel with {bends} bends of radius "
            f"{R:g}, {gap:g} wide ({gap / width:.2g} widths)")
    return _finish("zigzag", seed, params, name or f"zigzag_{_chain_name(links)}_s{seed}", bounds, obstacles, robot,
                   start, goal, tags_ + list(tags or []), desc)


# ----------------------------------------------------------------------------- bugtrap


def _clearance(link_length: float, r: float) -> float:
    """Distance from a wall at which a chain following a polyline can turn a right angle: a link's
    chord cuts the corner by at most about a third of a link length."""
    return 0.5 * link_length + r + 0.25


def _polygon_pieces(shape: shapely.Geometry, what: str) -> list[np.ndarray]:
    """The simple polygons of a shapely (multi)polygon, rounded; holes raise :class:`GeneratorError`."""
    out = []
    for p in shapely.get_parts(shape):
        if p.area <= 1e-9:
            continue
        p = shapely.orient_polygons(shapely.simplify(p, 1e-6))
        if len(p.interiors):
            raise GeneratorError(f"the {what} encloses a pocket")
        out.append(_rnd(np.asarray(p.exterior.coords)[:-1]))
    return out


def bugtrap(seed: int, links: int = 4, width: float | None = None, base: str = "mobile", *, link_length: float = 0.9,
            mouth: float | None = None, thickness: float = 0.3, name: str | None = None,
            tags: list[str] | None = None) -> Scenario:
    """The arm starts inside a C-shaped trap and must get out through its mouth and round the back.

    The trap is one non-convex polygon: a rectangular cavity of random proportions (long enough
    for the whole chain) walled ``thickness`` thick on all sides, with a mouth ``mouth`` wide
    (default 2.2 widths; narrow: ``width < mouth <= 2.5 width``) in the wall on the right.  Its
    convex hull, the outer rectangle, encloses the start.  The goal lies behind the trap, on the
    side away from the mouth, so moving straight towards it leads into the back wall.

    Mobile base: the start is the chain lying straight on a random slanted line in the cavity, and the
    certificate is the whole motion: follow-the-leader, tip first, out of the cavity, through the
    mouth, round the trap (above or below, at random) to the goal behind it, checked densely.
    Fixed base (>= 3 links): the base stands in the cavity and the goal threads the last link out
    through the mouth.
    """
    params, rng, robot, mouth = _narrow_setup("bugtrap", dict(locals()), "mouth")
    width = robot.width
    if not thickness > 0:
        raise GeneratorError("thickness must be positive")
    r, L, t = robot.radius, float(link_length), float(thickness)
    C = links * L
    o = _clearance(L, r)  # route distance from the trap's outer walls
    exit_len = max(o, L + r + 0.3)  # straight out of the mouth before the route turns
    inner_w = C + 2 * r + 0.3 + 0.5 * L + rng.uniform(0.0, 0.5)
    inner_h = max(2 * (r + 0.2) + mouth, inner_w * rng.uniform(0.55, 0.9))
    X0, Y0 = 2 * o, 2 * o
    X1, Y1 = float(_rnd(X0 + inner_w + 2 * t)), float(_rnd(Y0 + inner_h + 2 * t))
    W, H = float(_rnd(X1 + exit_len + o)), float(_rnd(Y1 + 2 * o))
    ym = float(_rnd(rng.uniform(Y0 + t + r + 0.2 + mouth / 2, Y1 - t - r - 0.2 - mouth / 2)))
    lo, hi = ym - mouth / 2, ym + mouth / 2
    trap = np.array([[X1, hi], [X1, Y1], [X0, Y1], [X0, Y0], [X1, Y0], [X1, lo], [X1 - t, lo], [X1 - t, Y0 + t],
                     [X0 + t, Y0 + t], [X0 + t, Y1 - t], [X1 - t, Y1 - t], [X1 - t, hi]])
    bounds = (0.0, 0.0, W, H)
    world = World(_draft("draft", bounds, [trap], robot))
    cavity = shapely.box(X0 + t, Y0 + t, X1 - t, Y1 - t)
    inside = lambda P: shapely.contains_xy(cavity.buffer(-r - 0.02), P[..., 0], P[..., 1]).all(axis=-1)  # noqa: E731
    if base == "mobile":
        tail = np.array([X0 + t + r + 0.1, rng.uniform(Y0 + t + r + 0.15, Y1 - t - r - 0.15)])
        bend = np.array([X1 - t - 0.5 * L, ym])
        up = rng.random() < 0.5
        yr = Y1 + o if up else Y0 - o
        route = np.array([tail, bend, [X1 + exit_len, ym], [X1 + exit_len, yr], [X0 - o, yr], [X0 - o, ym]])
        states = follow_the_leader(world.chain, _rnd(route))
        if not len(states) or not _certified(world, states):
            raise GeneratorError("the chain cannot slide out of the trap and round it; widen the mouth")
        start, goal = states[0], states[-1]
        if not inside(world.chain.keypoints(start)[None])[0]:
            raise GeneratorError("the start does not fit inside the trap")
    else:
        pair = _threaded_fixed(rng, world, np.array([X1 - t, ym]), np.array([1.0, 0.0]), inside)
        if pair is None:
            raise GeneratorError("no fixed-base reach out of the trap found")
        start, goal = pair
    hull = shapely.Polygon(trap).convex_hull
    if not shapely.contains_xy(hull, *world.chain.keypoints(_rnd(start)).T).all():
        raise GeneratorError("the trap's convex hull does not enclose the start")
    narrow = mouth <= NARROW_MAX_WIDTHS * width + 1e-12
    tags_ = ["bugtrap", "nonconvex", "narrow_passage" if narrow else "open"] + (["fixed_base"] if base == "fixed" else [])
    what = "reaches out of" if base == "fixed" else "escapes"
    desc = (f"{_chain_name(links)} arm, {base} base, {what} a C-shaped trap through a mouth {mouth:g} wide "
            f"({mouth / width:.2g} widths)" + ("" if base == "fixed" else "; the goal is behind the trap"))
    return _finish("bugtrap", seed, params, name or f"bugtrap_{_chain_name(links)}_s{seed}", bounds, [trap], robot,
                   start, goal, tags_ + list(tags or []), desc)


# ----------------------------------------------------------------------------- rooms


def rooms(seed: int, links: int = 4, width: float | None = None, base: str = "mobile", *, link_length: float = 0.9,
          gap: float | None = None, per_side: int = 3, thickness: float = 0.3, name: str | None = None,
          tags: list[str] | None = None) -> Scenario:
    """A floor plan: rooms along the bottom and the top of the box, a hall between them.

    Each side has ``per_side`` rooms (2-5) with a spacing between neighbours.  The end rooms sit in
    the box corners behind an L-shaped wall, the rooms between against the box edge behind a
    U-shaped wall; every wall polygon is separate.  A room's door, ``gap`` wide (default 2.2
    widths; narrow: ``width < gap <= 2.5 width``), is the opening between the end of one of its
    wall's arms and the box edge (which arm is random), so the L and U shapes stay whole.
    Room sizes, hall height and spacings are random.

    Mobile base: start and goal lie in two different random rooms.  Certificate: follow-the-leader,
    tip first, from the chain lying on the door line in the start room, through its door, up the
    spacing, along the hall, down to the goal room's door and into it, checked densely.  As for
    ``door``, the reconfiguration inside the two rooms (each longer than 1.3 chain lengths) is not
    certified.  Fixed base (>= 3 links): the base stands in one room and the goal threads the last
    link out through its door.
    """
    params, rng, robot, gap = _narrow_setup("rooms", dict(locals()), "gap")
    width = robot.width
    if not (isinstance(per_side, (int, np.integer)) and 2 <= per_side <= 5):
        raise GeneratorError(f"per_side must be an integer from 2 to 5, got {per_side!r}")
    if not thickness > 0:
        raise GeneratorError("thickness must be positive")
    r, L, t = robot.radius, float(link_length), float(thickness)
    C = links * L
    o = _clearance(L, r)
    room_w = max(2.5, 1.3 * C, C + 2 * r + 0.6)
    walls: list[np.ndarray] = []
    doors = []  # per room: (interior box, door inner point, outward axis, spacing centre x, side)
    # x layout, shared by both sides: [room, arm, spacing, arm, room, arm, spacing, ...]
    widths = _rnd(room_w * rng.uniform(1.0, 1.25, per_side))
    spacings = _rnd(2 * o * rng.uniform(1.0, 1.4, per_side - 1))
    depth = {"bottom": float(_rnd(room_w * rng.uniform(0.8, 1.0))), "top": float(_rnd(room_w * rng.uniform(0.8, 1.0)))}
    hall = float(_rnd(max(2 * o, 0.5 * C) * rng.uniform(1.0, 1.3)))
    xs = []  # interior [x0, x1] of every room column
    x = 0.0
    for k in range(per_side):
        if k > 0:
            x += t  # the left arm of this room
        xs.append((x, x + widths[k]))
        x += widths[k]
        if k < per_side - 1:
            x += t + spacings[k]  # right arm, then the spacing
    W = float(_rnd(x))
    H = float(_rnd(depth["bottom"] + hall + depth["top"] + 2 * t))
    bounds = (0.0, 0.0, W, H)
    for side in ("bottom", "top"):
        d = depth[side]
        y_in0, y_in1 = (0.0, d) if side == "bottom" else (H - d, H)
        bar = (d, d + t) if side == "bottom" else (H - d - t, H - d)
        for k, (a, b) in enumerate(xs):
            arms = ([("left", a - t)] if k > 0 else []) + ([("right", b)] if k < per_side - 1 else [])
            door_arm = arms[int(rng.integers(len(arms)))][0]
            shape = shapely.box(a - t if k > 0 else 0.0, bar[0], b + t if k < per_side - 1 else W, bar[1])
            for which, ax in arms:
                short = which == door_arm  # this arm stops gap short of the box edge: the door
                if side == "bottom":
                    y0, y1 = (gap if short else 0.0), d + t
                else:
                    y0, y1 = H - d - t, (H - gap if short else H)
                shape = shape.union(shapely.box(ax, y0, ax + t, y1))
            walls += _polygon_pieces(shape, "room wall")
            y_door = gap / 2 if side == "bottom" else H - gap / 2
            inner = np.array([a if door_arm == "left" else b, y_door])
            axis = np.array([-1.0 if door_arm == "left" else 1.0, 0.0])
            spacing_x = inner[0] + axis[0] * (t + spacings[k - 1 if door_arm == "left" else k] / 2)
            doors.append((shapely.box(a, y_in0, b, y_in1), inner, axis, float(spacing_x), side))
    world = World(_draft("draft", bounds, walls, robot))
    y_hall = depth["bottom"] + t + hall / 2

    def room_filter(box: shapely.Polygon):
        shrunk = box.buffer(-r - 0.05)
        return lambda P: shapely.contains_xy(shrunk, P[..., 0], P[..., 1]).all(axis=-1)

    if base == "mobile":
        i, j = (int(v) for v in rng.choice(len(doors), 2, replace=False))
        (box_i, in_i, ax_i, sx_i, side_i), (box_j, in_j, ax_j, sx_j, side_j) = doors[i], doors[j]
        far = C + r + 0.3  # inside the room: the whole chain fits behind the door line
        route = [in_i - ax_i * far, in_i, [sx_i, in_i[1]]]
        if not (side_i == side_j and sx_i == sx_j):
            route += [[sx_i, y_hall], [sx_j, y_hall]]
        route += [[sx_j, in_j[1]], in_j, in_j - ax_j * far]
        route = _rnd(np.asarray(route, dtype=float))
        route = route[np.r_[True, np.any(np.diff(route, axis=0) != 0, axis=1)]]  # no zero-length pieces
        if not _certified(world, follow_the_leader(world.chain, route)):
            raise GeneratorError("the chain cannot pass from room to room along the doors and the hall")
        m = r + 1e-3
        starts = []
        for box in (box_i, box_j):
            x0, y0, x1, y1 = box.bounds
            starts.append(_sample_state(rng, world, (x0 + m, y0 + m, x1 - m, y1 - m), keep=room_filter(box)))
        start, goal = starts
        if start is None or goal is None:
            raise GeneratorError("no valid start or goal in the rooms")
    else:
        box, inner, axis, _, _ = doors[int(rng.integers(len(doors)))]
        pair = _threaded_fixed(rng, world, inner, axis, room_filter(box))
        if pair is None:
            raise GeneratorError("no fixed-base reach through a door found")
        start, goal = pair
    tags_ = ["rooms", "nonconvex", "narrow_passage"] + (["fixed_base"] if base == "fixed" else [])
    task = "reaches through a door" if base == "fixed" else "moves to another room"
    desc = (f"{_chain_name(links)} arm, {base} base, {task} of a floor plan of {2 * per_side} rooms "
            f"(L- and U-shaped walls) joined by doors {gap:g} wide ({gap / width:.2g} widths) to a hall")
    return _finish("rooms", seed, params, name or f"rooms_{_chain_name(links)}_s{seed}", bounds, walls, robot,
                   start, goal, tags_ + list(tags or []), desc)


GENERATORS: dict[str, Callable[..., Scenario]] = {
    "random_polygons": random_polygons,
    "door": door,
    "corridor": corridor,
    "zigzag": zigzag,
    "bugtrap": bugtrap,
    "rooms": rooms,
}
"""Generator registry: ``GENERATORS[kind](seed, links=4, width=0.2, base="mobile", **params)``.
Each function's docstring documents its parameters; :func:`generate` is the checked entry point."""


def generate(kind: str, seed: int, **params: Any) -> Scenario:
    """Run a registered generator; unknown kinds or parameters raise :class:`GeneratorError`."""
    import inspect

    if kind not in GENERATORS:
        raise GeneratorError(f"unknown generator {kind!r}; known: {', '.join(GENERATORS)}")
    fn = GENERATORS[kind]
    accepted = [p for p in inspect.signature(fn).parameters if p != "seed"]
    unknown = sorted(set(params) - set(accepted))
    if unknown:
        raise GeneratorError(f"{kind} has no parameter {', '.join(unknown)}; accepted: {', '.join(accepted)}")
    try:
        return fn(seed, **params)
    except TypeError as exc:  # e.g. a tuple parameter given as a number
        raise GeneratorError(f"{kind}: bad parameter value ({exc})") from None


def regenerate(scenario: Scenario) -> Scenario:
    """Rebuild a generated scenario from its provenance (byte-identical when nothing was edited)."""
    prov = scenario.provenance
    return generate(prov["generator"], prov["seed"], **prov.get("params", {}))


__all__ = ["GENERATORS", "GeneratorError", "generate", "regenerate", "random_polygons", "door", "corridor", "zigzag",
           "bugtrap", "rooms", "default_width", "follow_the_leader", "DECIMALS", "NARROW_MAX_WIDTHS"]
