"""A local joint-space bridge for a stretch the subdivision cannot free (a departure from the paper).

The paper repairs a colliding stretch by subdivision alone (Sections 3 and 5: "further
sub-divided if collisions were detected").  The trail pipeline (:mod:`wsplan.pipelines.trails`)
leaves gaps in its pools where the chain must reconfigure rather than follow its trail -- a chain
turning round from its start into the way it leaves by, or folding into its goal -- and has them
bridged by a coordinated stretch with that subdivision.  Where the subdivision gives up on such a
gap (the nested subdivisions run out, or no valid intermediate state is found), :func:`bridge`
searches a path between the gap's two states with a small bidirectional tree (RRT-Connect) in
joint space, sampling near them.  As in RRT-Connect, a tree grows towards every sample, valid or
not (a random state of a long chain almost always crosses itself: rejecting those would leave
the trees a few samples to grow by).  Every motion it keeps passes the judge's check
(:meth:`scenarios.World.check_motion`), and its path is shortened greedily before it is returned.
It is deterministic: the random stream (numba's) is seeded from the two states.  The search runs
compiled (:func:`_grow`, on the kernel's step and certified motion check), 50 tree steps between
looks at the deadline.  It joins the gaps of pools only: the trail
pools, and a fixed base's joint-space pool (:func:`wsplan.pipelines.attempts.joint_motion`) and
FindNextState pools (the planner's ``drag_pools``); ``wsplan_paper`` never uses it.

The planner counts the bridges it used in ``stats["local_bridges"]``; ``wsplan_paper`` never uses
one, and ``subdivision.bridge.max_steps=0`` switches them off for an ablation.

:func:`search` is the same search from start to goal over the whole world, restarted afresh (a new
random stream, the next step length) every thousand steps: the planner's last resort
(``joint_search``), also a departure.  A bidirectional tree whose roots sit in cramped
configurations grows by few of its long steps and stalls; its time to a path is heavy-tailed, and
restarts cut the tail.  Its trees find the node nearest to a sample by OMPL's weighted joint
metric, not by the key points (the bridges' metric): a node whose key points lie near a random
state's is seldom one a short motion joins to it.  The bridges keep the key-point metric, which
gives them shorter paths.
"""

from __future__ import annotations

import math
import time
import zlib
from dataclasses import dataclass

import numba as nb
import numpy as np

from scenarios import World, kernel
from scenarios.options import POSITIVE, UNIT_INTERVAL, Range, option
from wsplan.core.compiled import at_import

METRICS = ("keypoints", "joints")  # the trees' nearest-neighbour metrics (see BridgeOptions)


@dataclass
class BridgeOptions:
    """Options of :func:`bridge`.

    max_steps: tree steps tried (each a motion checked, towards a random sample or in a connect)
        before giving up (0 = no bridges: the paper's subdivision alone).  The limit that binds,
        so that the result does not depend on the machine's speed.
    max_seconds: wall time of one bridge (s), a safety cap; the planner's deadline also stops it.
    reach: the sampling region: base positions within ``reach`` chain lengths of the box around
        both states' key points (clipped to the world), every angle over its whole range.
    step_frac: the longest motion a tree grows by, as a fraction of the chain length (bound on
        the distance any key point travels, :meth:`scenarios.PlanarChain.sweep_bound`).
    goal_bias: probability that a sample is the other tree's root instead of a random state.
    metric: how a tree finds its node nearest to a sample: "keypoints", the Euclidean distance
        between the key points; "joints", the weighted joint metric of OMPL's planners (the base's
        distance plus each angle's, weighted by :attr:`scenarios.PlanarChain.angle_weights`).
    """

    max_steps: int = option(500, bounds=Range(0))
    max_seconds: float = option(1.0, bounds=Range(0.0))
    reach: float = option(0.5, bounds=Range(0.0))
    step_frac: float = option(0.25, bounds=POSITIVE)
    goal_bias: float = option(0.1, bounds=UNIT_INTERVAL)
    metric: str = option("keypoints", choices=METRICS)


@dataclass
class SearchOptions:
    """Options of :func:`search`.

    restart_steps: tree steps of one search before it restarts afresh (0 = no search at all).
    step_fracs: the longest motion a tree grows by, as a fraction of the chain length, one per
        restart in turn (a long step crosses open space in few motions; a shorter one gets out of
        cramped configurations).
    goal_bias: probability that a sample is the other tree's root instead of a random state.
    metric: the trees' nearest-neighbour metric (:class:`BridgeOptions`).
    """

    restart_steps: int = option(1000, bounds=Range(0))
    step_fracs: tuple[float, ...] = option((1.0, 1.5), bounds=POSITIVE)
    goal_bias: float = option(0.1, bounds=UNIT_INTERVAL)
    metric: str = option("joints", choices=METRICS)


@nb.njit(cache=True)
def _nearest(P, size, p):
    """Index of the row of ``P[:size]`` nearest to ``p`` (Euclidean)."""
    best, k = np.inf, 0
    for i in range(size):
        d = 0.0
        for j in range(P.shape[1]):
            e = P[i, j] - p[j]
            d += e * e
        if d < best:
            best, k = d, i
    return k


@nb.njit(cache=True)
def _nearest_joint(Q, size, q, wq, I):
    """Index of the row of ``Q[:size]`` nearest to ``q`` in the weighted joint metric (OMPL's
    compound one: the base's Euclidean distance plus ``wq[k]`` times each angle's distance)."""
    n = Q.shape[1] - 2
    best, k = np.inf, 0
    for i in range(size):
        d = math.hypot(Q[i, 0] - q[0], Q[i, 1] - q[1])
        for j in range(n):
            e = Q[i, 2 + j] - q[2 + j]
            if kernel.wraps(I, j):
                e = kernel.wrap(e)
            d += wq[j] * abs(e)
            if d >= best:
                break
        if d < best:
            best, k = d, i
    return k


@nb.njit(cache=True)
def _seed(seed):
    np.random.seed(seed)


@nb.njit(cache=True)
def _extend(Q, P, parent, size, t, q_to, P_to, step, wq, F, I, floor, q1, P1, cert):
    """Grow tree ``t`` from its node nearest to q_to (by key points, or by the weighted joint metric
    ``wq`` when it is not empty) by one step towards it (a motion the judge's rule accepts): (new
    node or -1, reached)."""
    k = _nearest(P[t], size[t], P_to) if wq.shape[0] == 0 else _nearest_joint(Q[t], size[t], q_to, wq, I)
    reached = kernel.step_toward(Q[t, k], q_to, step, F, I, q1, P1)
    if not kernel.check_motion_certified(Q[t, k], q1, F, I, floor, cert):
        return -1, False
    j = size[t]
    Q[t, j], P[t, j], parent[t, j] = q1, P1, k
    size[t] += 1
    return j, reached


@nb.njit(cache=True)
def _grow(Q, P, parent, size, state, lo, hi, ang_lo, ang_hi, fixed, step, goal_bias, max_steps, wq, chunk, F, I,
          floor):
    """RRT-Connect rounds until ``state[0]`` (the steps taken) reaches ``chunk`` or ``max_steps``, or the
    trees meet: then ``state[2], state[3]`` are the meeting nodes of tree 0 and tree 1 and True is
    returned.  ``state[1]`` is the tree that samples next (during a connect: the tree that sampled).
    A connect that reaches ``chunk`` is left for the next call to resume (``state[4]`` = 1, towards
    node ``state[5]`` of tree ``state[1]``): one connect can take hundreds of steps, and the caller
    must see the deadline every ``chunk`` steps.  Tree 0 is rooted at qa, tree 1 at qb."""
    dof = Q.shape[2]
    n = dof - 2
    q, Pq = np.empty(dof), np.empty(P.shape[2])
    q1, P1 = np.empty(dof), np.empty(P.shape[2])
    target, P_target, cert = np.empty(dof), np.empty(P.shape[2]), np.empty(3)
    stop = min(chunk, max_steps)
    while True:
        a = state[1]
        b = 1 - a
        if state[4] == 1:  # connect: the other tree grows towards node state[5] of the tree that sampled
            target[:], P_target[:] = Q[a, state[5]], P[a, state[5]]
            while state[0] < max_steps:
                if state[0] >= stop:
                    return False  # resumed by the next call
                state[0] += 1
                j, reached = _extend(Q, P, parent, size, b, target, P_target, step, wq, F, I, floor, q1, P1, cert)
                if j < 0:
                    break
                if reached:
                    state[2], state[3] = (state[5], j) if a == 0 else (j, state[5])
                    return True
            state[4] = 0
            state[1] = b
            continue
        if state[0] >= stop:
            return False
        if np.random.random() < goal_bias:
            q[:] = Q[b, 0]
        else:
            for k in range(2):
                q[k] = Q[0, 0, k] if fixed else np.random.uniform(lo[k], hi[k])
            for k in range(n):
                q[2 + k] = np.random.uniform(ang_lo[k], ang_hi[k])
        kernel.step_toward(q, q, 0.0, F, I, q1, Pq)  # the sample's key points (the nearest-node metric)
        state[0] += 1
        k, _ = _extend(Q, P, parent, size, a, q, Pq, step, wq, F, I, floor, q1, P1, cert)
        if k >= 0:
            state[4], state[5] = 1, k
        else:
            state[1] = b


def bridge(world: World, qa: np.ndarray, qb: np.ndarray, options: BridgeOptions | None = None,
           deadline: float = float("inf"), salt: int = 0) -> np.ndarray | None:
    """A valid waypoint path ``qa -> qb`` (both ends exact), or None when none was found in budget.

    Parameters
    ----------
    world : scenarios.World
        The collision world; every motion of the result passes its :meth:`~scenarios.World.check_motion`.
    qa, qb : ndarray
        Valid configurations ``(dof,)``.
    options : BridgeOptions, optional
    deadline : float
        ``time.perf_counter()`` time at which to give up.
    salt : int
        Mixed into the seed of the random stream (another ``salt``, another search).

    Returns
    -------
    ndarray ``(N, dof)`` or None

    Examples
    --------
    A rod turned round in an open box (the straight motion is valid; the bridge finds one too):

    >>> import numpy as np
    >>> from scenarios import Robot, Scenario, World
    >>> s = Scenario("open", (0, 0, 4, 4), [], Robot((1.0,), 0.2), np.r_[1.5, 2, 0.0], np.r_[2.5, 2, 3.0])
    >>> W = bridge(World(s), s.start, s.goal)
    >>> bool(np.array_equal(W[0], s.start) and np.array_equal(W[-1], s.goal))
    True
    """
    opts = options or BridgeOptions()
    if opts.max_steps < 1:
        return None
    qa, qb = np.ascontiguousarray(qa, dtype=float), np.ascontiguousarray(qb, dtype=float)
    chain = world.chain
    stop = min(deadline, time.perf_counter() + opts.max_seconds)
    if world.check_motion(qa, qb):
        return np.stack([qa, qb])
    length = float(chain.lengths.sum())
    F, I = world.kernel_arrays()
    pts = np.vstack([chain.keypoints(qa)[0], chain.keypoints(qb)[0]])
    xmin, ymin, xmax, ymax = world.bounds
    lo = np.maximum(pts.min(axis=0) - opts.reach * length, [xmin, ymin])
    hi = np.minimum(pts.max(axis=0) + opts.reach * length, [xmax, ymax])
    ang_lo = np.full(chain.n, -np.pi)
    ang_hi = np.full(chain.n, np.pi)
    if chain.limits is not None:
        ang_lo[1:], ang_hi[1:] = chain.limits[:, 0], chain.limits[:, 1]
    _seed(zlib.crc32(np.concatenate([qa, qb]).round(9).tobytes(), salt))
    capacity = opts.max_steps + 1  # every step adds at most one state
    Q = np.empty((2, capacity, len(qa)))
    P = np.empty((2, capacity, 2 * (chain.n + 1)))  # key points as the kernel lays them out: x's, then y's
    parent = np.full((2, capacity), -1, dtype=np.int64)
    size = np.ones(2, dtype=np.int64)
    for t, q in enumerate((qa, qb)):
        Q[t, 0] = q
        kernel.step_toward(q, q, 0.0, F, I, np.empty(len(q)), P[t, 0])
    # steps taken, tree that samples next, meeting nodes, a connect under way and its target node
    state = np.zeros(6, dtype=np.int64)
    args = (lo, hi, ang_lo, ang_hi, world.scenario.robot.base == "fixed", opts.step_frac * length, opts.goal_bias,
            opts.max_steps, chain.angle_weights if opts.metric == "joints" else np.empty(0))
    while state[0] < opts.max_steps and time.perf_counter() < stop:
        # a chunk of steps at a time, so that the deadline is looked at every few milliseconds
        if _grow(Q, P, parent, size, state, *args, state[0] + _CHUNK, F, I, world.floor):
            path = _branch(Q[0], parent[0], state[2])[::-1] + _branch(Q[1], parent[1], state[3])[1:]
            W = _shortened(world, np.stack(path), stop)
            W[0], W[-1] = qa, qb
            return W
    return None


_CHUNK = 50  # tree steps between deadline checks


def search(world: World, qa: np.ndarray, qb: np.ndarray, options: SearchOptions | None,
           deadline: float) -> np.ndarray | None:
    """A valid waypoint path ``qa -> qb`` found by :func:`bridge` over the whole world, restarted
    every ``restart_steps`` steps with a new random stream and the next of ``step_fracs``, until
    ``deadline`` (``time.perf_counter()`` time; required, as a search with no path would never end);
    None if there is none by then (or ``restart_steps`` is 0, or no ``step_fracs``).

    Examples
    --------
    A rod that must go round a wall:

    >>> import numpy as np
    >>> from scenarios import Robot, Scenario, World
    >>> s = Scenario("wall", (0, 0, 4, 4), [[(1.8, 0.0), (2.2, 0.0), (2.2, 3.0), (1.8, 3.0)]],
    ...              Robot((1.0,), 0.1), np.r_[1.0, 1.0, 1.5], np.r_[3.0, 1.0, 1.5])
    >>> W = search(World(s), s.start, s.goal, None, time.perf_counter() + 5.0)
    >>> bool(np.array_equal(W[0], s.start) and np.array_equal(W[-1], s.goal))
    True
    """
    opts = options or SearchOptions()
    if opts.restart_steps < 1 or not opts.step_fracs:
        return None
    big = float(np.hypot(*np.subtract(world.bounds[2:], world.bounds[:2])) / world.chain.lengths.sum())
    restart = 0
    while time.perf_counter() < deadline:
        step = opts.step_fracs[restart % len(opts.step_fracs)]
        one = BridgeOptions(max_steps=opts.restart_steps, max_seconds=float("inf"), reach=big, step_frac=step,
                            goal_bias=opts.goal_bias, metric=opts.metric)
        W = bridge(world, qa, qb, one, deadline, salt=restart)
        if W is not None:
            return W
        restart += 1
    return None


def _branch(Q: np.ndarray, parent: np.ndarray, k: int) -> list[np.ndarray]:
    """The states from node k of a tree to its root."""
    out = []
    while k >= 0:
        out.append(Q[k])
        k = parent[k]
    return out


def _shortened(world: World, W: np.ndarray, stop: float) -> np.ndarray:
    """Greedy shortcut: from each kept state, the farthest later state it reaches by one valid
    motion; at ``stop`` (perf_counter time) the rest of the path is kept as it is."""
    out, i = [W[0]], 0
    while i < len(W) - 1:
        j = len(W) - 1
        while j > i + 1 and (time.perf_counter() > stop or not world.check_motion(W[i], W[j])):
            j = i + 1 if time.perf_counter() > stop else j - 1
        out.append(W[j])
        i = j
    return np.stack(out)


def _compile() -> None:
    """Compile (or load from numba's cache) the bridge's search at import, outside ``plan()``."""
    from scenarios import Robot, Scenario

    s = Scenario("warm-up", (0, 0, 4, 4), [[(1.8, 1.0), (2.2, 1.0), (2.2, 3.0), (1.8, 3.0)]], Robot((0.8,), 0.2),
                 np.r_[1.0, 2.0, 0.0], np.r_[3.0, 2.0, 0.0])
    bridge(World(s), s.start, s.goal, BridgeOptions(max_steps=20))


at_import(__name__, _compile)
