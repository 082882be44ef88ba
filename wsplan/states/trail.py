"""Follow the leader along a trail: FindNextState's placement rule with the previous positions on
the leader's trail (paper Algorithm 1, Section 3).

Algorithm 1 places each key point "at its link length from its placed neighbour along the
direction from its previous position".  When that previous position lies on the path the leader
has already travelled, the rule slides every follower along that path: this module applies it
exactly, with the followers *on* the trail at chord distance = link length behind their
predecessor.  The trail of one leg is

    [the current chain, tail -> leader] + [the leader's disc path] (+ [the goal chain, tail -> leader])

where the leader's disc path ends at the goal position of the *tail* when the leg ends in a goal
chain.  So the first state is exactly the current chain, the last one exactly the goal chain
(each follower's chord lands on the goal chain's own straight link), link lengths are exact in
every state, and every key point travels on the same curve.  The disc path hugs obstacle corners
at its clearance; a chord between two points of a bend cuts the corner by its sagitta, so the
planner asks for the leader's path with a larger clearance first (``TrailOptions.radii``): in a
passage a few widths wide the larger clearance puts the trail near the middle.

A follower is placed at the *largest* trail parameter before its predecessor's whose point is at
chord distance l -- the point just behind, never an earlier loop of the trail.  Everything is
vectorized over the states of a leg (a loop over the key points only: each needs its predecessor).

A departure from the paper's drag, which moves each follower towards its previous position and
so cuts the corners of narrow passages (the departures in :mod:`wsplan.pipelines.default`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from scenarios.kernel import nearest_obstacle_points
from wsplan.core.compiled import at_import
from wsplan.core.motion_check import check_paths, motion_sweeps
from wsplan.core.polyline import _arclength, _point_at1, _resample, arclength, clean_polyline, point_at, resample


@dataclass
class TrailOptions:
    """Options of the trail-following legs.

    radii: clearances (multiples of the key-point radius r) tried for the leader's disc path,
        largest first; the first leg whose states and motions are valid is used.
    step_frac: leader advance between consecutive trail states, as a fraction of the robot width
        (the pool of states the subdivision draws from; the motions between them are checked).
    clear_frac: clearance (multiple of r) the trail relaxation asks of every follower chord.
    relax_rounds: most rounds of :class:`TrailRelaxer` per leg.
    turn_below: a cosine below this where the leader's path leaves the start chain or joins the
        goal chain is a cusp; when both ends have a cusp in a narrow place (a dead-end corridor),
        the turn in place is tried before the direct legs.
    realize: candidate pools realized (the cheapest by estimated sweep of each kind: led by end 0
        or end n, through the end chains or leaving out their cusps, FindNextState's, turned),
        cheapest first, once one of them has been realized; the shortest result wins.
    realize_unsolved: how many while none has been: the estimate does not tell which pool the
        subdivision can realize.  Once one has, the greedy stop below mostly ends the round anyway.
    fns_always: FindNextState's own states (led by either end through its first ranked corridor)
        join the candidates as pools always, unless the turn in place, tried first where both ends
        have a cusp in a narrow place, is valid; false = only when no trail pool is valid throughout.
        FindNextState's states for both ends are then built on every plan: shorter paths on the
        random-polygon families for some more time; after a valid turn in place they only cost time.
    prune_rounds: rounds of :meth:`wsplan.realize.subdivision.Realizer.prune` on each realized path.
    corridors: topological paths tried in turn (every leg in the k-th corridor of its query)
        before the planner falls back to FindNextState, where the cheapest corridor can be too
        tight for the chain.  Default 1: where the cheapest corridor fails, FindNextState's pool in
        its first ranked corridor, in the same candidate round, gives the shorter path.
    rank_corridors: FindNextState's pool takes its first *ranked* corridor
        (:meth:`wsplan.pipelines.attempts.AttemptContext.ranked_corridors`) and pools whose bridge must
        sweep an obstacle are not realized (:func:`loop_encloses`); false = cheapest corridor
        first, every pool realized (an ablation switch).
    realize_pools: realize a pool sparsely, splitting at its middle state down to its own linear
        motions (:meth:`wsplan.realize.subdivision.Realizer.run_pool`); false = coordinate and subdivide
        every consecutive pair of its states as the paper does (:meth:`~wsplan.realize.subdivision.Realizer.run`;
        an ablation switch).
    axis_width: where neither the trails nor the FindNextState attempts found a path (or the
        FindNextState second opinion found none), the legs are planned once more, straight along
        the axis of every passage narrower than this (in robot widths) that the leader's path
        takes (:mod:`wsplan.workspace.passages`), before the joint-space search; 0 = no such retry.
        A retry rather than on every plan, where they cost time and help some families only.
    axis_lead: length of the straight leg before and after such a passage's middle, in longest
        link lengths (shorter where a disc of the leg's clearance would not stay free): a link
        crosses the passage on the straight, and the trail turns where there is room.
    turn_step_angle: spacing (rad) of the states of the trails' turn in place
        (:func:`wsplan.states.reversal.turn_in_place`); finer than FindNextState's reversal
        (``ReversalOptions.step_angle``), as each motion of a trail pool is checked on its own.
    """

    radii: tuple[float, ...] = (2.0, 1.6, 1.3, 1.0)
    step_frac: float = 1.0
    clear_frac: float = 1.3
    relax_rounds: int = 8
    turn_below: float = -0.3
    realize: int = 3
    realize_unsolved: int = 6
    fns_always: bool = True
    prune_rounds: int = 3
    corridors: int = 1
    rank_corridors: bool = True
    realize_pools: bool = True
    axis_width: float = 3.0
    axis_lead: float = 1.5
    turn_step_angle: float = 0.1


def loop_encloses(obstacles, ring: np.ndarray, min_fraction: float = 0.5) -> bool:
    """Whether the closed polyline ``ring`` (m, 2) encloses an obstacle (at least ``min_fraction``
    of one of the polygons ``obstacles``): a chain that must get from one side of the loop to the
    other sweeps it.  A loop that only clips an obstacle's corner does not count -- a motion can
    go round a corner, not through an obstacle (self-intersecting loops count each lobe)."""
    import shapely

    if obstacles is None or len(obstacles) == 0 or len(ring) < 3:
        return False
    polys = np.asarray(obstacles, dtype=object)
    ring = np.asarray(ring, dtype=float)
    need = min_fraction * shapely.area(polys)
    # Every lobe of the loop lies in its convex hull, so an obstacle the hull does not cover to
    # min_fraction is not enclosed (the slack is for GEOS's rounding of areas): nine loops in ten
    # are decided without make_valid, which costs ~0.6 ms on a self-crossing 10-gon.
    hull = shapely.convex_hull(shapely.multipoints(ring))
    (x0, y0), (x1, y1) = ring.min(axis=0), ring.max(axis=0)
    b = shapely.bounds(polys)
    near = np.flatnonzero((b[:, 0] <= x1) & (b[:, 2] >= x0) & (b[:, 1] <= y1) & (b[:, 3] >= y0)
                          & (shapely.area(hull) >= need * (1 - 1e-9)))
    near = near[shapely.area(shapely.intersection(hull, polys[near])) >= need[near] * (1 - 1e-9)]
    if not len(near):
        return False
    area = shapely.make_valid(shapely.Polygon(ring))
    return bool((shapely.area(shapely.intersection(area, polys[near])) >= need[near]).any())


def behind(T: np.ndarray, c: np.ndarray, p: np.ndarray, sp: np.ndarray, l: float) -> np.ndarray:
    """For each predecessor at ``p[m]`` (trail parameter ``sp[m]``), the largest parameter
    ``s < sp[m]`` with ``|T(s) - p[m]| = l`` (circle-segment intersections); 0 (the trail's
    start) when there is none.

    The answer lies on the nearest segment back from ``sp[m]`` that the circle meets, almost
    always a link length or so back, so each predecessor scans the segments backwards from its
    own (compiled: :func:`_behind`) and stops one segment after the first that has a root (a
    root at a shared vertex may be found on either side of it)."""
    T = np.ascontiguousarray(T, dtype=float)
    p = np.ascontiguousarray(np.atleast_2d(p), dtype=float)
    return _behind(T, np.asarray(c, dtype=float), p, np.asarray(sp, dtype=float), float(l))


@nb.njit(cache=True)
def _behind(T, c, p, sp, l):
    n_seg = len(T) - 1
    out = np.zeros(len(p))
    for m in range(len(p)):
        px, py, smax = p[m, 0], p[m, 1], sp[m] - 1e-9 * l
        j0 = np.searchsorted(c, sp[m], side="right") - 1
        best = -np.inf
        j = min(max(j0, 0) + 1, n_seg - 1)
        while j >= 0:
            ax, ay = T[j, 0], T[j, 1]
            dx, dy = T[j + 1, 0] - ax, T[j + 1, 1] - ay
            A = dx * dx + dy * dy
            if A > 0.0:
                fx, fy = ax - px, ay - py
                B = 2.0 * (fx * dx + fy * dy)
                disc = B * B - 4.0 * A * (fx * fx + fy * fy - l * l)
                if disc >= 0.0:
                    sq, seglen = math.sqrt(disc), math.sqrt(A)
                    for sgn in (1.0, -1.0):
                        t = (-B + sgn * sq) / (2.0 * A)
                        s = c[j] + t * seglen
                        if -1e-12 <= t <= 1.0 + 1e-12 and s < smax:
                            best = max(best, s)
            if best > -np.inf and best > c[j] + 1e-9 * l:
                break  # the largest root lies strictly inside this segment: none behind can beat it
            j -= 1
        out[m] = max(best, 0.0) if best > -np.inf else 0.0
    return out


def follow(T: np.ndarray, lengths: np.ndarray, s_leader: np.ndarray) -> np.ndarray:
    """States along trail T with the leader at parameters ``s_leader`` ``(M,)``.

    ``lengths[j]`` is the link between the j-th and (j+1)-th key point counted from the leader.
    Returns ``(M, len(lengths) + 1, 2)`` key points, leader first.
    """
    c = arclength(T)
    out = np.empty((len(s_leader), len(lengths) + 1, 2))
    s = np.asarray(s_leader, dtype=float)
    out[:, 0] = point_at(T, c, s)
    for j, l in enumerate(lengths):
        s = behind(T, c, out[:, j], s, float(l))
        out[:, j + 1] = point_at(T, c, s)
    return out


def leg_states(P_from: np.ndarray, leader: int, path: np.ndarray, P_to: np.ndarray | None,
               step: float, from_chain: bool = True, into_chain: bool = True) -> np.ndarray:
    """Trail states of one leg of a chain (key points ``(K, 2)``, ``leader`` one of its ends).

    ``path``: the leader's disc path from ``P_from[leader]`` to ``P_to[tail]`` (``into_chain``;
    the trail then ends with the goal chain ``P_to``) or to wherever the leg ends.  With
    ``from_chain`` the trail begins with the chain ``P_from`` and the first state is ``P_from``;
    without (the path leaves the leader backwards over its own chain: a cusp) the first state is
    the chain lying on the first chain length of the path, its leader that far along -- the
    caller bridges ``P_from`` to it.  (A straight line behind the leader along the path's first
    direction, the chain's place when the path is shorter than it, runs into the walls of a room
    the chain starts in.)  Returns ``(M, K, 2)`` in key-point order; the last state is ``P_to`` when ``into_chain``.
    """
    K = len(P_from)
    order = np.arange(K) if leader == 0 else np.arange(K)[::-1]  # leader first
    lengths = np.linalg.norm(np.diff(P_from[order], axis=0), axis=1)
    s0 = None
    if from_chain:
        head = clean_polyline(P_from[order[::-1]])
    elif arclength(path)[-1] > lengths.sum():
        head, s0 = path[:1], float(lengths.sum())
    else:
        d = path[1] - path[0]
        head = np.stack([path[0] - lengths.sum() * d / max(np.linalg.norm(d), 1e-12), path[0]])
    parts = [head, path]
    if P_to is not None and into_chain:
        parts.append(P_to[order[::-1]])
    T = clean_polyline(np.vstack(parts))
    c = arclength(T)
    s0 = float(arclength(head)[-1]) if s0 is None else s0
    n = max(1, int(np.ceil((c[-1] - s0) / step)))
    s = np.linspace(s0, c[-1], n + 1)
    S = follow(T, lengths, s)
    out = np.empty_like(S)
    out[:, order] = S
    if from_chain:
        out[0] = P_from
    if P_to is not None and into_chain:
        out[-1] = P_to
    return out


class TrailRelaxer:
    """Bends the leader's path so that the chords the followers occupy keep clear of obstacles.

    A follower link is the chord between two trail points at link-length distance; where the
    trail bends, the chord cuts the inside of the bend by its sagitta.  A disc path bends at its
    clearance right at the corner it goes round (a door's jamb, a channel's inner wall), so the
    link behind the leader hits that corner.  Each round, for every trail point i, the chord from
    the point just behind at each link length is measured against the obstacles and walls; a
    chord closer than ``clear`` moves the trail points it spans away from the obstacle (along the
    chord's outward normal) by the shortfall, averaged over the chords covering a point; trail
    points closer than ``clear`` are then pushed out, and the moved part is resampled.  It stops
    when every chord is clear (or after ``iters`` rounds).  The effect at a door: the
    trail lines up with the passage's axis a link length before it enters.

    Nearest points come from the world's kernel (:meth:`scenarios.World.nearest_obstacle_points`,
    only within ``clear``: nothing farther moves anything), against each polygon's own edges: a
    chord inside overlapping obstacles may be pushed along an edge buried in another one (it is
    in collision either way).  A trail point inside an obstacle is pushed to the nearest point of
    the merged ``obstacles``' boundary (GEOS), so that it comes out.
    """

    def __init__(self, world, obstacles, clear: float, h: float, iters: int = 30):
        import shapely

        self.sh = shapely
        self.world = world  # nearest obstacle points by the collision kernel's grid
        xmin, ymin, xmax, ymax = (float(v) for v in world.bounds)
        # obstacle boundaries (and the walls) give nearest points with a direction even for a point
        # inside an obstacle; ``solid`` tells inside from outside
        parts = [shapely.box(xmin, ymin, xmax, ymax).exterior]
        self.solid = None
        if obstacles is not None and not obstacles.is_empty:
            parts += list(shapely.get_parts(shapely.boundary(obstacles)))
            self.solid = obstacles
            shapely.prepare(self.solid)
        self.tree = shapely.STRtree(parts)
        self.parts = np.asarray(parts, dtype=object)
        self.clear, self.h, self.iters = float(clear), float(h), int(iters)
        self.rounds = 0

    def _closest(self, geoms) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Distance to the nearest merged obstacle or wall, and the nearest points (on geom, on obstacle)."""
        sh = self.sh
        idx = self.tree.query_nearest(geoms, all_matches=False)  # (2, m): geom index, part index
        order = np.argsort(idx[0])
        gi, pi = idx[0][order], idx[1][order]
        d = sh.distance(geoms[gi], self.parts[pi])
        lines = sh.shortest_line(geoms[gi], self.parts[pi])
        xy = sh.get_coordinates(lines).reshape(-1, 2, 2)
        return d, xy[:, 0], xy[:, 1]

    def relax(self, head: np.ndarray, body: np.ndarray, tail: np.ndarray, lengths: np.ndarray) -> np.ndarray:
        """The body (the leader's path; its two ends stay) bent until every chord is clear."""
        sh = self.sh
        F, I = self.world.kernel_arrays()
        B = resample(body, self.h)
        lens = np.unique(np.round(np.asarray(lengths, dtype=float), 12))
        head, tail = np.asarray(head, dtype=float), np.asarray(tail, dtype=float)
        nh = len(head) - 1
        for self.rounds in range(1, self.iters + 1):
            T = np.vstack([head[:-1], B, tail[1:]]) if len(tail) else np.vstack([head[:-1], B])
            moved, B, d, on_pt, on_obst = _relax_round(T, nh, len(B), lens, self.clear, F, I)
            if not moved:
                break
            # points pushed into an obstacle or the clearance band go back out
            inside = (sh.contains_xy(self.solid, B[1:-1, 0], B[1:-1, 1]) if self.solid is not None
                      else np.zeros(len(B) - 2, bool))
            if inside.any():
                pts = np.flatnonzero(inside)
                d[pts], on_pt[pts], on_obst[pts] = self._closest(sh.points(B[1 + pts]))
            near = np.flatnonzero((d < self.clear) | inside)
            if len(near):
                n = (on_pt[near] - on_obst[near]) * np.where(inside[near], -1.0, 1.0)[:, None]
                nn = np.maximum(np.linalg.norm(n, axis=1), 1e-12)[:, None]
                B[1 + near] = on_obst[near] + self.clear * n / nn
            B = _resample(B, self.h)
        return B


@nb.njit(cache=True)
def _relax_round(T, nh, nB, lens, clear, F, I):
    """One round of :meth:`TrailRelaxer.relax` up to the points that end inside an obstacle.

    ``T`` is the trail, its body (the relaxed part) ``T[nh : nh + nB]``; the chord behind every
    trail point after the head at each link length in ``lens`` that comes closer than ``clear``
    to an obstacle or wall moves the body points it spans (all but the two ends) along its
    outward normal by the shortfall, averaged over the chords covering a point.  Returns whether
    a chord was short, the moved body and, for its inner points, the distance, nearest point and
    nearest obstacle point within ``clear`` (:func:`scenarios.kernel.nearest_obstacle_points`).
    The sums run in the numpy formulation's order, so the floats are the same."""
    c = _arclength(T)
    lead0 = nh + 1
    m = len(T) - lead0
    P = T[lead0:]
    sp = c[lead0:]
    move = np.zeros((nB, 2))
    weight = np.zeros(nB)
    dm = np.empty((nB + 1, 2))
    dw = np.empty(nB + 1)
    near = np.empty((m, 5))
    pj = np.empty((m, 2))
    short = np.empty((m, 2))
    lo, hi = np.empty(m, np.int64), np.empty(m, np.int64)
    for l in lens:
        sj = _behind(T, c, P, sp, l)
        for k in range(m):
            pj[k, 0], pj[k, 1] = _point_at1(T, c, sj[k])
        nearest_obstacle_points(pj, P, clear, F, I, near)
        bad = 0
        for k in range(m):
            d = near[k, 0]
            if not d < clear:
                continue
            nx, ny = near[k, 1] - near[k, 3], near[k, 2] - near[k, 4]
            nn = math.sqrt(nx * nx + ny * ny)
            if nn > 1e-9:
                nx, ny = nx / max(nn, 1e-12), ny / max(nn, 1e-12)
            else:  # a chord through an obstacle has no nearest-point direction: push towards the bend
                mx, my = _point_at1(T, c, 0.5 * (sj[k] + sp[k]))
                ax, ay = mx - 0.5 * (pj[k, 0] + P[k, 0]), my - 0.5 * (pj[k, 1] + P[k, 1])
                na = max(math.sqrt(ax * ax + ay * ay), 1e-12)
                nx, ny = ax / na, ay / na
            # the body points the chord spans (body index = trail index - nh)
            lo[bad] = max(np.searchsorted(c, sj[k], side="left") - nh, 1)
            hi[bad] = min(lead0 + k - nh, nB - 2)
            if lo[bad] <= hi[bad]:
                short[bad, 0], short[bad, 1] = (clear - d) * nx, (clear - d) * ny
                bad += 1
        if bad == 0:
            continue
        # interval sums by difference arrays: + at lo, - after hi, then cumulative sums
        dm[:] = 0.0
        dw[:] = 0.0
        for k in range(bad):
            dm[lo[k], 0] += short[k, 0]
            dm[lo[k], 1] += short[k, 1]
            dw[lo[k]] += 1.0
        for k in range(bad):
            dm[hi[k] + 1, 0] -= short[k, 0]
            dm[hi[k] + 1, 1] -= short[k, 1]
            dw[hi[k] + 1] -= 1.0
        rx = ry = rw = 0.0
        for i in range(nB):
            rx += dm[i, 0]
            ry += dm[i, 1]
            rw += dw[i]
            move[i, 0] += rx
            move[i, 1] += ry
            weight[i] += rw
    B = T[nh : nh + nB].copy()
    moved = False
    for i in range(nB):
        if weight[i] > 0:
            moved = True
            B[i, 0] += move[i, 0] / weight[i]
            B[i, 1] += move[i, 1] / weight[i]
    inner = np.empty((max(nB - 2, 0), 5))
    if moved:
        nearest_obstacle_points(B[1:-1], B[1:-1], clear, F, I, inner)
    return moved, B, inner[:, 0].copy(), inner[:, 1:3].copy(), inner[:, 3:5].copy()


def motions_ok(world, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validity of each linear motion ``Q[i] -> Q[i+1]`` by the judge's rule (the samples at its
    resolution, then the certificate: :func:`wsplan.core.motion_check.check_paths`), and the key
    points' summed path length along each (:func:`wsplan.core.motion_check.motion_sweeps`)."""
    return check_paths(world, [Q])[0].ok, motion_sweeps(world, [Q])[0]


def pool_configs(chain, P: np.ndarray, q_first: np.ndarray | None = None,
                 q_last: np.ndarray | None = None) -> np.ndarray:
    """Configurations ``(M, dof)`` of a pool of states ``P`` (angles continuous along it), its ends
    replaced by the exact ones when given."""
    Q = chain.unwrap_path(chain.from_keypoints(P))
    if q_first is not None:
        Q[0] = q_first
    if q_last is not None:
        Q[-1] = q_last
    return Q


def pool_estimate(world, P: np.ndarray, Q: np.ndarray) -> tuple[float, np.ndarray]:
    """(estimated sweep, validity of each motion) of a pool of states ``P`` ``(M, K, 2)`` with
    configurations ``Q``: the sweep of its valid linear motions, the invalid ones (to be repaired)
    counted pi/2 times their key points' straight moves (a swing)."""
    ok, sweep = motions_ok(world, Q)
    chord = np.linalg.norm(np.diff(P, axis=0), axis=2).sum(axis=1)
    return float(sweep[ok].sum() + 0.5 * np.pi * chord[~ok].sum()), ok


def _compile() -> None:
    """Compile (or load from numba's cache) :func:`_behind`, the polyline helpers and the relaxation
    at import, outside ``plan()``."""
    from scenarios import Robot, Scenario, World

    s = Scenario("warm-up", (0, 0, 4, 4), [[(2, 2), (3, 2), (3, 3)]], Robot((1.0, 1.0), 0.2),
                 np.r_[1.0, 1.0, 0.0, 0.0], np.r_[1.0, 1.0, 0.0, 0.0])
    T = np.array([[0.5, 1.0], [1.0, 1.0], [2.5, 1.8], [3.5, 3.5]])
    behind(T, arclength(T), T[-1:], np.array([2.0]), 0.5)
    point_at(T, arclength(T), np.array([0.5]))
    TrailRelaxer(World(s), None, 0.3, 0.2, 2).relax(T[:2], T[1:], T[:0], np.array([1.0, 1.0]))


at_import(__name__, _compile)
