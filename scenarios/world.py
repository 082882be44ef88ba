"""The collision world every planner and the judge share.

Validity (DESIGN.md): every capsule lies strictly inside the bounds, touches no obstacle,
non-adjacent capsules do not touch (when ``self_collision``), and the joint limits hold.

Three backends compute the same predicate, each a class of :mod:`scenarios.backends` behind one
interface, and are tested against each other and against an independent geometric reference
(tests/reference_geometry.py):

* ``"kernel"`` (default): the compiled numba kernel of :mod:`scenarios.kernel` -- one state,
  batches, motions (interpolated and checked inside the kernel, stopping at the first invalid
  state) and clearances, with a grid broad phase over the obstacle edges.
* ``"shapely"``: plain-float Python and GEOS, with a fast path for one state and for motions;
  batches use numpy kinematics, a vectorized ``dwithin`` per state and closed-form segment
  distances.  It needs no compiler or JIT, so commands that check a handful of states
  (``wsplan scenario check``) use it.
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

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import shapely

from .backends import BACKENDS, WALL_DIRS
from .capsules import link_distances, segment_distances
from .model import Scenario, ScenarioError
from .robot import PlanarChain

__all__ = ["Contact", "MotionCertificate", "World", "check_endpoints", "link_distances", "segment_distances"]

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

    BACKENDS = tuple(BACKENDS)

    MOTION_RULES = ("certified", "sampled")

    def __init__(self, scenario: Scenario, backend: str = "kernel", motions: str | None = None):
        if backend not in self.BACKENDS:
            raise ValueError(f"unknown collision backend {backend!r}; expected one of {', '.join(self.BACKENDS)}")
        # certificates need the kernel's clearances; the other backends stay independent checkers
        motions = motions or ("certified" if backend == "kernel" else "sampled")
        if motions not in self.MOTION_RULES or (motions == "certified" and backend != "kernel"):
            raise ValueError(f"motions={motions!r}: expected 'sampled', or 'certified' with the kernel backend")
        self.motions = motions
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
        self._dof = 2 + n
        # the kernel's packed world: the checker of the kernel backend; for the others only
        # the motion certificate uses it (built on first use)
        self._packed: tuple[np.ndarray, np.ndarray] | None = None
        self.floor = 1e-9 * float(max(self.bounds[2] - self.bounds[0], self.bounds[3] - self.bounds[1]))
        self._backend = BACKENDS[backend](self)  # the checker (scenarios.backends)
        self._F, self._I = self._packed if backend == "kernel" else (None, None)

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
        """States checked so far (the kernel counts its own, :func:`scenarios.kernel.checks`)."""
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
            put("obstacle", self._backend.obstacle_hits(P))
        ii, jj = self._self_pairs
        if len(ii) and len(P):
            d = segment_distances(P[:, ii], P[:, ii + 1], P[:, jj], P[:, jj + 1])
            put("self", np.any(d <= 2 * r, axis=1))
        return out

    def is_valid_batch(self, Q: np.ndarray) -> np.ndarray:
        """Validity of every configuration in ``Q`` ``(N, 2+n)`` -> bool ``(N,)``."""
        return self._backend.valid_batch(Q)

    def is_valid(self, q: np.ndarray) -> bool:
        """Validity of one configuration: the call OMPL makes per sample (fast path, no batching)."""
        return self._backend.valid_one(q)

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
        return self._backend.check_motion(qa, qb)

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
        return self._backend.clearance_batch(Q)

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

    def _wall_contacts(self, points: np.ndarray, part: int) -> list[Contact]:
        """Contacts of the discs at ``points`` (a capsule's two ends, or one disc) with the walls."""
        xs, ys = points[:, 0].tolist(), points[:, 1].tolist()
        xmin, ymin, xmax, ymax = self.bounds.tolist()
        r = self.r
        depths = (r - (min(xs) - xmin), r - (min(ys) - ymin), r - (xmax - max(xs)), r - (ymax - max(ys)))
        return [Contact(part, -(w + 1), float(d), WALL_DIRS[w].copy()) for w, d in enumerate(depths) if d >= 0]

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
        return self._backend.keypoint_penetration(np.atleast_2d(np.asarray(points, dtype=float)))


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
