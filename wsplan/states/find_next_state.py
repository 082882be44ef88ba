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
  follower along that trail; :mod:`wsplan.states.trail` applies it exactly and is what the planner uses
  for mobile bases (this module's drag lets followers cut the corners of narrow passages, which
  the subdivision repairs at great cost or not at all).  This module
  serves fixed bases, the planner's fallback and the subdivision's via states.
* A placed link also keeps 2 r + margin from the links placed before it that share no key point
  with it (``avoid_self``): the paper adjusts key points to avoid obstacles only, and a long chain
  dragged by its tip folds onto itself, and the states that self-collide are dropped.  The
  rotation search turns the link away from the chain as from an obstacle; pushing out does not
  try (it moves away from obstacles only).
* A fixed base (key point 0 pinned) is handled FABRIK-style: after the breadth-first pass from
  the primary, a pass from the pinned base re-places the chain outwards (repeated ``fixed_passes``
  times, fewer once the leader ends within the clearance margin of ``q``), so the leader only
  approximately reaches ``q``.

The placement is compiled (numba) and calls the collision kernel's disc and capsule tests
(:func:`scenarios.kernel.segment_clear`, :func:`~scenarios.kernel.disc_contact`) directly, so a
state of a 16-link chain costs microseconds; the tests it makes count in
:attr:`KeypointSpace.queries` one by one, as the batched tests did.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
import shapely

from scenarios import World, kernel
from wsplan.core.budget import NO_DEADLINE, Deadline
from wsplan.core.compiled import at_import
from wsplan.core.keypoints import KeypointTree


@dataclass
class FNSOptions:
    """Options of FindNextState.

    leader_step: spacing (world units) at which the primary's disc path is resampled; ``None``
        means half the shortest link, ``inf`` the paper's vertex-to-vertex jumps.
    margin_frac: clearance kept by placed key points and links, as a fraction of the radius.
    push_iters: push-out / re-projection rounds before falling back to the rotation search.
    rotation_samples: directions tried (each side) by the rotation search.
    max_rotation: how far (rad) the rotation search turns a link away from the wanted direction;
        beyond ~2 pi / 3 it would fold the chain back onto itself (such states make the
        stretches around them self-collide), so the state is reported not clear instead.
    fixed_passes: FABRIK passes from a pinned base, at most (fixed-base robots only); they stop
        once the chain is clear and the leader within the clearance margin of its target.
    avoid_self: a placed link must also keep 2 r + margin from the links placed before it that
        share no key point with it (the rotation search turns it away from them as from an
        obstacle); off = the paper's placement, which only avoids obstacles and leaves
        self-collision to the planner's checks.
    """

    leader_step: float | None = None
    margin_frac: float = 0.1
    push_iters: int = 3
    rotation_samples: int = 24
    max_rotation: float = np.pi
    fixed_passes: int = 3
    avoid_self: bool = True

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
        self.params = np.array([self.clear, self.margin, *self.lo, *self.hi])  # for the compiled placement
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

    def push(self, pts: np.ndarray) -> np.ndarray:
        """Push discs out of collision: along the World's penetration direction by depth + margin
        (:func:`scenarios.kernel.disc_contact`).

        Discs that do not penetrate but sit inside the margin are moved straight away from the
        nearest obstacle point until they are margin-clear.
        """
        pts = np.array(np.atleast_2d(pts), dtype=float)
        self.queries += _push_all(pts, self.params, *self.world.kernel_arrays())
        return pts


# ----------------------------------------------------------------------------- compiled placement
# The placement of one state is a few hundred disc and capsule tests for a long chain; compiled,
# with the kernel's queries called directly, it costs microseconds instead of ~80 us per key point.


@nb.njit(cache=True)
def _push(px, py, prm, F, I):
    """:meth:`KeypointSpace.push` of one disc: (x, y, tests made)."""
    clear, margin = prm[0], prm[1]
    if kernel.segment_clear(px, py, px, py, clear, F, I):
        return px, py, 1
    depth, dx, dy = kernel.disc_contact(px, py, F, I)
    if depth > 0.0 and (dx != 0.0 or dy != 0.0):
        s = depth + margin * 1.01
        return px + s * dx, py + s * dy, 1
    # inside the margin, not penetrating: straight away from the nearest obstacle point
    px = min(max(px, prm[2] + 1e-9), prm[4] - 1e-9)
    py = min(max(py, prm[3] + 1e-9), prm[5] - 1e-9)
    d, nx_, ny_ = kernel.obstacle_nearest(px, py, clear, F, I)
    if not d < clear or d <= 0.0:
        return px, py, 1
    vx, vy = px - nx_, py - ny_
    s = (clear * 1.01 - d) / max(math.hypot(vx, vy), 1e-12)
    return px + s * vx, py + s * vy, 1


@nb.njit(cache=True)
def _push_all(pts, prm, F, I):
    n = 0
    for m in range(pts.shape[0]):
        pts[m, 0], pts[m, 1], k = _push(pts[m, 0], pts[m, 1], prm, F, I)
        n += k
    return n


@nb.njit(cache=True, inline="always")
def _clear_of_chain(cx, cy, px, py, c, p, new, placed, links, d2):
    """Whether the link c-p stays more than sqrt(d2) from every placed link that shares no key point
    with it (d2 <= 0: not asked)."""
    if d2 <= 0.0:
        return True
    for e in range(links.shape[0]):
        a, b = links[e, 0], links[e, 1]
        if a == c or a == p or b == c or b == p or not (placed[a] and placed[b]):
            continue
        if kernel.segment_distance2(cx, cy, px, py, new[a, 0], new[a, 1], new[b, 0], new[b, 1]) <= d2:
            return False
    return True


@nb.njit(cache=True)
def _place_child(c, p, new, placed, links, self_d2, prev_x, prev_y, fb_x, fb_y, l, prm, push_iters,
                 rotation_samples, max_rotation, F, I):
    """Place key point p at distance l from its placed neighbour c, clear of obstacles and of the
    placed links if possible: (x, y, placed, tests made)."""
    clear = prm[0]
    cx, cy = new[c, 0], new[c, 1]
    n = 0
    dx, dy = prev_x - cx, prev_y - cy
    dn = math.hypot(dx, dy)
    if dn < 1e-9 * max(l, 1.0):
        dx, dy = fb_x, fb_y
        dn = math.hypot(dx, dy)
    px, py = cx + l * dx / dn, cy + l * dy / dn
    for _ in range(push_iters + 1):
        # a free link capsule (its end p included) implies a free disc at p: one test does both
        n += 1
        if kernel.segment_clear(cx, cy, px, py, clear, F, I):
            n += self_d2 > 0.0  # the test against the chain counts as one more
            if _clear_of_chain(cx, cy, px, py, c, p, new, placed, links, self_d2):
                return px, py, True, n
            break  # pushing away from obstacles does not free it from the chain: rotate instead
        qx, qy, k = _push(px, py, prm, F, I)
        n += k
        vx, vy = qx - cx, qy - cy
        vn = math.hypot(vx, vy)
        if vn < 1e-12:
            break
        px, py = cx + l * vx / vn, cy + l * vy / vn
    # rotation search about c: the nearest free direction on either side of the wanted one
    base = math.atan2(dy, dx)
    found, fx, fy = -1, 0.0, 0.0
    for k in range(2 * rotation_samples):  # +1, -1, +2, -2, ... steps
        a = base + (k // 2 + 1) * (max_rotation / rotation_samples) * (1.0 if k % 2 == 0 else -1.0)
        x, y = cx + l * math.cos(a), cy + l * math.sin(a)
        n += 1
        if kernel.segment_clear(x, y, x, y, clear, F, I):
            n += 1  # every direction with a free disc has its link tested (as the batched tests did)
            if found < 0 and kernel.segment_clear(cx, cy, x, y, clear, F, I):
                n += self_d2 > 0.0
                if _clear_of_chain(cx, cy, x, y, c, p, new, placed, links, self_d2):
                    found = k
                    fx, fy = x, y
    if found >= 0:
        return fx, fy, True, n
    return px, py, False, n


@nb.njit(cache=True)
def _bfs_place(order, parent, plen, prev, new, skip, links, self_d2, prm, push_iters, rotation_samples,
               max_rotation, F, I):
    """Place every key point of ``order`` but those with ``skip[k]`` from its placed parent:
    (all placed free, tests made)."""
    ok, n = True, 0
    placed = skip.copy()
    for p in order:
        if skip[p]:
            continue
        c = parent[p]
        # fallback direction when p's old position coincides with c's new one: keep the old link direction
        fx, fy = prev[p, 0] - prev[c, 0], prev[p, 1] - prev[c, 1]
        if math.hypot(fx, fy) < 1e-12:
            fx, fy = 1.0, 0.0
        x, y, ok_p, k = _place_child(c, p, new, placed, links, self_d2, prev[p, 0], prev[p, 1], fx, fy, plen[p],
                                     prm, push_iters, rotation_samples, max_rotation, F, I)
        new[p, 0], new[p, 1] = x, y
        placed[p] = True
        ok &= ok_p
        n += k
    return ok, n


@nb.njit(cache=True)
def _find_next_state(order, parent, plen, root, base_order, base_parent, base_plen, pinned, pinned_at, P, qx, qy,
                     links, self_d2, prm, push_iters, rotation_samples, max_rotation, fixed_passes, F, I, new):
    """:func:`find_next_state` into ``new``: (clear, tests made).  ``pinned`` (-1: none) is the
    pinned key point at ``pinned_at``; ``base_*`` the tree rooted there; ``links`` the tree's
    edges, kept more than sqrt(self_d2) apart where they share no key point (0: not asked)."""
    new[:] = P
    x, y, n = _push(qx, qy, prm, F, I)
    new[root, 0], new[root, 1] = x, y
    n += 1
    ok = kernel.segment_clear(x, y, x, y, prm[0], F, I)
    skip = np.zeros(len(P), dtype=np.bool_)
    skip[root] = True
    placed, k = _bfs_place(order, parent, plen, P, new, skip, links, self_d2, prm, push_iters, rotation_samples,
                           max_rotation, F, I)
    ok &= placed
    n += k
    if pinned >= 0:
        # FABRIK: alternate a pass from the pinned base and a pass from the leader; end on the base
        skip_base = np.zeros(len(P), dtype=np.bool_)
        skip_base[pinned] = True
        tx, ty = new[root, 0], new[root, 1]
        for i in range(fixed_passes):
            if i:
                new[root, 0], new[root, 1] = tx, ty
                _, k = _bfs_place(order, parent, plen, new.copy(), new, skip, links, self_d2, prm, push_iters,
                                  rotation_samples, max_rotation, F, I)
                n += k
            new[pinned, 0], new[pinned, 1] = pinned_at[0], pinned_at[1]
            ok, k = _bfs_place(base_order, base_parent, base_plen, new.copy(), new, skip_base, links, self_d2, prm,
                               push_iters, rotation_samples, max_rotation, F, I)
            n += k
            if ok and math.hypot(new[root, 0] - tx, new[root, 1] - ty) <= prm[1]:
                break  # FABRIK's stopping rule: the leader is as close as the clearance margin
    return ok, n


def find_next_state(tree: KeypointTree, P: np.ndarray, q: np.ndarray, space: KeypointSpace,
                    opts: FNSOptions, pinned: dict[int, np.ndarray] | None = None) -> tuple[np.ndarray, bool]:
    """Algorithm 1: the state after moving the primary (``tree.root``) of state ``P`` to ``q``.

    Returns the new key points ``(K, 2)`` (link lengths exact) and whether every key point and
    link ended up clear of obstacles (and, with ``opts.avoid_self``, of the links placed before
    it in the last pass; the planner's checks have the last word).  A fixed
    base (``pinned``, at most one key point) is placed FABRIK-style (module docstring).
    """
    P = np.ascontiguousarray(P, dtype=float)
    q = np.asarray(q, dtype=float)
    new = np.empty_like(P)
    if pinned:
        (k0, at), = pinned.items()
        base = tree.with_root(k0)
        base_arrays = (base.order, base.parent, base.parent_length, int(k0), np.asarray(at, dtype=float))
    else:
        base_arrays = (tree.order, tree.parent, tree.parent_length, -1, np.zeros(2))
    self_d2 = (2 * space.r + space.margin) ** 2 if opts.avoid_self else 0.0
    ok, n = _find_next_state(tree.order, tree.parent, tree.parent_length, int(tree.root), *base_arrays, P,
                             float(q[0]), float(q[1]), tree.edges, self_d2, space.params, opts.push_iters,
                             opts.rotation_samples, float(opts.max_rotation), opts.fixed_passes,
                             *space.world.kernel_arrays(), new)
    space.queries += n
    return new, bool(ok)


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



def _compile() -> None:
    """Compile (or load from numba's cache) the placement at import, outside ``plan()``."""
    from scenarios import Robot, Scenario

    s = Scenario("warm-up", (0, 0, 4, 4), [[(2, 2), (3, 2), (3, 3)]], Robot((1.0, 1.0), 0.2),
                 np.r_[1.0, 1.0, 0.0, 0.0], np.r_[1.0, 1.0, 0.0, 0.0])
    space = KeypointSpace(World(s), 0.02)
    tree = KeypointTree.chain(s.robot)
    P = np.array([[1.0, 1.0], [2.0, 1.0], [3.0, 1.0]])
    space.push(np.array([[2.5, 2.2]]))
    find_next_state(tree.with_root(2), P, np.array([2.6, 2.4]), space, FNSOptions(), {0: P[0]})
    find_next_state(tree.with_root(2), P, np.array([2.6, 2.4]), space, FNSOptions())


at_import(__name__, _compile)
