"""Random joint-space shortcuts over the finished path -- not a step of the paper.

The paper's length objective (Section 4.1, :mod:`wsplan.realize.coordination`) shortens the key-point
paths between consecutive intermediate states, and the final shortening pass
(:meth:`wsplan.realize.subdivision.Realizer.shortcut`) over longer spans of them; both move every key
point at once.  What they leave is what the baselines' ``PathSimplifier`` takes off a sampled
path: one joint that swings out and back while the others are already right.  This pass does
what OMPL's ``partialShortcutPath`` does, by the judge's rule:

1. the path gets ``waypoints`` waypoints, points put inside its motions in proportion to their
   δ steps (the waypoints it had all stay);
2. each of ``tries`` random tries takes two waypoints i < j and a set of coordinates -- all of
   them (``full_share`` of the tries) or a random subset -- and moves those coordinates of the
   waypoints between i and j onto the straight motion from i to j, the others unchanged;
3. a try stands when the key points' straight moves between its waypoints (a proxy for the
   sweep) get shorter, its inner waypoints are valid, and its motions pass the judge's check
   (:func:`scenarios.kernel.check_paths`: δ samples, then certificates).

At the end the motions that were only cut into pieces (no try changed them) become their
original motion again; the rest were all checked.  The result replaces the path only when its
sweep (:func:`wsplan.core.motion_check.motion_sweeps`, the judge's measure) is shorter.  The tries run
in compiled chunks with the deadline checked between them; the random stream is seeded with a
constant, so the pass is deterministic but for the budget.

Examples
--------
>>> import numpy as np
>>> from scenarios import Robot, Scenario, World, sweep_length
>>> s = Scenario("open", (0, 0, 8, 4), [], Robot((0.5, 0.5), 0.2), np.r_[1, 2, 0, 0], np.r_[5, 2, 0, 0])
>>> world = World(s)
>>> detour = np.array([s.start, [2, 2, 1.5, 0], [3, 2, -1.5, 0], s.goal])  # the first joint swings
>>> out = shortcut_path(world, detour, JointShortcutOptions())
>>> bool(sweep_length(s, out.waypoints, world) < sweep_length(s, detour, world))
True
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from scenarios import World, kernel
from scenarios.options import UNIT_INTERVAL, Range, option
from wsplan.core.compiled import at_import
from wsplan.core.motion_check import check_paths, path_sweep

_CHUNK = 100  # tries per compiled call: the deadline is checked between calls (~1-5 ms each)
_SEED = 12345


@dataclass
class JointShortcutOptions:
    """Options of :func:`shortcut_path`.

    tries: most random shortcut tries (0 = no pass).
    stall_tries: the pass stops once its last ``stall_tries`` tries (whole chunks of 100) took less than ``min_gain``
        of the path's sweep (its straight key-point moves) off it: most paths stop gaining
        after a few hundred tries, a few (a chain that swung wide through a door) keep gaining.
    min_gain: see ``stall_tries`` (relative to the key points' straight moves along the path the tries start from).
    waypoints: waypoints of the path the tries work on (points put inside its motions).
    full_share: share of the tries that move all coordinates (the rest: a random subset).
    """

    tries: int = option(3000, bounds=Range(0))
    stall_tries: int = option(300, bounds=Range(1))
    min_gain: float = option(5e-4, bounds=Range(0.0))
    waypoints: int = option(120, bounds=Range(3))
    full_share: float = option(0.5, bounds=UNIT_INTERVAL)


@dataclass
class ShortcutResult:
    """The path after the pass (the input itself when no shorter valid path was found)."""

    waypoints: np.ndarray
    tries: int  # tries made (fewer than asked when the deadline came first)
    accepted: int  # tries that stood (the input still comes back when their path is not shorter: see sweep_after)
    sweep_before: float
    sweep_after: float
    # (perf_counter time, path) after each chunk of tries that shortened it: valid paths, the
    # motions cut into pieces (the pass joins them back only at its end)
    snapshots: list[tuple[float, np.ndarray]] = field(default_factory=list)

    def summary(self) -> dict[str, float]:
        """What the planner reports of the pass (``stats["joint_shortcut"]``): all but the waypoints."""
        return {"tries": self.tries, "accepted": self.accepted, "sweep_before": self.sweep_before,
                "sweep_after": self.sweep_after}


def shortcut_path(world: World, waypoints: np.ndarray, opts: JointShortcutOptions,
                  deadline: float = math.inf) -> ShortcutResult:
    """The path ``waypoints`` (valid by the judge's rule) shortened by random joint-space shortcuts
    (module docstring); stops at ``deadline`` (``time.perf_counter()`` time)."""
    W0 = np.ascontiguousarray(waypoints, dtype=float)
    before = path_sweep(world, W0) if len(W0) > 1 else 0.0
    unchanged = ShortcutResult(W0, 0, 0, before, before)
    if opts.tries <= 0 or len(W0) < 2:
        return unchanged
    W, parent = _pieces(world, W0, opts.waypoints)
    if len(W) < 3:
        return unchanged
    F, I = world.kernel_arrays()
    checked = np.zeros(len(W) - 1, dtype=bool)  # motions some try replaced (and checked)
    chords = np.empty(len(W) - 1)
    _chords(W, F, I, chords)
    _seed(_SEED)
    tries = accepted = 0
    sweeps = [float(chords.sum())]  # after each chunk
    snapshots: list[tuple[float, np.ndarray]] = []
    stall = max(1, -(-opts.stall_tries // _CHUNK))
    while tries < opts.tries and time.perf_counter() < deadline:
        n = min(_CHUNK, opts.tries - tries)
        accepted += _tries(W, chords, checked, F, I, world.floor, n, float(opts.full_share))
        tries += n
        sweeps.append(float(chords.sum()))
        if sweeps[-1] < sweeps[-2]:
            snapshots.append((time.perf_counter(), W.copy()))
        if len(sweeps) > stall and sweeps[-1 - stall] - sweeps[-1] < opts.min_gain * sweeps[0]:
            break
    W = _rejoin(world, W, parent, checked) if accepted else None
    after = path_sweep(world, W) if W is not None else before
    if not after < before:
        return ShortcutResult(W0, tries, accepted, before, before)  # nothing handed over: no snapshots
    return ShortcutResult(W, tries, accepted, before, after, snapshots)


def _pieces(world: World, W: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """About ``n`` waypoints: each motion of W cut into pieces in proportion to its δ steps
    (at least one); and for each motion of the result, the motion of W it is part of."""
    chain = world.chain
    steps = chain.steps_for(W[:-1], W[1:])
    pieces = np.maximum(1, np.round((n - 1) * steps / steps.sum())).astype(int)
    d = chain.motion_delta(W[:-1], W[1:])
    parent = np.repeat(np.arange(len(pieces)), pieces)
    first = np.cumsum(pieces) - pieces
    t = ((np.arange(len(parent)) - first[parent]) / pieces[parent])[:, None]
    out = np.concatenate([W[parent] + t * d[parent], W[-1:]])
    out[first] = W[:-1]  # the original waypoints exactly
    return np.ascontiguousarray(out), parent


def _rejoin(world: World, W: np.ndarray, parent: np.ndarray, checked: np.ndarray) -> np.ndarray | None:
    """``W`` with the pieces of every original motion no try changed joined back into that
    motion.  A motion no try changed keeps both its ends (a try checks every motion next to a
    waypoint it moves), so it is a piece of its original motion; the pieces left where their
    original motion was partly changed are checked here.  None when one of them fails."""
    n_orig = int(parent[-1]) + 1
    pieces = np.bincount(parent, minlength=n_orig)
    untouched = np.bincount(parent, weights=~checked, minlength=n_orig)
    whole = untouched == pieces  # original motions no try changed
    inner = np.flatnonzero(np.r_[False, parent[1:] == parent[:-1]])  # waypoints cut into a motion
    keep = np.ones(len(W), dtype=bool)
    keep[inner[whole[parent[inner]]]] = False
    left = np.flatnonzero(~checked & ~whole[parent])
    if len(left) and not all(c.ok.all() for c in check_paths(world, [W[k : k + 2] for k in left])):
        return None
    return W[keep]


@nb.njit(cache=True)
def _seed(seed):
    np.random.seed(seed)


@nb.njit(cache=True)
def _chords(W, F, I, out):
    """The key points' summed straight moves along each motion of W (a proxy for its sweep)."""
    n = kernel.n_links(I)
    xs, ys = np.empty((2, n + 1)), np.empty((2, n + 1))
    kernel.keypoints_xy(W[0], F, I, xs[0], ys[0])
    for k in range(W.shape[0] - 1):
        cur, prev = (k + 1) % 2, k % 2
        kernel.keypoints_xy(W[k + 1], F, I, xs[cur], ys[cur])
        total = 0.0
        for p in range(n + 1):
            total += math.hypot(xs[cur, p] - xs[prev, p], ys[cur, p] - ys[prev, p])
        out[k] = total


@nb.njit(cache=True)
def _tries(W, chords, checked, F, I, floor, tries, full_share):
    """``tries`` random shortcuts on W in place (module docstring, step 2-3); ``chords`` (per
    motion) and ``checked`` (motions replaced) are kept up to date.  Returns how many stood."""
    n, dof = W.shape
    X = np.empty_like(W)
    cx = np.empty(n - 1)
    ok = np.empty(n - 1, dtype=np.bool_)
    bad = np.empty((n - 1, dof))
    starts = np.zeros(2, dtype=np.int64)
    moved = np.zeros(dof, dtype=np.bool_)
    accepted = 0
    for _ in range(tries):
        i, j = np.random.randint(0, n), np.random.randint(0, n)
        if i > j:
            i, j = j, i
        m = j - i
        if m < 2:
            continue
        if np.random.random() < full_share:
            moved[:] = True
        else:
            moved[:] = False
            for c in range(dof):
                moved[c] = np.random.random() < 0.5
            moved[np.random.randint(0, dof)] = True
        for c in range(dof):
            step = W[j, c] - W[i, c]
            if c >= 2 and kernel.wraps(I, c - 2):
                step = kernel.wrap(step)
            for k in range(m + 1):
                X[k, c] = W[i, c] + (k / m) * step if moved[c] and 0 < k < m else W[i + k, c]
        _chords(X[: m + 1], F, I, cx)
        new, old = 0.0, 0.0
        for k in range(m):
            new += cx[k]
            old += chords[i + k]
        if not new < old * (1.0 - 1e-6):
            continue
        valid = True  # the inner waypoints first: most colliding shortcuts hit one of them
        for k in range(1, m):
            if not kernel.valid_one(X[k], F, I):
                valid = False
                break
        if not valid:
            continue
        starts[1] = m + 1
        ok[:m] = False
        kernel.check_paths(X[: m + 1], starts, F, I, floor, ok[:m], bad[:m])
        for k in range(m):
            valid = valid and ok[k]
        if valid:
            W[i : j + 1] = X[: m + 1]
            chords[i:j] = cx[:m]
            checked[i:j] = True
            accepted += 1
    return accepted


def _compile() -> None:
    """Compile (or load from numba's cache) the pass's kernels at import, outside ``plan()``."""
    from scenarios import Robot, Scenario

    s = Scenario("warm-up", (0, 0, 8, 4), [], Robot((0.5, 0.5), 0.2), np.r_[1.0, 2, 0, 0], np.r_[5.0, 2, 0, 0])
    shortcut_path(World(s), np.array([s.start, [2, 2, 1.5, 0], [3, 2, -1.5, 0], s.goal]),
                  JointShortcutOptions(tries=10, waypoints=8))


at_import(__name__, _compile)
