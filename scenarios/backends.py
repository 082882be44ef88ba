"""The collision backends of :class:`scenarios.World`, one class each behind one interface.

A backend answers what depends on the checker: validity of a state (:meth:`GeometryBackend.valid_one`)
and of a batch (:meth:`~GeometryBackend.valid_batch`), the sampled motion check
(:meth:`~GeometryBackend.check_motion`), signed clearance (:meth:`~GeometryBackend.clearance_batch`),
key-point disc contacts (:meth:`~GeometryBackend.keypoint_penetration`) and, for the per-kind test
the world's messages use, which states' chains meet an obstacle (:meth:`~GeometryBackend.obstacle_hits`).
Everything else (the validity rule's other parts, certified motions, penetration of capsules,
segment queries) is the world's own, the same for every backend.

* :class:`GeometryBackend` (``"shapely"``'s batches and the base of the others): numpy kinematics,
  one prepared GEOS ``dwithin`` of the chain polyline per state, closed-form segment distances.
* :class:`ShapelyBackend` (``"shapely"``): the same, with a plain-float fast path for one state
  and for motions; it needs no compiler or JIT.
* :class:`FclBackend` (``"fcl"``): python-fcl capsules against convex prisms; the cross-check.
* :class:`KernelBackend` (``"kernel"``, the default): the compiled kernel of :mod:`scenarios.kernel`.

A backend holds its world and reads its geometry (polygons, their union and STRtree, the chain);
every state it checks counts toward :attr:`World.checks`.
"""

from __future__ import annotations

import math
from math import ceil, cos, hypot, pi, sin, tau
from typing import TYPE_CHECKING

import numpy as np
import shapely

from .capsules import segment_distances, segments_within

if TYPE_CHECKING:
    from .world import World

# check_motion: motions of more than this many steps check their interior in numpy batches
# (a batch costs ~30 us of overhead plus 1-5 us per state, one state alone 4-15 us)
_MOTION_BATCH_FROM = 24
_MOTION_CHUNK = 64
WALL_DIRS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])  # push-out of walls xmin, ymin, xmax, ymax


class GeometryBackend:
    """Numpy kinematics and GEOS geometry: the reference every other backend is tested against."""

    def __init__(self, world: World):
        self.world = world

    def obstacle_hits(self, P: np.ndarray) -> np.ndarray:
        """Whether each chain of key points ``P`` ``(N, n+1, 2)`` comes within r of an obstacle:
        the chain polyline is the union of the link axes, one prepared ``dwithin`` per state."""
        return shapely.dwithin(self.world._union, shapely.linestrings(P), self.world.r)

    def valid_batch(self, Q: np.ndarray) -> np.ndarray:
        """Validity of every configuration in ``Q`` ``(N, 2+n)`` -> bool ``(N,)`` (counted)."""
        w = self.world
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        w.checks += len(Q)
        c = w._collisions(Q, early_exit=True)
        return ~(c["walls"] | c["obstacle"] | c["self"] | c["limits"])

    def valid_one(self, q) -> bool:
        """Validity of one configuration (counted)."""
        return bool(self.valid_batch(q)[0])

    def check_motion(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        """Every state of :meth:`PlanarChain.interpolate` valid, in one batch (the sampled rule)."""
        w = self.world
        if not (np.all(np.isfinite(qa)) and np.all(np.isfinite(qb))):
            w.checks += 1
            return False
        return bool(np.all(self.valid_batch(w.chain.interpolate(qa, qb))))

    def clearance_batch(self, Q: np.ndarray) -> np.ndarray:
        """:meth:`World.clearance_batch` with closed-form walls and links and GEOS distances to the
        obstacles (the exact penetration depth where a link axis is inside one)."""
        w = self.world
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        w.checks += len(Q)
        P = w.chain.keypoints(Q)
        r = w.r
        xmin, ymin, xmax, ymax = w.bounds
        wall = np.min(np.stack([P[..., 0] - xmin, xmax - P[..., 0], P[..., 1] - ymin, ymax - P[..., 1]]),
                      axis=(0, 2)) - r
        out = wall
        if w.polygons:
            N, n = len(P), w.chain.n
            lines = shapely.linestrings(np.stack([P[:, :-1], P[:, 1:]], axis=2).reshape(-1, 2, 2))
            dist = np.full(len(lines), np.inf)
            # nearest obstacle per link; exact distance, 0 inside
            near = w.tree.query_nearest(lines, return_distance=True, all_matches=False)
            (li, _), d = near
            dist[li] = d
            link_clear = dist.reshape(N, n).min(axis=1) - r
            inside = link_clear <= -r + 1e-15
            if np.any(inside):  # a distance of 0 says nothing about the depth: compute it
                for s in np.flatnonzero(inside):
                    cs = w.penetration(Q[s], count=False)
                    link_clear[s] = -max(c.depth for c in cs) if cs else -r
            out = np.minimum(out, link_clear)
        ii, jj = w._self_pairs
        if len(ii):
            d = segment_distances(P[:, ii], P[:, ii + 1], P[:, jj], P[:, jj + 1]) - 2 * r
            out = np.minimum(out, d.min(axis=1))
        return out

    def keypoint_penetration(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`World.keypoint_penetration` of points ``(m, 2)``: closed-form walls, then each
        obstacle within r by its edges (:meth:`_disc_contact`)."""
        w = self.world
        r = w.r
        xmin, ymin, xmax, ymax = w.bounds
        walls = r - np.stack([pts[:, 0] - xmin, pts[:, 1] - ymin, xmax - pts[:, 0], ymax - pts[:, 1]], axis=1)
        k = np.argmax(walls, axis=1)
        depth = np.maximum(walls[np.arange(len(pts)), k], 0.0)
        direction = np.where((walls[np.arange(len(pts)), k] >= 0)[:, None], WALL_DIRS[k], 0.0)
        if w.polygons and len(pts):
            pi_, oi = w.tree.query(shapely.points(pts), predicate="dwithin", distance=r)
            for m, i in zip(pi_.tolist(), oi.tolist()):
                dd, v = self._disc_contact(i, pts[m])
                if dd > depth[m] or (dd == depth[m] and not direction[m].any()):
                    depth[m], direction[m] = dd, v
        return depth, direction

    def _disc_contact(self, i: int, p: np.ndarray) -> tuple[float, np.ndarray]:
        """Depth and push-out direction of the disc at ``p`` against obstacle ``i``."""
        w = self.world
        A, B, normals = w._edges[i]
        u = B - A
        t = np.clip(np.einsum("ij,ij->i", p - A, u) / np.einsum("ij,ij->i", u, u), 0.0, 1.0)
        near = A + t[:, None] * u
        dist = np.hypot(*(p - near).T)
        e = int(np.argmin(dist))
        d = float(dist[e])
        inside = bool(shapely.contains_xy(w.polygons[i], p[0], p[1]))
        if d <= 1e-15:  # on the boundary: out along the edge normal
            return w.r, normals[e]
        if inside:
            return w.r + d, (near[e] - p) / d
        return max(w.r - d, 0.0), (p - near[e]) / d


class ShapelyBackend(GeometryBackend):
    """Plain-float Python and GEOS, with a fast path for one state and for motions: math-module
    kinematics, joint limits and walls first, self-collision only for non-adjacent links whose
    boxes come within 2r (exact segment distance), then obstacles: a summed-area table of grid
    cells that meet an obstacle clears most chains in free space in four look-ups, else one
    prepared GEOS ``dwithin`` of the chain polyline against the union of all obstacles."""

    def __init__(self, world: World):
        super().__init__(world)
        chain, r = world.chain, world.r
        self._links = [float(v) for v in chain.lengths]
        self._limits = None if chain.limits is None else [(float(lo) - 1e-9, float(hi) + 1e-9)
                                                          for lo, hi in chain.limits]
        xmin, ymin, xmax, ymax = (float(v) for v in world.bounds)
        self._wrapping = [2 + k for k in np.flatnonzero(chain.wraps).tolist()]
        self._box = (xmin + r, ymin + r, xmax - r, ymax - r)
        ii, jj = world._self_pairs
        self._pairs = list(zip(ii.tolist(), jj.tolist()))
        self._grid: _BlockedGrid | None = None  # built on the first single-state check

    def valid_one(self, q) -> bool:
        self.world.checks += 1
        q = q.tolist() if isinstance(q, np.ndarray) else [float(v) for v in q]
        if q and isinstance(q[0], list):  # a (1, dof) array
            q = q[0]
        return self._valid(q)

    def _valid(self, q: list[float]) -> bool:
        """The validity rule for one state in plain Python floats (no counting).

        Cheapest tests first; math-module kinematics; self-collision only for non-adjacent
        pairs whose boxes come within 2r; obstacles with one prepared ``dwithin``.
        """
        if len(q) != 2 + len(self._links):
            raise ValueError(f"expected a configuration of length {2 + len(self._links)}, got {len(q)}")
        if self._limits is not None:
            for (lo, hi), a in zip(self._limits, q[3:]):
                if not lo <= a <= hi:  # also rejects NaN
                    return False
        x, y = q[0], q[1]
        bx0, by0, bx1, by1 = self._box
        if not (bx0 < x < bx1 and by0 < y < by1):
            return False
        xs, ys = [x], [y]
        th = 0.0
        try:
            for length, a in zip(self._links, q[2:]):
                th += a
                x += length * cos(th)
                y += length * sin(th)
                if not (bx0 < x < bx1 and by0 < y < by1):  # NaN fails here too
                    return False
                xs.append(x)
                ys.append(y)
        except ValueError:  # cos/sin of an infinite angle
            return False
        r = self.world.r
        if self._pairs:
            d2 = 4.0 * r * r
            r2 = 2.0 * r
            # link boxes once; pairs whose boxes are farther apart than 2r cannot touch
            x0 = [min(a, b) for a, b in zip(xs, xs[1:])]
            x1 = [max(a, b) for a, b in zip(xs, xs[1:])]
            y0 = [min(a, b) for a, b in zip(ys, ys[1:])]
            y1 = [max(a, b) for a, b in zip(ys, ys[1:])]
            for i, j in self._pairs:
                if x0[i] - x1[j] > r2 or x0[j] - x1[i] > r2 or y0[i] - y1[j] > r2 or y0[j] - y1[i] > r2:
                    continue
                if segments_within(xs[i], ys[i], xs[i + 1], ys[i + 1], xs[j], ys[j], xs[j + 1], ys[j + 1], d2):
                    return False
        union = self.world._union
        if union is not None:
            if self._grid is None:
                self._grid = _BlockedGrid(union, self.world.bounds, r)
            if not self._grid.chain_clear(xs, ys):  # exact test unless the prefilter clears it
                if union.dwithin(shapely.linestrings(np.array((xs, ys)).T), r):
                    return False
        return True

    def check_motion(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        """The end points first with the single-state path, then the interior (one by one for short
        motions, in numpy batches for long ones), stopping at the first invalid state or batch."""
        w = self.world
        a = qa.ravel().tolist() if isinstance(qa, np.ndarray) else [float(v) for v in qa]
        b = qb.ravel().tolist() if isinstance(qb, np.ndarray) else [float(v) for v in qb]
        # PlanarChain.motion_delta / steps_for in plain floats (same formulas, same results)
        d = [y - x for x, y in zip(a, b)]
        for k in self._wrapping:
            d[k] = (d[k] + pi) % tau - pi
        sweep, heading = hypot(d[0], d[1]), 0.0
        for length, dth in zip(self._links, d[2:]):
            heading += dth
            sweep += length * abs(heading)
        if not sweep < 1e300:  # a non-finite state is invalid, and the motion with it
            w.checks += 1
            return False
        m = max(1, ceil(sweep / w.delta - 1e-12))
        # end points first, one by one (a motion towards an invalid state fails at once) ...
        for i in (m, 0, *range(1, m)) if m <= _MOTION_BATCH_FROM else (m, 0):
            t = i / m
            w.checks += 1
            if not self._valid([x + t * dx for x, dx in zip(a, d)]):
                return False
        if m <= _MOTION_BATCH_FROM:
            return True
        # ... long motions: the interior in numpy batches, which cost less per state
        t = np.arange(1, m) / m
        interior = np.asarray(a)[None, :] + t[:, None] * np.asarray(d)[None, :]
        for lo in range(0, len(interior), _MOTION_CHUNK):
            if not self.valid_batch(interior[lo : lo + _MOTION_CHUNK]).all():
                return False
        return True


class FclBackend(GeometryBackend):
    """python-fcl capsules against ``fcl.Convex`` prisms (obstacles split into convex pieces,
    built with trimesh), one ``collide`` per link; the rest as :class:`GeometryBackend`."""

    def __init__(self, world: World):
        super().__init__(world)
        self._ready = False

    def _ensure_fcl(self) -> None:
        if self._ready:
            return
        import fcl

        w = self.world
        # (obstacle index, geometry, object); contacts report geometries, so keep them to map back
        self._obstacles: list[tuple[int, fcl.Convex, fcl.CollisionObject]] = []
        half = 1.0 + 2.0 * w.r  # only collide() is asked of fcl, so any height above the capsule will do
        for i, poly in enumerate(w.polygons):
            for piece in _convex_pieces(poly):
                geom = _prism(piece, half)
                self._obstacles.append((i, geom, fcl.CollisionObject(geom, fcl.Transform())))
        self._manager = fcl.DynamicAABBTreeCollisionManager()
        self._manager.registerObjects([o for _, _, o in self._obstacles])
        self._manager.setup()
        self._link_objects = [fcl.CollisionObject(fcl.Capsule(w.r, float(length)), fcl.Transform())
                              for length in w.chain.lengths]
        self._ready = True

    def obstacle_hits(self, P: np.ndarray) -> np.ndarray:
        import fcl

        self._ensure_fcl()
        out = np.zeros(len(P), dtype=bool)
        for s in range(len(P)):
            for k, obj in enumerate(self._link_objects):
                obj.setTransform(_capsule_transform(P[s, k], P[s, k + 1]))
                data = fcl.CollisionData()
                self._manager.collide(obj, data, fcl.defaultCollisionCallback)
                if data.result.is_collision:
                    out[s] = True
                    break
        return out


class KernelBackend(GeometryBackend):
    """The compiled kernel (:mod:`scenarios.kernel`) on the world's packed arrays ``(F, I)``: one
    state, batches, motions (interpolated and checked inside the kernel, stopping at the first
    invalid state; certified by the world's ``motions="certified"`` rule), clearances and disc
    contacts.  The kernel counts its own checks."""

    def __init__(self, world: World):
        super().__init__(world)
        self.F, self.I = world._pack()
        self.kernel = world._kernel
        self._cert_out = np.empty(3)

    def valid_batch(self, Q: np.ndarray) -> np.ndarray:
        Q = np.ascontiguousarray(np.atleast_2d(Q), dtype=float)
        if Q.shape[1] != self.world._dof:
            raise ValueError(f"expected configurations of length {self.world._dof}, got {Q.shape[1]}")
        out = np.empty(len(Q), dtype=bool)
        self.kernel.valid_batch(Q, self.F, self.I, out)
        return out

    def valid_one(self, q) -> bool:
        try:  # the kernel takes a C-contiguous float64 vector as it is: no Python-side checks
            return self.kernel.valid_one(q, self.F, self.I)
        except (TypeError, ValueError):
            q = np.array(q, dtype=float).ravel()  # a writable copy: the signature takes no read-only array
            if q.shape[0] != self.world._dof:
                raise ValueError(f"expected a configuration of length {self.world._dof}, got {q.shape[0]}") from None
            return self.kernel.valid_one(q, self.F, self.I)

    def check_motion(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        w = self.world
        qa = np.ascontiguousarray(qa, dtype=float).ravel()
        qb = np.ascontiguousarray(qb, dtype=float).ravel()
        if qa.shape[0] != w._dof or qb.shape[0] != w._dof:
            raise ValueError(f"expected configurations of length {w._dof}")
        if w.motions == "certified":
            return self.kernel.check_motion_certified(qa, qb, self.F, self.I, w.floor, self._cert_out)
        return self.kernel.check_motion(qa, qb, self.F, self.I)

    def clearance_batch(self, Q: np.ndarray) -> np.ndarray:
        w = self.world
        Q = np.ascontiguousarray(np.atleast_2d(Q), dtype=float)
        c = np.empty((len(Q), 2))
        self.kernel.clearance_batch(Q, self.F, self.I, np.inf, c)
        out = np.minimum(c[:, 0], c[:, 1])
        for s in np.flatnonzero(c[:, 0] <= -w.r):  # an axis meets an obstacle: the exact depth
            cs = w.penetration(Q[s], count=False)
            out[s] = min(-max(c.depth for c in cs) if cs else -w.r, c[s, 1])
        return out

    def keypoint_penetration(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out = np.empty((len(pts), 3))
        for m, (x, y) in enumerate(pts.tolist()):
            out[m] = self.kernel.disc_contact(x, y, self.F, self.I)
        return out[:, 0], out[:, 1:]


BACKENDS: dict[str, type[GeometryBackend]] = {"kernel": KernelBackend, "shapely": ShapelyBackend, "fcl": FclBackend}


# ----------------------------------------------------------------------------- the backends' geometry

def _convex_pieces(poly: shapely.Polygon) -> list[np.ndarray]:
    """Split a simple polygon into convex pieces (itself when convex, else CDT triangles)."""
    poly = shapely.orient_polygons(poly)
    if abs(poly.convex_hull.area - poly.area) <= 1e-12 * max(1.0, poly.area):
        return [np.asarray(poly.exterior.coords)[:-1]]
    tris = shapely.constrained_delaunay_triangles(poly)
    return [np.asarray(t.exterior.coords)[:-1] for t in shapely.get_parts(tris)]


def _prism(points2d: np.ndarray, half_height: float):
    """A prism z in [-h, h] over a convex polygon; the robot lives in z = 0.  (h must exceed any
    in-plane penetration, else fcl would report the way out along z.)"""
    import fcl
    import trimesh

    k = len(points2d)
    v3 = np.vstack([np.c_[points2d, -half_height * np.ones(k)], np.c_[points2d, half_height * np.ones(k)]])
    mesh = trimesh.convex.convex_hull(v3)
    faces = np.hstack([np.full((len(mesh.faces), 1), 3), mesh.faces]).ravel()
    return fcl.Convex(np.asarray(mesh.vertices, dtype=float), len(mesh.faces), faces)


def _capsule_transform(p0: np.ndarray, p1: np.ndarray):
    """fcl capsules lie along local z; rotate z onto the link direction in the plane."""
    import fcl

    d = p1 - p0
    th = np.arctan2(d[1], d[0])
    c, s = np.cos(th), np.sin(th)
    rot = np.array([[-s, 0.0, c], [c, 0.0, s], [0.0, 1.0, 0.0]])
    mid = 0.5 * (p0 + p1)
    return fcl.Transform(rot, np.array([mid[0], mid[1], 0.0]))


class _BlockedGrid:
    """A conservative obstacle prefilter for the single-state check.

    The bounds are cut into at most ``max_cells`` square cells; a cell is *blocked* when its
    closed box meets an obstacle.  A summed-area table over the blocked cells tells in four
    look-ups whether the box of the chain grown by r (plus a rounding margin) meets any blocked
    cell; when it does not, no capsule can touch an obstacle and the exact GEOS test is
    skipped.  A chain whose box does meet a blocked cell is tested exactly, so the prefilter
    never changes an answer.
    """

    def __init__(self, union: shapely.Geometry, bounds: np.ndarray, r: float, max_cells: int = 4096):
        xmin, ymin, xmax, ymax = (float(v) for v in bounds)
        w, h = xmax - xmin, ymax - ymin
        c = max(math.sqrt(w * h / max_cells), 1e-9)
        # Callers have checked that every key point is inside the bounds, so a grown box reaches
        # at most ``grow`` past them: pad the grid by that much and no index needs clamping.
        self.grow = r + 1e-9 * (1.0 + max(abs(xmin), abs(ymin), abs(xmax), abs(ymax)))
        pad = math.ceil(self.grow / c) + 1
        nx, ny = math.ceil(w / c) + 2 * pad, math.ceil(h / c) + 2 * pad
        self.x0, self.y0 = xmin - pad * c, ymin - pad * c
        self.inv_c = 1.0 / c
        ix, iy = np.meshgrid(np.arange(nx), np.arange(ny))
        boxes = shapely.box(self.x0 + ix * c, self.y0 + iy * c, self.x0 + (ix + 1) * c, self.y0 + (iy + 1) * c)
        blocked = shapely.intersects(union, boxes).astype(np.int64)  # (ny, nx)
        sat = np.zeros((ny + 1, nx + 1), dtype=np.int64)
        sat[1:, 1:] = blocked.cumsum(0).cumsum(1)
        self.sat = sat.tolist()

    def box_clear(self, ax: float, ay: float, bx: float, by: float) -> bool:
        """Whether the box [ax, bx] x [ay, by] (inside the bounds) grown by r meets no blocked cell."""
        g, x0, y0, k, sat = self.grow, self.x0, self.y0, self.inv_c, self.sat
        i0, i1 = int((ax - g - x0) * k), int((bx + g - x0) * k) + 1
        j0, j1 = int((ay - g - y0) * k), int((by + g - y0) * k) + 1
        return not (sat[j1][i1] - sat[j0][i1] - sat[j1][i0] + sat[j0][i0])

    def chain_clear(self, xs: list[float], ys: list[float]) -> bool:
        """Whether the box of the whole chain grown by r meets no blocked cell.

        (Testing link by link prunes more but costs more in Python than the GEOS call it saves.)
        """
        return self.box_clear(min(xs), min(ys), max(xs), max(ys))
