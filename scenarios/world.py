"""The collision world every planner and the judge share.

Validity (DESIGN.md): every capsule lies strictly inside the bounds, touches no obstacle,
non-adjacent capsules do not touch (when ``self_collision``), and the joint limits hold.

Three backends compute the same predicate and are tested against each other and against an
independent geometric reference (tests/reference_geometry.py):

* ``"kernel"`` (default): the compiled numba kernel of :mod:`scenarios.kernel` -- one state,
  batches, motions (interpolated and checked inside the kernel, stopping at the first invalid
  state) and clearances, with a grid broad phase over the obstacle edges.
* ``"shapely"``: plain-float Python and GEOS.  One state (:meth:`World.is_valid`,
  :meth:`World.check_motion`) takes a fast path: math-module kinematics, joint limits and walls
  first, self-collision only for non-adjacent links whose boxes come within 2r (exact segment
  distance), then obstacles: a summed-area table of grid cells that meet an obstacle clears
  most chains in free space in four look-ups, else one prepared GEOS ``dwithin`` of the chain
  polyline against the union of all obstacles.  Batches use numpy kinematics, a vectorized
  ``dwithin`` per state and closed-form segment distances.  It needs no compiler or JIT, so
  commands that check a handful of states (``wsplan scenario check``) use it.
* ``"fcl"``: python-fcl capsules against ``fcl.Convex`` prisms (obstacles split into convex
  pieces, built with trimesh), one ``collide`` per link; the cross-check backend.

Signed clearance (:meth:`World.clearance_batch`) comes from the kernel where it is loaded;
penetration depth and push-out direction (:meth:`World.penetration`,
:meth:`World.keypoint_penetration`, used by wsplan to push key points out of collision) are
exact and computed with GEOS/numpy: fcl's penetration depth is only defined per convex piece
(and along z for deep contacts), which is wrong for non-convex obstacles.

Every state checked, single or batched, counts toward :attr:`World.checks`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from math import ceil, cos, hypot, pi, sin, tau

import numpy as np
import shapely

from .model import Scenario, ScenarioError
from .robot import PlanarChain

# check_motion: motions of more than this many steps check their interior in numpy batches
# (a batch costs ~30 us of overhead plus 1-5 us per state, one state alone 4-15 us)
_MOTION_BATCH_FROM = 24
_MOTION_CHUNK = 64
_WALL_DIRS = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])  # push-out of walls xmin, ymin, xmax, ymax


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
        # b is a point: the closest point of a to it (the clamping below never fires for t = 0)
        s = np.where((e <= eps) & (a > eps), np.clip(-c / np.where(a > eps, a, 1), 0, 1), s)
        t = np.where(e > eps, (b * s + f) / np.where(e > eps, e, 1), 0.0)
        # t outside [0, 1]: clamp it and recompute s for the clamped t
        t_c = np.clip(t, 0, 1)
        s_re = np.where(a > eps, np.clip((t_c * b - c) / np.where(a > eps, a, 1), 0, 1), 0.0)
        s = np.where((t < 0) | (t > 1), s_re, s)
        t = t_c
    p = a0 + s[..., None] * d1
    q = b0 + t[..., None] * d2
    return np.linalg.norm(p - q, axis=-1)


def link_distances(P: np.ndarray, ii: np.ndarray, jj: np.ndarray) -> np.ndarray:
    """Distance between the axes of links ``ii[p]`` and ``jj[p]`` of each chain of key points
    ``P`` ``(T, n+1, 2)`` -> ``(T, len(ii))``, computed by the compiled kernel.

    The same distances as ``segment_distances(P[:, ii], P[:, ii + 1], P[:, jj], P[:, jj + 1])``
    (to rounding) at a fraction of the cost, for planners; the shapely and fcl backends keep the
    numpy version so that they stay independent of the kernel.

    Examples
    --------
    >>> import numpy as np
    >>> P = np.array([[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]])  # three links, a U
    >>> link_distances(P, np.array([0]), np.array([2])).round(6).tolist()
    [[1.0]]
    """
    from . import kernel

    P = np.ascontiguousarray(P, dtype=float)
    ii = np.ascontiguousarray(ii, dtype=np.int64)
    jj = np.ascontiguousarray(jj, dtype=np.int64)
    out = np.empty((P.shape[0], len(ii)))
    kernel.link_distances(P, ii, jj, out)
    return out


def _point_segment_d2(px: float, py: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Squared distance from point p to segment ab (ab of non-zero length)."""
    ux, uy = bx - ax, by - ay
    t = ((px - ax) * ux + (py - ay) * uy) / (ux * ux + uy * uy)
    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
    ex, ey = ax + t * ux - px, ay + t * uy - py
    return ex * ex + ey * ey


def _segments_within(ax, ay, bx, by, cx, cy, dx, dy, d2: float) -> bool:
    """Whether segments ab and cd come within distance sqrt(d2) (exact, plain floats).

    Two segments that do not cross are closest at an end point of one of them, so the distance
    is 0 for a proper crossing and otherwise the least of four point-segment distances.
    """
    o1 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    o2 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    o3 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    o4 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    if ((o1 > 0 > o2) or (o1 < 0 < o2)) and ((o3 > 0 > o4) or (o3 < 0 < o4)):
        return True
    return (_point_segment_d2(ax, ay, cx, cy, dx, dy) <= d2 or _point_segment_d2(bx, by, cx, cy, dx, dy) <= d2
            or _point_segment_d2(cx, cy, ax, ay, bx, by) <= d2 or _point_segment_d2(dx, dy, ax, ay, bx, by) <= d2)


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


@dataclass(frozen=True)
class MotionCertificate:
    """The outcome of :meth:`World.certify_motion`.

    ``outcome`` is one of the kernel's codes (0 certified, 1 a state of the motion collides,
    2 the bisection floor was reached: the motion touches or crosses between samples, 3 a joint
    limit at an end, 4 not finite), ``part`` what failed (``"link 3"`` against the obstacles
    and bounds, ``"links 1 and 3"`` for self-contact; empty for none), ``t`` where along the
    motion (0 at its start, 1 at its end).
    """

    certified: bool
    outcome: int
    part: str
    t: float

    @property
    def reason(self) -> str:
        what = f" ({self.part})" if self.part else ""
        return {0: "certified", 1: f"collides at t={self.t:.6g}{what}",
                2: f"touches or crosses near t={self.t:.6g}{what}, between the judge's samples "
                   "(the clearance bisection reached its floor)",
                3: f"a joint limit is exceeded at t={self.t:g}", 4: "not finite"}.get(self.outcome, "unknown")


def _segment_arrays(A: np.ndarray, B: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Segment end points as two C-contiguous ``(m, 2)`` float arrays (``B`` None: points)."""
    A = np.ascontiguousarray(np.atleast_2d(A), dtype=float)
    B = A if B is None else np.ascontiguousarray(np.atleast_2d(B), dtype=float)
    if A.ndim != 2 or A.shape[1] != 2 or A.shape != B.shape:
        raise ValueError(f"expected two (m, 2) arrays of points, got {A.shape} and {B.shape}")
    return A, B


class World:
    """Collision world of one scenario; see the module docstring for the validity rule.

    ``backend`` picks the checker (``"kernel"``, ``"shapely"``, ``"fcl"``), ``motions`` the rule of
    :meth:`check_motion` (``"certified"``, the kernel's default, or ``"sampled"``).
    """

    BACKENDS = ("kernel", "shapely", "fcl")

    MOTION_RULES = ("certified", "sampled")

    def __init__(self, scenario: Scenario, backend: str = "kernel", motions: str | None = None):
        if backend not in self.BACKENDS:
            raise ValueError(f"unknown collision backend {backend!r}; expected one of {', '.join(self.BACKENDS)}")
        # certificates need the kernel's clearances; the other backends stay independent checkers
        motions = motions or ("certified" if backend == "kernel" else "sampled")
        if motions not in self.MOTION_RULES or (motions == "certified" and backend != "kernel"):
            raise ValueError(f"motions={motions!r}: expected 'sampled', or 'certified' with the kernel backend")
        self.motions = motions
        self._cert_out = np.empty(3)
        self.scenario = scenario
        self.backend = backend
        self.chain = PlanarChain(scenario.robot)
        self.robot = scenario.robot
        self.r = scenario.robot.radius
        self.delta = scenario.robot.delta
        self.bounds = np.asarray(scenario.bounds, dtype=float)
        self.polygons = [shapely.Polygon(p) for p in scenario.obstacles]
        for p in self.polygons:
            shapely.prepare(p)
        n = self.chain.n
        ii, jj = np.triu_indices(n, k=2)
        self._self_pairs = (ii, jj) if scenario.robot.self_collision else (ii[:0], jj[:0])
        self._checks = 0
        self._fcl_ready = False
        # --- the single-state fast path (shapely backend): plain floats, no numpy per call
        self._links = [float(v) for v in self.chain.lengths]
        self._limits = None if self.chain.limits is None else [(float(lo) - 1e-9, float(hi) + 1e-9)
                                                               for lo, hi in self.chain.limits]
        xmin, ymin, xmax, ymax = (float(v) for v in self.bounds)
        self._wrapping = [2 + k for k in np.flatnonzero(self.chain.wraps).tolist()]
        self._box = (xmin + self.r, ymin + self.r, xmax - self.r, ymax - self.r)
        self._pairs = list(zip(ii.tolist(), jj.tolist())) if scenario.robot.self_collision else []
        self._grid: _BlockedGrid | None = None  # built on the first single-state check
        self._dof = 2 + n
        # the kernel's packed world: the checker of the kernel backend; for the others only
        # the motion certificate uses it (built on first use)
        self._F = self._I = None
        self._packed: tuple[np.ndarray, np.ndarray] | None = None
        self.floor = 1e-9 * float(max(self.bounds[2] - self.bounds[0], self.bounds[3] - self.bounds[1]))
        if backend == "kernel":
            self._F, self._I = self._pack()

    # The shapely backend's geometry, built on first use: a kernel world (every planner's) never needs it.
    @cached_property
    def tree(self) -> shapely.STRtree:
        """The obstacles' STRtree."""
        return shapely.STRtree(self.polygons)

    @cached_property
    def _union(self):
        """One valid geometry for all obstacles: overlapping polygons are merged, so a prepared
        dwithin of the whole chain polyline (the union of the link axes) answers every
        capsule/obstacle pair in one GEOS call.  A MultiPolygon of overlapping parts would be
        invalid and its point-in-area test wrong inside the overlaps."""
        union = shapely.union_all(self.polygons) if self.polygons else None
        if union is not None:
            shapely.prepare(union)
        return union

    @cached_property
    def _edges(self) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Per obstacle, its ccw edges (A, B) and their outward unit normals, for exact disc contacts."""
        edges = []
        for poly in self.polygons:
            V = np.asarray(shapely.orient_polygons(poly).exterior.coords)
            A, B = V[:-1], V[1:]
            u = B - A
            edges.append((A, B, np.c_[u[:, 1], -u[:, 0]] / np.hypot(u[:, 0], u[:, 1])[:, None]))
        return edges

    @cached_property
    def _convex(self) -> list[bool]:
        return [abs(p.convex_hull.area - p.area) <= 1e-12 * max(1.0, p.area) for p in self.polygons]

    def _pack(self) -> tuple[np.ndarray, np.ndarray]:
        if self._packed is None:
            from . import kernel  # imported here: numba costs ~0.5 s, which shapely-only users skip

            self._kernel = kernel
            self._packed = kernel.pack(self.chain.lengths, self.r, self.delta, self.bounds,
                                       [np.asarray(p.exterior.coords)[:-1] for p in self.polygons],
                                       np.c_[self._self_pairs], self.chain.wraps, self.chain.limits)
        return self._packed

    @property
    def checks(self) -> int:
        """States checked so far (the kernel counts its own in ``I[COUNT]``)."""
        return self._checks + (self._kernel.checks(self._packed[1]) if self._packed is not None else 0)

    @checks.setter
    def checks(self, value: int) -> None:
        self._checks = int(value)
        if self._packed is not None:
            self._kernel.reset_checks(self._packed[1])

    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The kernel's packed world ``(F, I)``, for callers that call :mod:`scenarios.kernel` directly
        (the OMPL callbacks); checks made through them count in :attr:`checks`."""
        if self._F is None:
            raise ValueError(f"backend {self.backend!r} has no kernel")
        return self._F, self._I

    # ------------------------------------------------------------------ certified motions
    def certify_motion(self, qa: np.ndarray, qb: np.ndarray) -> "MotionCertificate":
        """Whether the linear motion qa -> qb is free of collision everywhere, not only at the
        judge's samples (conservative advancement, :func:`scenarios.kernel.certify_motion`;
        exact with every backend, computed by the kernel).  Counts the states it evaluates.

        Examples
        --------
        >>> from scenarios import World, load
        >>> from scenarios.suites import suite_paths
        >>> world = World(load(suite_paths("smoke")[0]))
        >>> q = world.scenario.start
        >>> world.certify_motion(q, q).certified
        True
        """
        F, I = self._pack()
        qa = np.ascontiguousarray(qa, dtype=float).ravel()
        qb = np.ascontiguousarray(qb, dtype=float).ravel()
        out = np.empty(3)
        ok = bool(self._kernel.certify_motion(qa, qb, F, I, self.floor, out))
        test, n = int(out[1]), self.chain.n
        if test < 0:
            part = ""
        elif test < n:
            part = f"link {test + 1} against the obstacles and bounds"
        else:
            ii, jj = self._self_pairs
            part = f"self-contact of links {ii[test - n] + 1} and {jj[test - n] + 1}"
        return MotionCertificate(ok, int(out[0]), part, float(out[2]))

    def certify_motions(self, QA: np.ndarray, QB: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`certify_motion` of every motion ``QA[s] -> QB[s]`` ``(N, 2+n)`` in one kernel call.

        Returns whether each is certified ``(N,)`` bool and, for those that are not, the motion
        parameter t where the certificate failed ``(N,)`` (0 for certified ones).  Counts the
        states it evaluates.
        """
        F, I = self._pack()
        QA = np.ascontiguousarray(np.atleast_2d(QA), dtype=float)
        QB = np.ascontiguousarray(np.atleast_2d(QB), dtype=float)
        if QA.shape != QB.shape or QA.shape[1] != self._dof:
            raise ValueError(f"expected two (N, {self._dof}) arrays of configurations, got {QA.shape} and {QB.shape}")
        out = np.empty((len(QA), 3))
        self._kernel.certify_motions(QA, QB, F, I, self.floor, out)
        return out[:, 0] == self._kernel.CERTIFIED, np.where(out[:, 0] == self._kernel.CERTIFIED, 0.0, out[:, 2])

    # ------------------------------------------------------------------ validity, batched
    def _collisions(self, Q: np.ndarray, early_exit: bool = False) -> dict[str, np.ndarray]:
        """Per-state boolean arrays of each kind of violation (no counting).

        With ``early_exit`` the kinds are tested cheapest first (limits, walls, obstacles, self)
        and each later test only runs on the states that passed the earlier ones, so an array
        then only says "invalid for this reason or an earlier one".
        """
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        N, r = len(Q), self.r
        none = np.zeros(N, dtype=bool)
        out = {"walls": none, "obstacle": none, "self": none, "limits": ~self.chain.within_limits(Q)}
        todo = ~out["limits"] if early_exit else np.ones(N, dtype=bool)
        if not todo.any():
            return out
        P = self.chain.keypoints(Q[todo])
        xmin, ymin, xmax, ymax = self.bounds
        x, y = P[..., 0], P[..., 1]

        def put(kind: str, hit: np.ndarray) -> None:
            nonlocal P, todo
            full = np.zeros(N, dtype=bool)
            full[todo] = hit
            out[kind] = full
            if early_exit and hit.any():
                P = P[~hit]
                todo = todo & ~full

        # written as "not strictly inside" so that NaN coordinates count as leaving the bounds
        put("walls", ~np.all((x > xmin + r) & (x < xmax - r) & (y > ymin + r) & (y < ymax - r), axis=1))
        if self.polygons and len(P):
            if self.backend != "fcl":
                # the chain polyline is the union of the link axes: one prepared dwithin per state
                put("obstacle", shapely.dwithin(self._union, shapely.linestrings(P), r))
            else:
                put("obstacle", self._fcl_obstacle_hits(P))
        ii, jj = self._self_pairs
        if len(ii) and len(P):
            d = segment_distances(P[:, ii], P[:, ii + 1], P[:, jj], P[:, jj + 1])
            put("self", np.any(d <= 2 * r, axis=1))
        return out

    def is_valid_batch(self, Q: np.ndarray) -> np.ndarray:
        """Validity of every configuration in ``Q`` ``(N, 2+n)`` -> bool ``(N,)``."""
        if self._F is not None:
            Q = np.ascontiguousarray(np.atleast_2d(Q), dtype=float)
            if Q.shape[1] != self._dof:
                raise ValueError(f"expected configurations of length {self._dof}, got {Q.shape[1]}")
            out = np.empty(len(Q), dtype=bool)
            self._kernel.valid_batch(Q, self._F, self._I, out)
            return out
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        self.checks += len(Q)
        c = self._collisions(Q, early_exit=True)
        return ~(c["walls"] | c["obstacle"] | c["self"] | c["limits"])

    def is_valid(self, q: np.ndarray) -> bool:
        """Validity of one configuration: the call OMPL makes per sample (fast path, no batching)."""
        if self._F is not None:
            try:  # the kernel takes a C-contiguous float64 vector as it is: no Python-side checks
                return self._kernel.valid_one(q, self._F, self._I)
            except (TypeError, ValueError):
                q = np.array(q, dtype=float).ravel()  # a writable copy: the signature takes no read-only array
                if q.shape[0] != self._dof:
                    raise ValueError(f"expected a configuration of length {self._dof}, got {q.shape[0]}") from None
                return self._kernel.valid_one(q, self._F, self._I)
        if self.backend != "shapely":
            return bool(self.is_valid_batch(q)[0])
        self.checks += 1
        q = q.tolist() if isinstance(q, np.ndarray) else [float(v) for v in q]
        if q and isinstance(q[0], list):  # a (1, dof) array
            q = q[0]
        return self._valid_one(q)

    def _valid_one(self, q: list[float]) -> bool:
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
        if self._pairs:
            d2 = 4.0 * self.r * self.r
            r2 = 2.0 * self.r
            # link boxes once; pairs whose boxes are farther apart than 2r cannot touch
            x0 = [min(a, b) for a, b in zip(xs, xs[1:])]
            x1 = [max(a, b) for a, b in zip(xs, xs[1:])]
            y0 = [min(a, b) for a, b in zip(ys, ys[1:])]
            y1 = [max(a, b) for a, b in zip(ys, ys[1:])]
            for i, j in self._pairs:
                if x0[i] - x1[j] > r2 or x0[j] - x1[i] > r2 or y0[i] - y1[j] > r2 or y0[j] - y1[i] > r2:
                    continue
                if _segments_within(xs[i], ys[i], xs[i + 1], ys[i + 1], xs[j], ys[j], xs[j + 1], ys[j + 1], d2):
                    return False
        if self._union is not None:
            if self._grid is None:
                self._grid = _BlockedGrid(self._union, self.bounds, self.r)
            if not self._grid.chain_clear(xs, ys):  # exact test unless the prefilter clears it
                if self._union.dwithin(shapely.linestrings(np.array((xs, ys)).T), self.r):
                    return False
        return True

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
        """Whether the linear motion qa -> qb is valid, by the world's :attr:`motions` rule.

        ``"certified"`` (the kernel backend's default): free of collision everywhere, by the
        certificate of :meth:`certify_motion` -- what the judge requires -- after the δ samples,
        which reject most colliding motions at less cost.  ``"sampled"``: every
        state of :meth:`PlanarChain.interpolate` valid (resolution delta, both ends included).
        The shapely backend checks the end points first with the single-state path, then the
        interior (one by one for short motions, in numpy batches for long ones) and stops at the
        first invalid state or batch; the kernel interpolates and checks inside the kernel (end,
        start, then the interior coarse to fine).  Only the states checked are counted.
        """
        if self._F is not None:
            qa = np.ascontiguousarray(qa, dtype=float).ravel()
            qb = np.ascontiguousarray(qb, dtype=float).ravel()
            if qa.shape[0] != self._dof or qb.shape[0] != self._dof:
                raise ValueError(f"expected configurations of length {self._dof}")
            if self.motions == "certified":
                return self._kernel.check_motion_certified(qa, qb, self._F, self._I, self.floor, self._cert_out)
            return self._kernel.check_motion(qa, qb, self._F, self._I)
        if self.backend != "shapely":
            if not (np.all(np.isfinite(qa)) and np.all(np.isfinite(qb))):
                self.checks += 1
                return False
            return bool(np.all(self.is_valid_batch(self.chain.interpolate(qa, qb))))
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
            self.checks += 1
            return False
        m = max(1, ceil(sweep / self.delta - 1e-12))
        # end points first, one by one (a motion towards an invalid state fails at once) ...
        for i in (m, 0, *range(1, m)) if m <= _MOTION_BATCH_FROM else (m, 0):
            t = i / m
            self.checks += 1
            if not self._valid_one([x + t * dx for x, dx in zip(a, d)]):
                return False
        if m <= _MOTION_BATCH_FROM:
            return True
        # ... long motions: the interior in numpy batches, which cost less per state
        t = np.arange(1, m) / m
        interior = np.asarray(a)[None, :] + t[:, None] * np.asarray(d)[None, :]
        for lo in range(0, len(interior), _MOTION_CHUNK):
            if not self.is_valid_batch(interior[lo : lo + _MOTION_CHUNK]).all():
                return False
        return True

    def first_invalid(self, Q: np.ndarray) -> int | None:
        """Index of the first invalid state of ``Q``, or None."""
        ok = self.is_valid_batch(Q)
        bad = np.flatnonzero(~ok)
        return int(bad[0]) if len(bad) else None

    # ------------------------------------------------------------------ distances
    def clearance_batch(self, Q: np.ndarray) -> np.ndarray:
        """Distance from the robot's surface to the nearest obstacle, wall or non-adjacent link.

        Positive when free; zero or negative when touching or penetrating: minus the deepest
        exact penetration (:meth:`penetration`) when a link axis meets an obstacle, else the
        closed-form wall and link distances.  Joint limits are not part of it.
        """
        if self._F is not None:
            Q = np.ascontiguousarray(np.atleast_2d(Q), dtype=float)
            c = np.empty((len(Q), 2))
            self._kernel.clearance_batch(Q, self._F, self._I, np.inf, c)
            out = np.minimum(c[:, 0], c[:, 1])
            for s in np.flatnonzero(c[:, 0] <= -self.r):  # an axis meets an obstacle: the exact depth
                cs = self.penetration(Q[s], count=False)
                out[s] = min(-max(c.depth for c in cs) if cs else -self.r, c[s, 1])
            return out
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        self.checks += len(Q)
        P = self.chain.keypoints(Q)
        r = self.r
        xmin, ymin, xmax, ymax = self.bounds
        wall = np.min(np.stack([P[..., 0] - xmin, xmax - P[..., 0], P[..., 1] - ymin, ymax - P[..., 1]]),
                      axis=(0, 2)) - r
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
            if np.any(inside):  # a distance of 0 says nothing about the depth: compute it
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

    def segments_clear(self, A: np.ndarray, B: np.ndarray | None = None, clearance: float = 0.0) -> np.ndarray:
        """Whether each segment ``A[m] -> B[m]`` (points: ``B`` None) keeps more than ``clearance``
        from the walls and from every obstacle: a capsule (disc) of that radius around it is free.

        Not a state check: it is not counted.  :meth:`segment_clear` is the same test for one
        segment, without the array handling.

        Examples
        --------
        >>> import scenarios as sc
        >>> w = World(sc.Scenario("s", (0, 0, 4, 4), [[(2, 0), (3, 0), (3, 4), (2, 4)]],
        ...                       sc.Robot((1.0,), 0.2), (0.5, 1, 0), (3.5, 1, 0)))
        >>> w.segments_clear(np.array([[1.0, 1.0], [1.0, 1.0], [2.5, 2.0]]),
        ...                  np.array([[1.5, 1.0], [1.95, 1.0], [2.5, 2.0]]), 0.1).tolist()
        [True, False, False]
        """
        F, I = self._pack()
        A, B = _segment_arrays(A, B)
        out = np.empty(len(A), dtype=bool)
        self._kernel.segments_clear(A, B, float(clearance), F, I, out)
        return out

    def segment_clear(self, ax: float, ay: float, bx: float, by: float, clearance: float) -> bool:
        """:meth:`segments_clear` of the one segment (ax, ay) -> (bx, by)."""
        F, I = self._pack()
        return self._kernel.segment_clear(float(ax), float(ay), float(bx), float(by), float(clearance), F, I)

    def nearest_obstacle_points(self, A: np.ndarray, B: np.ndarray | None = None,
                                cutoff: float = np.inf) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The nearest point of an obstacle's boundary or of the bounds to each segment
        ``A[m] -> B[m]`` (points: ``B`` None), when within ``cutoff``.

        Returns the distances ``(m,)`` (inf where nothing is within ``cutoff``), the nearest
        points on the segments and on the obstacles ``(m, 2)`` each (NaN where the distance is
        inf).  A segment that crosses an edge is at distance 0, both points at the crossing; a
        segment inside an obstacle is at its distance to the nearest obstacle edge, which for
        overlapping polygons may be an edge buried inside another one (they are not merged).
        Segments are expected inside the bounds (with ``cutoff`` inf the search reaches as far as
        the bounds' diagonal).  Not a state check: it is not counted.

        Examples
        --------
        >>> import scenarios as sc
        >>> w = World(sc.Scenario("s", (0, 0, 4, 4), [[(2, 0), (3, 0), (3, 4), (2, 4)]],
        ...                       sc.Robot((1.0,), 0.2), (0.5, 1, 0), (3.5, 1, 0)))
        >>> d, on_seg, on_obst = w.nearest_obstacle_points(np.array([[1.5, 1.0], [0.2, 3.0]]))
        >>> d.round(6).tolist(), on_obst.round(6).tolist()
        ([0.5, 0.2], [[2.0, 1.0], [0.0, 3.0]])
        >>> d, on_seg, _ = w.nearest_obstacle_points(np.array([[1.5, 2.0]]), np.array([[2.5, 3.0]]))
        >>> d.tolist(), on_seg.tolist()
        ([0.0], [[2.0, 2.5]])
        >>> w.nearest_obstacle_points(np.array([[1.0, 2.0]]), cutoff=0.5)[0].tolist()
        [inf]
        """
        if not cutoff >= 0:
            raise ValueError(f"cutoff must be >= 0, got {cutoff}")
        F, I = self._pack()
        A, B = _segment_arrays(A, B)
        out = np.empty((len(A), 5))
        self._kernel.nearest_obstacle_points(A, B, float(cutoff), F, I, out)
        return out[:, 0], out[:, 1:3], out[:, 3:5]

    # ------------------------------------------------------------------ fcl
    def _ensure_fcl(self) -> None:
        if self._fcl_ready:
            return
        import fcl

        # (obstacle index, geometry, object); contacts report geometries, so keep them to map back
        self._fcl_obstacles: list[tuple[int, fcl.Convex, fcl.CollisionObject]] = []
        half = 1.0 + 2.0 * self.r  # only collide() is asked of fcl, so any height above the capsule will do
        for i, poly in enumerate(self.polygons):
            for piece in _convex_pieces(poly):
                geom = _prism(piece, half)
                self._fcl_obstacles.append((i, geom, fcl.CollisionObject(geom, fcl.Transform())))
        self._fcl_manager = fcl.DynamicAABBTreeCollisionManager()
        self._fcl_manager.registerObjects([o for _, _, o in self._fcl_obstacles])
        self._fcl_manager.setup()
        self._link_objects = [fcl.CollisionObject(fcl.Capsule(self.r, float(l)), fcl.Transform())
                              for l in self.chain.lengths]
        self._fcl_ready = True

    def _fcl_obstacle_hits(self, P: np.ndarray) -> np.ndarray:
        import fcl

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

    def _wall_contacts(self, points: np.ndarray, part: int) -> list[Contact]:
        """Contacts of the discs at ``points`` (a capsule's two ends, or one disc) with the walls."""
        xs, ys = points[:, 0].tolist(), points[:, 1].tolist()
        xmin, ymin, xmax, ymax = self.bounds.tolist()
        r = self.r
        depths = (r - (min(xs) - xmin), r - (min(ys) - ymin), r - (xmax - max(xs)), r - (ymax - max(ys)))
        return [Contact(part, -(w + 1), float(d), _WALL_DIRS[w].copy()) for w, d in enumerate(depths) if d >= 0]

    def penetration(self, q: np.ndarray, count: bool = True) -> list[Contact]:
        """Every link/obstacle and link/wall contact of state ``q`` with its depth and direction
        (link by link; obstacles in index order, then walls).  Empty when no capsule touches an
        obstacle or a wall.

        Closed-form walls, exact GEOS geometry for obstacles: a capsule whose axis stays outside
        the polygon is pushed along the line between the nearest points by ``r - distance``; one
        whose axis meets the polygon by ``r`` plus the distance from the origin to the boundary of
        the Minkowski sum ``polygon (+) (-axis)`` (the shortest translation that gets the axis out),
        towards that boundary point.  For a convex obstacle that is the minimal translation that
        leaves the capsule touching only; for a non-convex one it is a lower bound on it (equal
        unless the capsule sits in a pocket of the obstacle, where the push can meet another
        edge).  fcl is not used: its depths are per convex piece.
        """
        if count:
            self.checks += 1
        P = self.chain.keypoints(q)[0]
        n = self.chain.n
        by_link: list[list[Contact]] = [[] for _ in range(n)]
        if self.polygons:
            segs = shapely.linestrings(np.stack([P[:-1], P[1:]], axis=1))
            li, oi = self.tree.query(segs, predicate="dwithin", distance=self.r)
            for k, i in sorted(zip(li.tolist(), oi.tolist())):
                depth, direction = self._capsule_contact(i, P[k], P[k + 1], segs[k])
                by_link[k].append(Contact(k, i, depth, direction))
        out: list[Contact] = []
        for k in range(n):
            out.extend(by_link[k])
            out.extend(self._wall_contacts(P[k : k + 2], k))
        return out

    def _capsule_contact(self, i: int, a: np.ndarray, b: np.ndarray,
                         seg: shapely.LineString) -> tuple[float, np.ndarray]:
        r = self.r
        poly = self.polygons[i]
        d = float(shapely.distance(seg, poly))
        if d > 0:
            p_obst, p_robot = np.asarray(shapely.shortest_line(poly, seg).coords)
            return max(r - d, 0.0), (p_robot - p_obst) / d
        # S + t misses P  <=>  t lies outside M = P (+) (-S), i.e. (P - a) swept along a - b: for a
        # convex P the hull of both end copies, else their union with every edge swept (exact).
        V = self._edges[i][0]
        if self._convex[i]:
            M = shapely.convex_hull(shapely.multipoints(np.vstack([V - a, V - b])))
        else:
            v = b - a
            quads = [shapely.Polygon([e0 - a, e1 - a, e1 - b, e0 - b]) for e0, e1 in zip(V, np.roll(V, -1, axis=0))
                     if abs((e1 - e0)[0] * v[1] - (e1 - e0)[1] * v[0]) > 1e-15]
            M = shapely.union_all([shapely.Polygon(V - a), shapely.Polygon(V - b), *quads])
        t = np.asarray(shapely.shortest_line(M.boundary, shapely.Point(0.0, 0.0)).coords)[0]
        norm = float(np.hypot(*t))
        if norm <= 1e-15:  # only touching: push away from the polygon's centre
            c = np.asarray(poly.centroid.coords[0])
            t, norm = (a + b) / 2 - c, float(np.hypot(*((a + b) / 2 - c)))
            return r, t / norm if norm > 0 else np.array([1.0, 0.0])
        return r + norm, t / norm

    def keypoint_penetration(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For discs of radius r at ``points`` ``(m, 2)``: deepest penetration depth (0 when free)
        and the unit direction that pushes each disc out, both per point.

        Exact per obstacle: a centre outside the polygon at distance d gives depth ``r - d``
        along (centre - nearest point); a centre inside gives ``r + d`` towards the nearest
        boundary point (the minimal translation for a convex obstacle; for a non-convex one, a
        lower bound on it, as in :meth:`penetration`).  Overlapping obstacles: the deepest
        contact wins; walls count as obstacles (depth ``r - distance to the wall``, inwards).
        """
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        if self.backend == "kernel":
            return self._kernel_penetration(pts)
        r = self.r
        xmin, ymin, xmax, ymax = self.bounds
        walls = r - np.stack([pts[:, 0] - xmin, pts[:, 1] - ymin, xmax - pts[:, 0], ymax - pts[:, 1]], axis=1)
        w = np.argmax(walls, axis=1)
        depth = np.maximum(walls[np.arange(len(pts)), w], 0.0)
        direction = np.where((walls[np.arange(len(pts)), w] >= 0)[:, None], _WALL_DIRS[w], 0.0)
        if self.polygons and len(pts):
            pi_, oi = self.tree.query(shapely.points(pts), predicate="dwithin", distance=r)
            for m, i in zip(pi_.tolist(), oi.tolist()):
                dd, v = self._disc_contact(i, pts[m])
                if dd > depth[m] or (dd == depth[m] and not direction[m].any()):
                    depth[m], direction[m] = dd, v
        return depth, direction

    def _kernel_penetration(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        F, I = self._pack()
        out = np.empty((len(pts), 3))
        for m, (x, y) in enumerate(pts.tolist()):
            out[m] = self._kernel.disc_contact(x, y, F, I)
        return out[:, 0], out[:, 1:]

    def _disc_contact(self, i: int, p: np.ndarray) -> tuple[float, np.ndarray]:
        A, B, normals = self._edges[i]
        u = B - A
        t = np.clip(np.einsum("ij,ij->i", p - A, u) / np.einsum("ij,ij->i", u, u), 0.0, 1.0)
        near = A + t[:, None] * u
        dist = np.hypot(*(p - near).T)
        e = int(np.argmin(dist))
        d = float(dist[e])
        inside = bool(shapely.contains_xy(self.polygons[i], p[0], p[1]))
        if d <= 1e-15:  # on the boundary: out along the edge normal
            return self.r, normals[e]
        if inside:
            return self.r + d, (near[e] - p) / d
        return max(self.r - d, 0.0), (p - near[e]) / d


def check_endpoints(scenario: Scenario) -> None:
    """Raise :class:`ScenarioError` if the start or the goal is not a valid state (and say why).

    Examples
    --------
    >>> from scenarios import Robot, Scenario
    >>> s = Scenario("open", (0, 0, 4, 2), [], Robot((0.5, 0.5), 0.2), np.r_[0.5, 1, 0, 0], np.r_[3.5, 1, 0, 0])
    >>> check_endpoints(s)
    Traceback (most recent call last):
    ...
    scenarios.model.ScenarioError: <scenario>: goal: invalid goal state: the robot leaves the bounds ...
    """
    # the shapely backend: two states need no compiled kernel (`wsplan scenario check` starts fast)
    world = World(scenario, backend="shapely")
    for which, q in (("start", scenario.start), ("goal", scenario.goal)):
        reason = world.invalid_reason(q)
        if reason is not None:
            raise ScenarioError(scenario.source, which, f"invalid {which} state: {reason}")
