"""FindNextState (paper Section 3, Algorithm 1): intermediate states along the primary key point's
disc shortest path.

One call moves the primary key point to the next point ``q`` of its disc shortest path, makes it
collision-free, then visits the other key points breadth-first; each is placed at its link
length from its already placed neighbour ``p_c`` along the direction towards its own previous
position, ``p_hat = p_c + l * (P(p) - p_c) / ||P(p) - p_c||`` (a FABRIK / follow-the-leader
drag), and is then "adjusted to avoid collision".  Link lengths are exact by construction.

Departures from the paper, and why:

* Algorithm 1 writes the direction as "from P(p) to p_c" and adds it to p_c, which would place
  p on the far side of its neighbour; we use the direction from p_c towards p's previous
  position, the only reading under which the chain trails behind the leader.
* The collision adjustment keeps the link length: the point is pushed out along the penetration
  direction by depth + margin (``World.keypoint_penetration``), re-projected onto the circle of
  radius l around p_c, a few times; if that does not free both the disc and the link capsule,
  the link is rotated about p_c to the nearest free direction (the paper's "rotate all other
  key points to stay clear of the obstacle").  Points are kept ``margin`` clear so that the
  straight stretches between states are not born touching.
* "Next point on the shortest point path": the paper jumps vertex to vertex.  Long jumps drag
  the whole chain straight along the jump and leave the coordination long, corner-cutting
  stretches, so by default the path is resampled at ``leader_step`` (vertices kept);
  ``leader_step=inf`` is the paper's vertex-to-vertex rule.  Measured in bench/experiments/wsplan_targets.py.
* With the previous positions on the leader's own trail the same placement rule slides every
  follower along that trail; :mod:`wsplan.trail` applies it exactly and is what the planner uses
  for mobile bases (this module's drag lets followers cut the corners of narrow passages:
  measured, 30-290 subdivisions and failures on the doors, corridors and zigzag).  This module
  serves fixed bases, the planner's fallback and the subdivision's via states.
* A fixed base (key point 0 pinned) is handled FABRIK-style: after the breadth-first pass from
  the primary, a pass from the pinned base re-places the chain outwards (repeated ``fixed_passes``
  times, fewer once the leader ends within the clearance margin of ``q``), so the leader only
  approximately reaches ``q``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from scenarios import World

from .budget import NO_DEADLINE, Deadline
from .keypoints import KeypointTree


@dataclass
class FNSOptions:
    """Options of FindNextState.

    leader_step: spacing (world units) at which the primary's disc path is resampled; ``None``
        means half the shortest link, ``inf`` the paper's vertex-to-vertex jumps.
    margin_frac: clearance kept by placed key points and links, as a fraction of the radius.
    push_iters: push-out / re-projection rounds before falling back to the rotation search.
    rotation_samples: directions tried (each side) by the rotation search.
    max_rotation: how far (rad) the rotation search turns a link away from the wanted direction;
        beyond ~2 pi / 3 it would fold the chain back onto itself (measured: such states make the
        stretches around them self-collide), so the state is reported not clear instead.
    fixed_passes: FABRIK passes from a pinned base, at most (fixed-base robots only); they stop
        once the chain is clear and the leader within the clearance margin of its target.
    """

    leader_step: float | None = None
    margin_frac: float = 0.1
    push_iters: int = 3
    rotation_samples: int = 24
    max_rotation: float = np.pi
    fixed_passes: int = 3

    def leader_step_for(self, links) -> float:
        """:attr:`leader_step` for a robot with these link lengths (``None``: half the shortest)."""
        return self.leader_step if self.leader_step is not None else 0.5 * float(min(links))


class KeypointSpace:
    """Free-space tests for key-point discs and link capsules, with a safety margin.

    Built on the shared :class:`~scenarios.World`: its kernel answers the disc and capsule tests
    (:meth:`~scenarios.World.segments_clear`, radius r + margin) and its ``keypoint_penetration``
    the push-out, so nothing here is a looser notion of "free" than the judge's.
    """

    def __init__(self, world: World, margin: float, obstacles: shapely.Geometry | None = None):
        """``obstacles``: the union of the world's polygons when the caller has it already (the
        union of thousands of overlapping polygons takes seconds); computed on first use otherwise
        (only a disc inside the margin but not penetrating needs it)."""
        self.world = world
        self.r = world.r
        self.margin = float(margin)
        self.clear = self.r + self.margin
        xmin, ymin, xmax, ymax = world.bounds
        self.lo = np.array([xmin, ymin]) + self.clear
        self.hi = np.array([xmax, ymax]) - self.clear
        self._obstacles = obstacles
        if obstacles is not None:
            shapely.prepare(obstacles)
        self.queries = 0  # point and link tests answered (collision checks of this module)

    @property
    def obstacles(self) -> shapely.Geometry | None:
        if self._obstacles is None and self.world.polygons:
            self._obstacles = shapely.union_all(self.world.polygons)
            shapely.prepare(self._obstacles)
        return self._obstacles

    def free_points(self, pts: np.ndarray) -> np.ndarray:
        """Whether each disc of radius r + margin at ``pts`` ``(m, 2)`` is free of obstacles and walls."""
        pts = np.atleast_2d(pts)
        self.queries += len(pts)
        return self.world.segments_clear(pts, None, self.clear)

    def free_links(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether each link capsule ``a[m]``-``b[m]`` of radius r + margin is free of obstacles and walls."""
        a, b = np.atleast_2d(a), np.atleast_2d(b)
        self.queries += len(a)
        return self.world.segments_clear(a, b, self.clear)

    def free_point(self, p: np.ndarray) -> bool:
        """:meth:`free_points` for one point ``p`` (a 2-vector), without the array handling."""
        self.queries += 1
        x, y = p.tolist()
        return self.world.segment_clear(x, y, x, y, self.clear)

    def free_link(self, a: np.ndarray, b: np.ndarray) -> bool:
        """:meth:`free_links` for one segment ``a``-``b`` (2-vectors), without the array handling."""
        self.queries += 1
        (ax, ay), (bx, by) = a.tolist(), b.tolist()
        return self.world.segment_clear(ax, ay, bx, by, self.clear)

    def push(self, pts: np.ndarray) -> np.ndarray:
        """Push discs out of collision: along the World's penetration direction by depth + margin.

        Discs that do not penetrate but sit inside the margin are moved straight away from the
        nearest obstacle point (shapely), since fcl reports no direction for them.
        """
        pts = np.array(np.atleast_2d(pts), dtype=float)
        bad = ~self.free_points(pts)
        if not bad.any():
            return pts
        idx = np.flatnonzero(bad)
        depth, direction = self.world.keypoint_penetration(pts[idx])
        for j, m in enumerate(idx):
            if depth[j] > 0 and np.any(direction[j]):
                pts[m] = pts[m] + (depth[j] + self.margin * 1.01) * direction[j]
            else:
                pts[m] = self._nudge(pts[m])
        return pts

    def _nudge(self, p: np.ndarray) -> np.ndarray:
        """Move a disc that is inside the margin (not penetrating) until it is margin-clear."""
        p = np.clip(p, self.lo + 1e-9, self.hi - 1e-9)
        if self.obstacles is None:
            return p
        pt = shapely.Point(p)
        d = float(shapely.distance(self.obstacles, pt))
        if d >= self.clear or d <= 0:
            return p
        near = np.asarray(shapely.shortest_line(self.obstacles, pt).coords)[0]
        v = p - near
        return p + (self.clear * 1.01 - d) * v / max(np.linalg.norm(v), 1e-12)


def _place_child(pc: np.ndarray, p_prev: np.ndarray, fallback_dir: np.ndarray, l: float,
                 space: KeypointSpace, opts: FNSOptions) -> tuple[np.ndarray, bool]:
    """Place a key point at distance l from its placed neighbour pc, collision-free if possible."""
    d = p_prev - pc
    d_norm = np.linalg.norm(d)
    if d_norm < 1e-9 * max(l, 1.0):
        d = fallback_dir
        d_norm = np.linalg.norm(d)
    p = pc + l * d / d_norm
    for _ in range(opts.push_iters + 1):
        # a free link capsule (its end p included) implies a free disc at p: one test does both
        if space.free_link(pc, p):
            return p, True
        p2 = space.push(p)[0]
        v = p2 - pc
        v_norm = np.linalg.norm(v)
        if v_norm < 1e-12:
            break
        p = pc + l * v / v_norm
    # rotation search about pc: nearest free direction on either side of the wanted one
    base = np.arctan2(d[1], d[0])
    k = opts.rotation_samples
    steps = np.arange(1, k + 1) * (opts.max_rotation / k)
    ang = base + np.stack([steps, -steps], axis=1).ravel()
    cand = pc + l * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    ok = space.free_points(cand)
    if ok.any():
        idx = np.flatnonzero(ok)
        ok2 = space.free_links(np.repeat(pc[None], len(idx), 0), cand[idx])
        if ok2.any():
            return cand[idx[int(np.argmax(ok2))]], True
    return p, False


def find_next_state(tree: KeypointTree, P: np.ndarray, q: np.ndarray, space: KeypointSpace,
                    opts: FNSOptions, pinned: dict[int, np.ndarray] | None = None) -> tuple[np.ndarray, bool]:
    """Algorithm 1: the state after moving the primary (``tree.root``) of state ``P`` to ``q``.

    Returns the new key points ``(K, 2)`` (link lengths exact) and whether every key point and
    link ended up clear of obstacles (self-collision is left to the planner's checks).
    """
    P = np.asarray(P, dtype=float)
    new = P.copy()
    root = tree.root
    new[root] = space.push(np.asarray(q, dtype=float))[0]
    ok = bool(space.free_points(new[root])[0])
    ok &= _bfs_place(tree, P, new, space, opts, skip=(root,))
    if pinned:
        # FABRIK: alternate a pass from the pinned base and a pass from the leader; end on the base
        base_tree = tree.with_root(next(iter(pinned)))
        target = new[root].copy()
        for i in range(opts.fixed_passes):
            if i:
                new[root] = target
                _bfs_place(tree, new.copy(), new, space, opts, skip=(root,))
            for k, v in pinned.items():
                new[k] = v
            ok = _bfs_place(base_tree, new.copy(), new, space, opts, skip=tuple(pinned))
            if ok and np.linalg.norm(new[root] - target) <= space.margin:
                break  # FABRIK's stopping rule: the leader is as close as the clearance margin
    return new, ok


def _bfs_place(tree: KeypointTree, prev: np.ndarray, new: np.ndarray, space: KeypointSpace,
               opts: FNSOptions, skip: tuple[int, ...]) -> bool:
    ok = True
    for p in tree.order:
        if p in skip:
            continue
        c = tree.parent[p]
        # fallback direction when p's old position coincides with c's new one: keep the old link direction
        fb = prev[p] - prev[c]
        if np.linalg.norm(fb) < 1e-12:
            fb = np.array([1.0, 0.0])
        new[p], placed = _place_child(new[c], prev[p], fb, float(tree.parent_length[p]), space, opts)
        ok &= placed
    return ok


def resample_polyline(poly: np.ndarray, step: float) -> np.ndarray:
    """Points along ``poly`` after its first vertex, spaced <= step, keeping every vertex."""
    poly = np.asarray(poly, dtype=float)
    out = []
    for a, b in zip(poly[:-1], poly[1:]):
        L = float(np.linalg.norm(b - a))
        m = 1 if not np.isfinite(step) else max(1, int(np.ceil(L / step - 1e-9)))
        t = np.arange(1, m + 1)[:, None] / m
        out.append(a + t * (b - a))
    return np.vstack(out) if out else np.zeros((0, 2))


@dataclass
class StateSequence:
    states: np.ndarray  # (M, K, 2) intermediate states, the given start state first
    ok: np.ndarray  # (M,) FindNextState reported every key point and link clear
    leader_points: np.ndarray  # (M-1, 2) where the primary was sent


def intermediate_states(tree: KeypointTree, P0: np.ndarray, leader_path: np.ndarray, space: KeypointSpace,
                        opts: FNSOptions, step: float, pinned: dict[int, np.ndarray] | None = None,
                        deadline: Deadline = NO_DEADLINE) -> StateSequence:
    """Repeated FindNextState along the primary's disc path ``leader_path`` (first vertex = its
    position in ``P0``), one state per resampled path point; the deadline is checked before each
    (stage ``intermediate_states``)."""
    pts = resample_polyline(leader_path, step)
    states = [np.asarray(P0, dtype=float)]
    oks = [True]
    for q in pts:
        deadline.check("intermediate_states")
        s, ok = find_next_state(tree, states[-1], q, space, opts, pinned)
        states.append(s)
        oks.append(ok)
    return StateSequence(np.stack(states), np.asarray(oks), pts)

