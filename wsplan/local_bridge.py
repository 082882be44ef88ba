"""A local joint-space bridge for a stretch the subdivision cannot free (a departure from the paper).

The paper repairs a colliding stretch by subdivision alone (Sections 3 and 5: "further
sub-divided if collisions were detected").  The trail pipeline (:mod:`wsplan.trail_pipeline`)
leaves gaps in its pools where the chain must reconfigure rather than follow its trail -- a chain
turning round from its start into the way it leaves by, or folding into its goal -- and has them
bridged by a coordinated stretch with that subdivision.  Where the subdivision gives up on such a
gap (the nested subdivisions run out, or no valid intermediate state is found), :func:`bridge`
searches a path between the gap's two states with a small bidirectional tree (RRT-Connect) in
joint space, sampling near them.  As in RRT-Connect, a tree grows towards every sample, valid or
not (a random state of a long chain almost always crosses itself: rejecting those would leave
the trees a few samples to grow by).  Every motion it keeps passes the judge's check
(:meth:`scenarios.World.check_motion`), and its path is shortened greedily before it is returned.
It is deterministic: the random stream is seeded from the two states.  The FindNextState
attempts (the paper's pipeline proper) never use it.

The planner counts the bridges it used in ``stats["local_bridges"]``; ``wsplan_paper`` never uses
one, and ``subdivision.bridge.max_steps=0`` switches them off for an ablation.
"""

from __future__ import annotations

import time
import zlib
from dataclasses import dataclass

import numba as nb
import numpy as np

from scenarios import World, kernel
from scenarios.options import POSITIVE, UNIT_INTERVAL, Range, option


@dataclass
class BridgeOptions:
    """Options of :func:`bridge`.

    max_steps: tree steps tried (each a motion checked, towards a random sample or in a connect)
        before giving up (0 = no bridges: the paper's subdivision alone).  The limit that binds,
        so that the result does not depend on the machine's speed.  (Measured: a failing bridge of
        a 4R chain costs about 0.05 s per 1000 steps here; on rooms_4r tuning seeds 0-99, 1000
        steps solved 96 of 96 and 500 solved 95, but 1000 made quick_rp_narrow_4r, whose failing
        pools try three bridges, 0.51 -> 0.8 s against the 1 s budget of ``make bench``.)
    max_seconds: wall time of one bridge (s), a safety cap; the planner's deadline also stops it.
    reach: the sampling region: base positions within ``reach`` chain lengths of the box around
        both states' key points (clipped to the world), every angle over its whole range.
    step_frac: the longest motion a tree grows by, as a fraction of the chain length (bound on
        the distance any key point travels, :meth:`scenarios.PlanarChain.sweep_bound`).
    goal_bias: probability that a sample is the other tree's root instead of a random state.
    """

    max_steps: int = option(500, bounds=Range(0))
    max_seconds: float = option(1.0, bounds=Range(0.0))
    reach: float = option(0.5, bounds=Range(0.0))
    step_frac: float = option(0.25, bounds=POSITIVE)
    goal_bias: float = option(0.1, bounds=UNIT_INTERVAL)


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


class _Tree:
    """States grown from one root, with their key points (the nearest-neighbour metric) and parents."""

    def __init__(self, q: np.ndarray, P: np.ndarray, capacity: int):
        self.Q = np.empty((capacity, len(q)))
        self.P = np.empty((capacity, P.size))
        self.parent = np.empty(capacity, dtype=int)
        self.size = 0
        self.add(q, P, -1)

    def add(self, q: np.ndarray, P: np.ndarray, parent: int) -> int:
        k = self.size
        self.Q[k], self.P[k], self.parent[k] = q, P.ravel(), parent
        self.size += 1
        return k

    def nearest(self, P: np.ndarray) -> int:
        return _nearest(self.P, self.size, P.ravel())

    def branch(self, k: int) -> list[np.ndarray]:
        """The states from the root to node k."""
        out = []
        while k >= 0:
            out.append(self.Q[k])
            k = self.parent[k]
        return out[::-1]


def bridge(world: World, qa: np.ndarray, qb: np.ndarray, options: BridgeOptions | None = None,
           deadline: float = float("inf")) -> np.ndarray | None:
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
    step = opts.step_frac * length
    F, I = world.kernel_arrays()
    pts = np.vstack([chain.keypoints(qa)[0], chain.keypoints(qb)[0]])
    xmin, ymin, xmax, ymax = world.bounds
    lo = np.maximum(pts.min(axis=0) - opts.reach * length, [xmin, ymin])
    hi = np.minimum(pts.max(axis=0) + opts.reach * length, [xmax, ymax])
    fixed = world.scenario.robot.base == "fixed"
    ang_lo = np.full(chain.n, -np.pi)
    ang_hi = np.full(chain.n, np.pi)
    if chain.limits is not None:
        ang_lo[1:], ang_hi[1:] = chain.limits[:, 0], chain.limits[:, 1]
    seed = zlib.crc32(np.concatenate([qa, qb]).round(9).tobytes())
    rng = np.random.default_rng(seed)

    q1, P1 = np.empty(len(qa)), np.empty(2 * (chain.n + 1))

    def keypoints(q: np.ndarray) -> np.ndarray:  # the kernel's layout: the x coordinates, then the y
        kernel.step_toward(q, q, 0.0, F, I, q1, P1)
        return P1.copy()

    capacity = opts.max_steps + 1  # every step adds at most one state
    from_a = _Tree(qa, keypoints(qa), capacity)  # the tree rooted at qa; the other is rooted at qb
    trees = [from_a, _Tree(qb, keypoints(qb), capacity)]
    steps = 0

    def extend(tree: _Tree, q_to: np.ndarray, P_to: np.ndarray) -> tuple[int, bool]:
        """Grow ``tree`` from its node nearest to q_to by one step towards it: (new node or -1, reached)."""
        nonlocal steps
        steps += 1
        k = tree.nearest(P_to)
        q0 = tree.Q[k]
        reached = kernel.step_toward(q0, q_to, step, F, I, q1, P1)
        if not world.check_motion(q0, q1):
            return -1, False
        return tree.add(q1, P1, k), reached

    while steps < opts.max_steps and time.perf_counter() < stop:
        a, b = trees
        if rng.random() < opts.goal_bias:
            q = b.Q[0].copy()
        else:
            q = np.empty(len(qa))
            q[:2] = qa[:2] if fixed else rng.uniform(lo, hi)
            q[2:] = rng.uniform(ang_lo, ang_hi)
        k, _ = extend(a, q, keypoints(q))
        if k >= 0:
            target, P_target = a.Q[k].copy(), a.P[k].copy()
            while steps < opts.max_steps and time.perf_counter() < stop:  # connect: b grows towards it
                j, reached = extend(b, target, P_target)
                if j < 0:
                    break
                if reached:
                    first, second = (a, b) if a is from_a else (b, a)
                    ka, kb = (k, j) if a is from_a else (j, k)
                    path = first.branch(ka) + second.branch(kb)[::-1][1:]
                    W = _shortened(world, np.stack(path), stop)
                    W[0], W[-1] = qa, qb
                    return W
        trees.reverse()
    return None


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
    """Compile (or load from numba's cache) the bridge's kernels at import, outside ``plan()``."""
    _nearest(np.zeros((2, 4)), 2, np.zeros(4))


_compile()
