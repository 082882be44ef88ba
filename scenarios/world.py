"""The collision world every planner and the judge share.

Validity (DESIGN.md): every capsule lies strictly inside the bounds, touches no obstacle,
non-adjacent capsules do not touch (when ``self_collision``), and the joint limits hold.

Two backends compute the same predicate and are tested against each other and against an
independent brute-force geometric reference:

* ``"shapely"`` (default, batched): link axes become shapely line strings, one
  ``STRtree.query(..., predicate="dwithin", distance=r)`` answers all capsule/obstacle pairs of
  a whole batch; walls and self-collision are closed-form numpy.  This is what OMPL calls per
  state and what the judge calls on dense paths.
* ``"fcl"``: python-fcl capsules against ``fcl.Convex`` prisms (obstacles split into convex
  pieces, built with trimesh).  fcl also supplies signed distance and penetration depth /
  push-out direction (:meth:`World.penetration`, :meth:`World.keypoint_penetration`), which is
  what wsplan's FindNextState uses to push key points out of collision.  As measured,
  ``manager.distance`` stops at the first contact, so candidate pairs are gathered per object
  and ``fcl.distance`` is called per pair.

Every state checked, single or batched, counts toward :attr:`World.checks`.
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np
import shapely
import trimesh

from .model import Scenario
from .robot import PlanarChain

_PRISM_HALF_HEIGHT = 1.0  # obstacles are prisms z in [-1, 1]; the robot lives in z = 0


def segment_distances(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> np.ndarray:
    """Distance between segments a0a1 and b0b1, element-wise over broadcast batches of 2-D points.

    Exact (Ericson, Real-Time Collision Detection 5.1.9): crossing segments give 0, degenerate
    segments are handled as points.
    """
    d1 = a1 - a0
    d2 = b1 - b0
    r = a0 - b0
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    f = np.einsum("...i,...i", d2, r)
    c = np.einsum("...i,...i", d1, r)
    b = np.einsum("...i,...i", d1, d2)
    eps = 1e-18
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > eps, np.clip((b * f - c * e) / np.where(denom > eps, denom, 1), 0, 1), 0.0)
        s = np.where(a <= eps, 0.0, s)
        t = np.where(e > eps, (b * s + f) / np.where(e > eps, e, 1), 0.0)
        # t outside [0, 1]: clamp it and recompute s for the clamped t
        t_c = np.clip(t, 0, 1)
        s_re = np.where(a > eps, np.clip((t_c * b - c) / np.where(a > eps, a, 1), 0, 1), 0.0)
        s = np.where((t < 0) | (t > 1), s_re, s)
        t = t_c
    p = a0 + s[..., None] * d1
    q = b0 + t[..., None] * d2
    return np.linalg.norm(p - q, axis=-1)


def _convex_pieces(poly: shapely.Polygon) -> list[np.ndarray]:
    """Split a simple polygon into convex pieces (itself when convex, else CDT triangles)."""
    poly = shapely.orient_polygons(poly)
    if abs(poly.convex_hull.area - poly.area) <= 1e-12 * max(1.0, poly.area):
        return [np.asarray(poly.exterior.coords)[:-1]]
    tris = shapely.constrained_delaunay_triangles(poly)
    return [np.asarray(t.exterior.coords)[:-1] for t in shapely.get_parts(tris)]


def _prism(points2d: np.ndarray) -> fcl.Convex:
    k = len(points2d)
    v3 = np.vstack([np.c_[points2d, -_PRISM_HALF_HEIGHT * np.ones(k)], np.c_[points2d, _PRISM_HALF_HEIGHT * np.ones(k)]])
    mesh = trimesh.convex.convex_hull(v3)
    faces = np.hstack([np.full((len(mesh.faces), 1), 3), mesh.faces]).ravel()
    return fcl.Convex(np.asarray(mesh.vertices, dtype=float), len(mesh.faces), faces)


def _capsule_transform(p0: np.ndarray, p1: np.ndarray) -> fcl.Transform:
    """fcl capsules lie along local z; rotate z onto the link direction in the plane."""
    d = p1 - p0
    th = np.arctan2(d[1], d[0])
    c, s = np.cos(th), np.sin(th)
    rot = np.array([[-s, 0.0, c], [c, 0.0, s], [0.0, 1.0, 0.0]])
    mid = 0.5 * (p0 + p1)
    return fcl.Transform(rot, np.array([mid[0], mid[1], 0.0]))


@dataclass
class Contact:
    """A penetration between a robot part and an obstacle (or wall).

    ``depth`` > 0 is how far the part must move along ``direction`` (unit, 2-D) to touch only.
    ``obstacle`` is the obstacle index, or -1..-4 for the walls (xmin, ymin, xmax, ymax).
    """

    part: int  # link index, or key-point index for keypoint_penetration
    obstacle: int
    depth: float
    direction: np.ndarray


class World:
    """Collision world of one scenario; see the module docstring for the validity rule."""

    def __init__(self, scenario: Scenario, backend: str = "shapely"):
        if backend not in ("shapely", "fcl"):
            raise ValueError(f"unknown collision backend {backend!r}")
        self.scenario = scenario
        self.backend = backend
        self.chain = PlanarChain(scenario.robot)
        self.robot = scenario.robot
        self.r = scenario.robot.radius
        self.delta = scenario.robot.delta
        self.bounds = np.asarray(scenario.bounds, dtype=float)
        self.polygons = [shapely.Polygon(p) for p in scenario.obstacles]
        self.tree = shapely.STRtree(self.polygons)
        for p in self.polygons:
            shapely.prepare(p)
        n = self.chain.n
        ii, jj = np.triu_indices(n, k=2)
        self._self_pairs = (ii, jj) if scenario.robot.self_collision else (ii[:0], jj[:0])
        self.checks = 0
        self._fcl_ready = False

    # ------------------------------------------------------------------ validity, batched
    def _collisions(self, Q: np.ndarray, early_exit: bool = False) -> dict[str, np.ndarray]:
        """Per-state boolean arrays of each kind of violation (no counting).

        With ``early_exit`` (single states, what OMPL calls) the cheap tests run first and the
        rest is skipped once one fails; the arrays then only say "invalid somewhere".
        """
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        N, n, r = len(Q), self.chain.n, self.r
        none = np.zeros(N, dtype=bool)
        out = {"walls": none, "obstacle": none, "self": none, "limits": ~self.chain.within_limits(Q)}
        if early_exit and out["limits"].all():
            return out
        P = self.chain.keypoints(Q)
        xmin, ymin, xmax, ymax = self.bounds
        x, y = P[..., 0], P[..., 1]
        out["walls"] = np.any((x <= xmin + r) | (x >= xmax - r) | (y <= ymin + r) | (y >= ymax - r), axis=1)
        if early_exit and out["walls"].all():
            return out
        lines = None
        if self.polygons:
            if self.backend == "shapely":
                lines = shapely.linestrings(np.stack([P[:, :-1], P[:, 1:]], axis=2).reshape(N * n, 2, 2))
                hit = self.tree.query(lines, predicate="dwithin", distance=r)[0]
                obstacle = np.zeros(N, dtype=bool)
                obstacle[hit // n] = True
                out["obstacle"] = obstacle
            else:
                out["obstacle"] = self._fcl_obstacle_hits(P)
            if early_exit and out["obstacle"].all():
                return out
        ii, jj = self._self_pairs
        if len(ii):
            if self.backend == "shapely":
                if lines is None:
                    lines = shapely.linestrings(np.stack([P[:, :-1], P[:, 1:]], axis=2).reshape(N * n, 2, 2))
                L = lines.reshape(N, n)
                out["self"] = np.any(shapely.dwithin(L[:, ii], L[:, jj], 2 * r), axis=1)
            else:  # an independent closed-form path for the cross-check backend
                d = segment_distances(P[:, ii], P[:, ii + 1], P[:, jj], P[:, jj + 1])
                out["self"] = np.any(d <= 2 * r, axis=1)
        return out

    def is_valid_batch(self, Q: np.ndarray) -> np.ndarray:
        """Validity of every configuration in ``Q`` ``(N, 2+n)`` -> bool ``(N,)``."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        self.checks += len(Q)
        c = self._collisions(Q, early_exit=len(Q) == 1)
        return ~(c["walls"] | c["obstacle"] | c["self"] | c["limits"])

    def is_valid(self, q: np.ndarray) -> bool:
        return bool(self.is_valid_batch(q)[0])

    def invalid_reason(self, q: np.ndarray) -> str | None:
        """None for a valid state, else a short human-readable reason (used in messages)."""
        q = np.asarray(q, dtype=float)
        self.checks += 1
        c = self._collisions(q)
        P = self.chain.keypoints(q)[0]
        if c["limits"][0]:
            return "a joint angle is outside its joint_limits"
        if c["walls"][0]:
            return "the robot leaves the bounds (a capsule touches or crosses the box edge)"
        if c["obstacle"][0]:
            for k in range(self.chain.n):
                seg = shapely.LineString(P[k : k + 2])
                for idx in self.tree.query(seg, predicate="dwithin", distance=self.r):
                    return f"link {k + 1} collides with obstacles[{int(idx)}]"
            return "collides with an obstacle"
        if c["self"][0]:
            ii, jj = self._self_pairs
            d = segment_distances(P[ii], P[ii + 1], P[jj], P[jj + 1])
            k = int(np.argmin(d))
            return f"self-collision between links {ii[k] + 1} and {jj[k] + 1}"
        return None

    # ------------------------------------------------------------------ motions
    def check_motion(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        """True when every state of the linear motion qa -> qb, sampled at resolution delta, is valid."""
        return bool(np.all(self.is_valid_batch(self.chain.interpolate(qa, qb))))

    def first_invalid(self, Q: np.ndarray) -> int | None:
        """Index of the first invalid state of ``Q``, or None."""
        ok = self.is_valid_batch(Q)
        bad = np.flatnonzero(~ok)
        return int(bad[0]) if len(bad) else None

    # ------------------------------------------------------------------ distances
    def clearance_batch(self, Q: np.ndarray) -> np.ndarray:
        """Distance from the robot's surface to the nearest obstacle, wall or non-adjacent link.

        Positive when free; zero or negative when touching or penetrating (obstacle penetration
        depth from fcl, wall and self penetration in closed form).
        """
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        self.checks += len(Q)
        P = self.chain.keypoints(Q)
        r = self.r
        xmin, ymin, xmax, ymax = self.bounds
        wall = np.min(np.stack([P[..., 0] - xmin, xmax - P[..., 0], P[..., 1] - ymin, ymax - P[..., 1]]), axis=(0, 2)) - r
        out = wall
        if self.polygons:
            N, n = len(P), self.chain.n
            lines = shapely.linestrings(np.stack([P[:, :-1], P[:, 1:]], axis=2).reshape(-1, 2, 2))
            dist = np.full(len(lines), np.inf)
            # nearest obstacle per link; exact distance, 0 inside
            near = self.tree.query_nearest(lines, return_distance=True, all_matches=False)
            (li, _), d = near
            dist[li] = d
            link_clear = dist.reshape(N, n).min(axis=1) - r
            inside = link_clear <= -r + 1e-15
            if np.any(inside):  # shapely cannot tell depth inside a polygon: ask fcl
                for s in np.flatnonzero(inside):
                    cs = self.penetration(Q[s], count=False)
                    link_clear[s] = -max(c.depth for c in cs) if cs else -r
            out = np.minimum(out, link_clear)
        ii, jj = self._self_pairs
        if len(ii):
            d = segment_distances(P[:, ii], P[:, ii + 1], P[:, jj], P[:, jj + 1]) - 2 * r
            out = np.minimum(out, d.min(axis=1))
        return out

    def clearance(self, q: np.ndarray) -> float:
        return float(self.clearance_batch(q)[0])

    # ------------------------------------------------------------------ fcl
    def _ensure_fcl(self) -> None:
        if self._fcl_ready:
            return
        # (obstacle index, geometry, object); contacts report geometries, so keep them to map back
        self._fcl_obstacles: list[tuple[int, fcl.Convex, fcl.CollisionObject]] = []
        for i, poly in enumerate(self.polygons):
            for piece in _convex_pieces(poly):
                geom = _prism(piece)
                self._fcl_obstacles.append((i, geom, fcl.CollisionObject(geom, fcl.Transform())))
        self._fcl_manager = fcl.DynamicAABBTreeCollisionManager()
        self._fcl_manager.registerObjects([o for _, _, o in self._fcl_obstacles])
        self._fcl_manager.setup()
        self._fcl_by_geom = {id(g): (i, o) for i, g, o in self._fcl_obstacles}
        self._link_objects = [fcl.CollisionObject(fcl.Capsule(self.r, float(l)), fcl.Transform()) for l in self.chain.lengths]
        self._disc = fcl.CollisionObject(fcl.Sphere(self.r), fcl.Transform())
        self._fcl_ready = True

    def _fcl_candidates(self, obj: fcl.CollisionObject) -> list[tuple[int, fcl.CollisionObject]]:
        """Obstacle pieces in contact with ``obj`` (collide with every contact collected)."""
        req = fcl.CollisionRequest(num_max_contacts=10_000, enable_contact=True)
        data = fcl.CollisionData(request=req)
        self._fcl_manager.collide(obj, data, fcl.defaultCollisionCallback)
        hit = {id(g) for c in data.result.contacts for g in (c.o1, c.o2) if id(g) in self._fcl_by_geom}
        return [self._fcl_by_geom[h] for h in hit]

    def _fcl_obstacle_hits(self, P: np.ndarray) -> np.ndarray:
        self._ensure_fcl()
        out = np.zeros(len(P), dtype=bool)
        for s in range(len(P)):
            for k, obj in enumerate(self._link_objects):
                obj.setTransform(_capsule_transform(P[s, k], P[s, k + 1]))
                data = fcl.CollisionData()
                self._fcl_manager.collide(obj, data, fcl.defaultCollisionCallback)
                if data.result.is_collision:
                    out[s] = True
                    break
        return out

    def _signed(self, obj: fcl.CollisionObject, piece: fcl.CollisionObject) -> tuple[float, np.ndarray]:
        """Signed distance and the push-out direction (from obstacle witness to robot witness)."""
        req = fcl.DistanceRequest(enable_nearest_points=True, enable_signed_distance=True)
        res = fcl.DistanceResult()
        d = fcl.distance(piece, obj, req, res)
        p_obst, p_robot = (np.asarray(p)[:2] for p in res.nearest_points)
        v = p_robot - p_obst if d >= 0 else p_obst - p_robot
        # penetrating: the robot witness lies inside the obstacle, so obstacle->robot flips sign
        norm = np.linalg.norm(v)
        return float(d), (v / norm if norm > 1e-12 else np.zeros(2))

    def _wall_contacts(self, points: np.ndarray, part: int) -> list[Contact]:
        out = []
        xmin, ymin, xmax, ymax = self.bounds
        r = self.r
        dirs = [np.array([1.0, 0]), np.array([0, 1.0]), np.array([-1.0, 0]), np.array([0, -1.0])]
        for w, (coord, lim, sgn) in enumerate(((0, xmin, 1), (1, ymin, 1), (0, xmax, -1), (1, ymax, -1))):
            depth = np.max(r - sgn * (points[:, coord] - lim))
            if depth >= 0:
                out.append(Contact(part, -(w + 1), float(depth), dirs[w]))
        return out

    def penetration(self, q: np.ndarray, count: bool = True) -> list[Contact]:
        """Every link/obstacle and link/wall contact of state ``q`` with its depth and direction."""
        self._ensure_fcl()
        if count:
            self.checks += 1
        P = self.chain.keypoints(q)[0]
        out: list[Contact] = []
        for k, obj in enumerate(self._link_objects):
            obj.setTransform(_capsule_transform(P[k], P[k + 1]))
            for i, piece in self._fcl_candidates(obj):
                d, v = self._signed(obj, piece)
                out.append(Contact(k, i, max(-d, 0.0), v))
            out.extend(self._wall_contacts(P[k : k + 2], k))
        return out

    def keypoint_penetration(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For discs of radius r at ``points`` ``(m, 2)``: deepest penetration depth (0 when free)
        and the unit direction that pushes each disc out, both per point.

        Overlapping obstacles: the deepest contact wins; walls count as obstacles.
        """
        self._ensure_fcl()
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        depth = np.zeros(len(pts))
        direction = np.zeros((len(pts), 2))
        for m, p in enumerate(pts):
            self._disc.setTranslation(np.array([p[0], p[1], 0.0]))
            contacts = [Contact(m, i, max(-d, 0.0), v) for i, piece in self._fcl_candidates(self._disc)
                        for d, v in [self._signed(self._disc, piece)]]
            contacts += self._wall_contacts(p[None], m)
            if contacts:
                best = max(contacts, key=lambda c: c.depth)
                depth[m], direction[m] = best.depth, best.direction
        return depth, direction
