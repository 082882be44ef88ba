"""An OMPL problem built from a scenario: state space, validity checker, motion validator, conversions.

State space (a ``CompoundStateSpace``, one subspace per coordinate group):

* base ``(x, y)``: ``RealVectorStateSpace(2)`` bounded by the workspace shrunk by the link
  radius (key point 0 can never be closer than ``r`` to a wall).  A fixed base has no
  subspace: ``(x, y)`` are re-inserted from ``scenario.start`` when converting.
* ``a1`` and every unlimited joint: ``SO2StateSpace`` (OMPL interpolates the short way round,
  exactly what the judge's ``motion_delta`` does).
* a limited joint: ``RealVectorStateSpace(1)`` bounded by its ``joint_limits`` pair.

Metric.  OMPL's compound distance is the *weighted sum* of the subspace distances.  The
weights make it an upper bound on the mean key-point travel: the base weighs 1 (every key
point moves by the base displacement) and angle ``j`` weighs the mean over the ``n + 1`` key
points of the arm length that angle swings (``sum_{k>=j} sum_{i=j..k} l_i / (n+1)``).  So
the optimizing planners minimize a proxy of ``sweep_length / (n+1)``, the paper's objective.

Collision checking.  Every state is checked by :class:`scenarios.World` (which counts checks).
Every motion is checked by :class:`WorldMotionValidator`, a Python ``MotionValidator`` that
checks the judge's own interpolation with the world's motion rule: certified free of collision
everywhere (the default, what the judge requires) or valid at the δ = width/4 samples -- so
OMPL, its path simplifier (which checks through the validator) and the judge agree on every
edge.  With the world's compiled kernel (the default) a callback does two things: one
``StateSpace.serialize`` call copies the compound state, as doubles in subspace order
``[x, y, a1..an]`` (a fixed base: ``[a1..an]``), into a preallocated numpy buffer, and one
kernel call checks it (a motion: interpolates and checks inside the kernel, stopping at the
first invalid state).  That is ~0.1 us of conversion instead of ~4 us for reading the
subspaces one by one (:meth:`Layout.to_q`, kept for paths and for other backends).  (The ompl
2.0.1 trampoline forwards the ``lastValid`` variant of ``checkMotion`` to the plain one without
filling ``lastValid``; planners that use it, e.g. KPIECE1, then simply never keep a partial
motion.)  The longest-valid-segment fraction is also set from δ, for the few OMPL internals that
interpolate without the validator.

A Python exception inside a callback that C++ calls can kill the process, so every callback
catches everything, counts it in ``OmplProblem.counters.errors`` and answers "invalid".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import ompl.base as ob
import ompl.geometric as og

from scenarios import PlanarChain, Scenario, World, wrap_angle


def _pointer_capsule(address: int):
    """A PyCapsule wrapping a raw address, as nanobind's ``void *`` argument caster accepts it
    (it reads capsules named ``nb_handle``); ``StateSpace.serialize`` writes through it."""
    import ctypes

    new = ctypes.pythonapi.PyCapsule_New
    new.restype = ctypes.py_object
    new.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p]
    return new(address, b"nb_handle", None)


class StateBuffer:
    """A configuration buffer that ``space.serialize(buffer.capsule, state)`` fills in one call.

    The compound state serializes its subspaces in order, each as doubles: base ``(x, y)``
    when mobile, then one double per angle (SO2 value or bounded real), exactly ``q``'s
    layout; a fixed base keeps ``(x, y)`` written once and receives only the angles.
    """

    def __init__(self, space: ob.StateSpace, layout: "Layout"):
        self.q = np.zeros(2 + layout.n)
        self.q[:2] = layout.fixed_base
        skip = 0 if layout.mobile else 2
        if space.getSerializationLength() != 8 * (len(self.q) - skip):
            raise ValueError("the state space does not serialize as one double per coordinate")
        self.capsule = _pointer_capsule(self.q.ctypes.data + 8 * skip)


@dataclass(frozen=True)
class Layout:
    """How a configuration ``q = [x, y, a1..an]`` maps onto the compound state's subspaces."""

    mobile: bool
    n: int
    wraps: tuple[bool, ...]  # per angle a1..an: SO2 (True) or bounded real (False)
    fixed_base: tuple[float, float]

    @property
    def angle_offset(self) -> int:
        """Index of the first angle subspace."""
        return 1 if self.mobile else 0

    def to_q(self, s) -> np.ndarray:
        """An OMPL compound state -> configuration (angles as OMPL stores them, SO2 in [-pi, pi))."""
        q = np.empty(2 + self.n)
        if self.mobile:
            base = s[0]
            q[0], q[1] = base[0], base[1]
        else:
            q[0], q[1] = self.fixed_base
        off = self.angle_offset
        for j, w in enumerate(self.wraps):
            sub = s[off + j]
            q[2 + j] = sub.value if w else sub[0]
        return q

    def set_state(self, s, q: np.ndarray) -> None:
        """Write configuration ``q`` into an allocated OMPL state (wrapping angles to [-pi, pi))."""
        if self.mobile:
            base = s[0]
            base[0], base[1] = float(q[0]), float(q[1])
        off = self.angle_offset
        for j, w in enumerate(self.wraps):
            sub = s[off + j]
            if w:
                sub.value = float(wrap_angle(q[2 + j]))
            else:
                sub[0] = float(q[2 + j])


class WorldMotionValidator(ob.MotionValidator):
    """OMPL motion validator that checks every motion with ``World.check_motion`` (the judge's δ rule).

    It holds no reference to the ``SpaceInformation`` (only the layout and the world), so no
    reference cycle runs through C++ where Python's collector cannot see it.
    """

    def __init__(self, si: ob.SpaceInformation, problem_counters: "Counters", layout: Layout, world: World,
                 coarse_steps: int | None = None):
        super().__init__(si)
        self.counters = problem_counters
        self.layout = layout
        self.world = world
        self.coarse_steps = coarse_steps
        self._kernel = None
        if world.backend == "kernel":
            from scenarios import kernel

            space = si.getStateSpace()
            certified = world.motions == "certified"
            motion, extra = ((kernel.check_motion_certified, (world.floor, np.empty(3))) if certified
                             else (kernel.check_motion, ()))
            self._kernel = (space.serialize, StateBuffer(space, layout), StateBuffer(space, layout),
                            motion, *world.kernel_arrays(), extra)

    def checkMotion(self, s1, s2, *_last_valid) -> bool:  # noqa: N802 (OMPL's name)
        c = self.counters
        c.motions += 1
        try:
            if self._kernel is not None and self.coarse_steps is None:
                serialize, a, b, motion, F, I, extra = self._kernel
                serialize(a.capsule, s1)
                serialize(b.capsule, s2)
                ok = motion(a.q, b.q, F, I, *extra)
                if not ok:
                    c.invalid_motions += 1
                return ok
            qa, qb = self.layout.to_q(s1), self.layout.to_q(s2)
            if self.coarse_steps is None:
                ok = self.world.check_motion(qa, qb)
            else:  # test-only: a deliberately loose resolution the judge must catch
                states = self.world.chain.interpolate(qa, qb, steps=self.coarse_steps)
                ok = bool(np.all(self.world.is_valid_batch(states)))
        except Exception:  # noqa: BLE001 -- an exception escaping into C++ can kill the process
            c.errors += 1
            return False
        if not ok:
            c.invalid_motions += 1
        return ok


@dataclass
class Counters:
    motions: int = 0
    invalid_motions: int = 0
    errors: int = 0


class KeypointProjection(ob.ProjectionEvaluator):
    """2-D projection for KPIECE-style planners: the base (mobile) or the tip (fixed base) position."""

    def __init__(self, space: ob.StateSpace, layout: Layout, chain: PlanarChain, cell: float, counters: Counters):
        super().__init__(space)
        self.layout = layout
        self.chain = chain
        self.counters = counters
        self.setCellSizes(0, cell)
        self.setCellSizes(1, cell)

    def getDimension(self) -> int:  # noqa: N802
        return 2

    def project(self, state, out) -> None:
        try:
            if self.layout.mobile:
                out[0], out[1] = state[0][0], state[0][1]
            else:
                p = self.chain.keypoints(self.layout.to_q(state))[0, -1]
                out[0], out[1] = p[0], p[1]
        except Exception:  # noqa: BLE001
            self.counters.errors += 1
            out[0], out[1] = 0.0, 0.0


def state_validity_checker(layout: Layout, world: World, counters: Counters,
                           space: ob.StateSpace | None = None) -> Callable[[Any], bool]:
    """The OMPL validity callback: the world's check of the state, errors counted as invalid.

    With the kernel backend and the ``space`` the states come from, the state is serialized
    into a buffer and checked by the kernel; otherwise converted with :meth:`Layout.to_q` and
    checked by ``World.is_valid``.
    """
    if space is not None and world.backend == "kernel":
        from scenarios import kernel

        buffer, serialize, valid = StateBuffer(space, layout), space.serialize, kernel.valid_one
        capsule, q, (F, I) = buffer.capsule, buffer.q, world.kernel_arrays()

        def is_state_valid_kernel(s) -> bool:
            try:
                serialize(capsule, s)
                return valid(q, F, I)
            except Exception:  # noqa: BLE001 -- an exception escaping into C++ can kill the process
                counters.errors += 1
                return False

        return is_state_valid_kernel
    to_q, is_valid = layout.to_q, world.is_valid

    def is_state_valid(s) -> bool:
        try:
            return is_valid(to_q(s))
        except Exception:  # noqa: BLE001 -- an exception escaping into C++ can kill the process
            counters.errors += 1
            return False

    return is_state_valid


class OmplProblem:
    """The OMPL objects for one scenario.  Build it only after seeding OMPL's RNG."""

    def __init__(self, scenario: Scenario, world: World | None = None, coarse_steps: int | None = None,
                 weights: tuple[float, ...] | None = None):
        self.scenario = scenario
        self.world = world or World(scenario)
        self.chain = self.world.chain
        robot = scenario.robot
        n = robot.n_links
        mobile = robot.base == "mobile"
        wraps = tuple(bool(w) for w in self.chain.wraps)
        self.layout = Layout(mobile, n, wraps, (float(scenario.start[0]), float(scenario.start[1])))
        self.counters = Counters()
        self.angle_weights = (np.asarray(weights, dtype=float) if weights is not None
                              else self.chain.angle_weights)
        if self.angle_weights.shape != (n,) or np.any(self.angle_weights <= 0):
            raise ValueError(f"weights must be {n} positive numbers, one per angle")

        self.space = ob.CompoundStateSpace()
        self._subspaces = []  # keep Python references alive next to the C++ ones
        if mobile:
            xmin, ymin, xmax, ymax = (float(v) for v in scenario.bounds)
            r = robot.radius
            base = ob.RealVectorStateSpace(2)
            b = ob.RealVectorBounds(2)
            b.setLow(0, xmin + r)
            b.setHigh(0, xmax - r)
            b.setLow(1, ymin + r)
            b.setHigh(1, ymax - r)
            base.setBounds(b)
            self.space.addSubspace(base, 1.0)
            self._subspaces.append((base, b))
        for j in range(n):
            if wraps[j]:
                sub = ob.SO2StateSpace()
                self._subspaces.append(sub)
            else:
                lo, hi = robot.joint_limits[j - 1]
                sub = ob.RealVectorStateSpace(1)
                b = ob.RealVectorBounds(1)
                b.setLow(0, float(lo))
                b.setHigh(0, float(hi))
                sub.setBounds(b)
                self._subspaces.append((sub, b))
            self.space.addSubspace(sub, float(self.angle_weights[j]))
        self.space.setup()

        self.si = ob.SpaceInformation(self.space)
        # A closure over the world only: a bound method would make si -> checker -> self -> si, a
        # cycle through C++ that Python's collector cannot break (nanobind then reports leaks).
        self.si.setStateValidityChecker(state_validity_checker(self.layout, self.world, self.counters, self.space))
        self.motion_validator = WorldMotionValidator(self.si, self.counters, self.layout, self.world, coarse_steps)
        self.si.setMotionValidator(self.motion_validator)
        # The δ rule in OMPL's own terms: a metric step d moves a key point at most
        # max(1, lever_j / w_j) * d, so segments of delta / that length are δ-safe.
        lever = np.cumsum(self.chain.lengths[::-1])[::-1]
        stretch = max(1.0, float(np.max(lever / self.angle_weights)))
        self.valid_segment_length = robot.delta / stretch
        self.space.setLongestValidSegmentFraction(min(1.0, self.valid_segment_length / self.space.getMaximumExtent()))
        self.si.setup()

        self.start = self.state(scenario.start)
        self.goal = self.state(scenario.goal)
        self.pdef = ob.ProblemDefinition(self.si)
        self.pdef.setStartAndGoalStates(self.start, self.goal)

    # ------------------------------------------------------------------ conversions
    def state(self, q: np.ndarray):
        s = self.space.allocState()
        self.layout.set_state(s, np.asarray(q, dtype=float))
        return s

    def path_to_waypoints(self, path: og.PathGeometric) -> np.ndarray:
        """OMPL path -> waypoints: no interpolation; endpoints replaced by the exact start and goal.

        Wrapping angles are unwrapped step by step (the short way, as OMPL and the judge move),
        which changes no motion but keeps the file continuous.
        """
        m = path.getStateCount()
        W = np.array([self.layout.to_q(path.getState(i)) for i in range(m)]).reshape(m, 2 + self.layout.n)
        if m == 0:
            return W
        W[0] = self.scenario.start
        W = self.chain.unwrap_path(W)
        W[-1] = self.scenario.goal
        return W

    def projection(self, cells: int = 20) -> KeypointProjection:
        xmin, ymin, xmax, ymax = self.scenario.bounds
        cell = max(xmax - xmin, ymax - ymin) / cells
        return KeypointProjection(self.space, self.layout, self.chain, cell, self.counters)

    def graph_size(self, planner) -> tuple[int, int]:
        """Vertices and edges of the planner's graph (``PlannerData``)."""
        data = ob.PlannerData(self.si)
        planner.getPlannerData(data)
        return int(data.numVertices()), int(data.numEdges())

    def path_cost(self, path: og.PathGeometric) -> float:
        """Length of an OMPL path in the planner's metric."""
        return float(path.length()) if path.getStateCount() else math.inf
