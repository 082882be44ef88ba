"""Self-crossing links along a coordinated stretch and the unfolded intermediate state that removes
them (paper Section 4.1, "Geometric constraints", Fig. self-crossing / Fig. intermediate).

Straight-line initial paths between two folded states can make links cross (the first and last
link of a folded arm pass through each other near the parallel configuration).  The paper finds
the crossing by collision detection and adds an intermediate configuration "following the
unfolding of the carpenter's rule procedure (Abbott et al., generalized carpenter's rule for
self-touching linkages) ... similar to an unfolded state for the colliding links".

Crossing: two non-adjacent link capsules closer than the width (exact segment distances,
vectorized over the stretch), :func:`crossing_pairs`.

Unfolding (:func:`unfold`): the carpenter's-rule theorem (Connelly-Demaine-Rote; Abbott et al.
for self-touching chains) says a planar open chain that is not straight has a *strictly
expansive* motion: every distance between two vertices that are not joined by a link grows.
We do not compute that motion (CDR's convex programme per step); we follow the energy-descent
construction of Cantarella, Demaine, Iben and O'Brien ("An energy-driven approach to linkage
unfolding", 2004): descend an energy that *every* strictly expansive motion strictly decreases,
so that, by the theorem, its only critical points are straight chains.  Our energy is

    E = sum over non-adjacent link pairs of  (r/s - r/g)^2  for s < g   (repulsion; s = capsule gap)
        - sum over vertex pairs not joined by a link of |p_a - p_b| / L   (straightening)

with s the segment distance minus the width 2r, g the repulsion range and L the chain length.
Both terms are non-increasing in every vertex distance, and a capsule gap is the minimum of
vertex-to-link distances, none of which an expansive motion shrinks (with the link's length fixed
and both distances to its ends growing, the height over it grows while the foot is inside it,
else the distance is one of those), so the expansive-motion argument applies to E (the capsule
term is only piecewise smooth: "critical" in the sense of no descent direction).  The descent is in the joint angles of
the links to unfold (the rest of the chain moves rigidly with its end), by central-difference gradients.

Safety does not rest on the theory: every step from a valid state qa to qb is accepted only when

1. E decreases;
2. the conservative-advancement certificate of the self-collision rule holds for the *linear
   motion in q that the judge checks*: s(qa) + s(qb) > 2 d(qa, qb), d the sweep bound of
   :meth:`PlanarChain.sweep_bound` (no point of the robot moves farther than d, so the gap of
   two links changes by at most 2 t d and stays positive all along);
3. ``World.is_valid_batch`` accepts every state of the motion densified at the judge's resolution
   (obstacles, walls and joint limits as the caller's checks treat them);

otherwise the step is halved (and grown again after an accepted step).  A step never sweeps more
than 0.9 times the current gap, so a step along an expansive direction always passes 2.

Where we depart from the paper / the theorem:

* A sub-chain is unfolded (the links spanning the crossing pair), not the whole chain; with fewer
  joints than the whole chain the theorem no longer excludes critical points, so a descent may
  stop before the chain is straight ("stuck"); the state reached is still valid and usable.
* The crossing state handed in by the subdivision is already invalid (two links just came within
  2r).  A separation phase first descends the repulsion measured from below that state's gap
  (the self-collision certificate cannot hold for a motion that starts in collision); the
  certified unfolding starts at the first valid state reached.
* Obstacles are not part of E: a step into an obstacle is shrunk, so near an obstacle the
  unfolding ends early, at the straightest valid state it reached.  The subdivision then also
  unfolds as if the chain were alone (:func:`free_unfoldings`) and lets FindNextState re-place
  the chain around the obstacles (``wsplan.realize.subdivision.Realizer``); that state is only checked,
  not reached by a certified unfolding motion (the stretches into and out of it are checked).
* Joint limits are not part of E either; a step past a limit is rejected by the World check.

The descent is compiled (numba; :func:`_descend`), on the collision kernel's segment distances and
motion check: a step of a 16-link chain evaluates E on 31 bent chains in a few tens of
microseconds (the states differ from numpy's by rounding, which a long descent amplifies).

The intermediate state for the subdivision (:func:`unfolded_state`) is the end of that unfolding,
anchored at the base side or, for a mobile base, the tip side, whichever ends straighter.  The
stretches into and out of it are re-coordinated and checked like any other, so a poor choice
costs a further subdivision, never a wrong path.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba as nb
import numpy as np

from scenarios import PlanarChain, World, kernel, link_distances
from wsplan.core.compiled import at_import


def crossing_pairs(P: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Self-collisions along key-point samples ``P`` ``(T, K, 2)`` of a chain.

    Returns (hit ``(T,)`` bool, i ``(T,)``, j ``(T,)``): whether sample t has two non-adjacent
    links closer than 2r, and the closest such pair (link indices, i < j).
    """
    n = P.shape[1] - 1
    ii, jj = np.triu_indices(n, k=2)
    if not len(ii):
        z = np.zeros(len(P), dtype=int)
        return np.zeros(len(P), dtype=bool), z, z
    d = link_distances(P, ii, jj)  # (T, pairs)
    k = np.argmin(d, axis=1)
    hit = d[np.arange(len(P)), k] <= 2 * r
    return hit, ii[k], jj[k]


def self_gaps(P: np.ndarray, r: float) -> np.ndarray:
    """Smallest capsule gap (segment distance minus 2r) of non-adjacent links, per sample of
    ``P`` ``(T, K, 2)``; +inf for chains of fewer than three links."""
    n = P.shape[1] - 1
    ii, jj = np.triu_indices(n, k=2)
    if not len(ii):
        return np.full(len(P), np.inf)
    return link_distances(P, ii, jj).min(axis=1) - 2 * r


@dataclass
class UnfoldOptions:
    """Options of the energy-descent unfolding.

    max_steps: step attempts (accepted or rejected) per unfolding ...
    max_separation_steps: ... of which at most this many before the first valid state (a start
        that also touches an obstacle or a wall is not freed by separating its links).
    step_frac: first and largest sweep of one step, relative to the chain's length (the sweep is
        the farthest any point of the robot moves; the certificate shrinks it near contact).
    grow: the sweep budget is multiplied by this after an accepted step ...
    shrink: ... and by this after a rejected one.
    min_step_frac: the descent stops ("stuck") when the budget falls below this times the
        chain's length ...
    stuck_gap_frac: ... or below this times the current capsule gap (steps far below the gap are
        not refused by the certificate but by the energy or an obstacle: nothing left to gain).
    gap_step_frac: a step sweeps at most this times the current gap, so that a motion along an
        expansive direction (gaps that do not shrink) always passes the certificate.
    straight_frac: stop ("straight") when the fold, the sum of |joint angle| over the unfolded
        joints (rad), is below this fraction of its starting value ...
    straight_tol: ... or below this many radians.
    accept_frac: :func:`unfolded_state` returns an unfolding only when it ended at or below this
        fraction of the starting fold; one stopped early by an obstacle is not an unfolded state,
        and None lets the subdivision try its obstacle via-states instead.
    repulsion_range: g, the capsule gap below which two non-adjacent links repel, relative to r.
    certificate_margin: the certificate asks s(a) + s(b) > (2 + margin) d, not just > 2 d, so
        that rounding never decides it.
    fd_step: central-difference step of the energy gradient (rad).
    """

    max_steps: int = 400
    max_separation_steps: int = 60
    step_frac: float = 0.05
    grow: float = 1.5
    shrink: float = 0.5
    min_step_frac: float = 1e-6
    stuck_gap_frac: float = 0.01
    gap_step_frac: float = 0.9
    straight_frac: float = 0.05
    straight_tol: float = 0.02
    accept_frac: float = 0.5
    repulsion_range: float = 2.0
    certificate_margin: float = 0.01
    fd_step: float = 1e-6


@dataclass
class Unfolding:
    """An unfolding motion: consecutive configurations whose linear motions (from ``first_valid``
    on) are certified free of self-collision and accepted by the World."""

    states: np.ndarray  # (M, 2+n) configurations, the given state first
    fold: np.ndarray  # (M,) sum of |joint angle| over the unfolded joints (rad)
    gaps: np.ndarray  # (M,) smallest capsule gap of non-adjacent links
    first_valid: int | None  # index of the first valid state (0 unless the start was invalid)
    reason: str  # why it stopped: "straight", "stuck", "step cap", "deadline", "never valid"


REASONS = ("straight", "stuck", "step cap", "never valid")


class _AnchoredChain:
    """The chain seen from its anchor: key points in anchor order, the links' lengths in that
    order, and the joints (anchor-order key-point indices) that the unfolding bends."""

    def __init__(self, chain: PlanarChain, q0: np.ndarray, joints: np.ndarray, anchor: str):
        self.chain, self.q0 = chain, np.asarray(q0, dtype=float)
        self.tip = anchor == "tip"
        P = chain.keypoints(self.q0)[0]
        n = chain.n
        self.P0 = np.ascontiguousarray(P[::-1] if self.tip else P)
        self.lengths = np.ascontiguousarray(chain.lengths[::-1] if self.tip else chain.lengths, dtype=float)
        self.joints = np.ascontiguousarray((n - np.asarray(joints)) if self.tip else np.asarray(joints), dtype=np.int64)
        d = np.diff(self.P0, axis=0)
        heading = np.arctan2(d[:, 1], d[:, 0])
        self.rel0 = np.r_[heading[0], np.angle(np.exp(1j * np.diff(heading)))]  # anchor-order angles


# ----------------------------------------------------------------------------- compiled descent
# One step of the descent evaluates E on 2m + 1 bent chains (m joints, ~n^2 link pairs each): in
# numpy that is ~1 ms for a 16-link chain, compiled a few tens of microseconds.


@nb.njit(cache=True)
def _bent(P0, rel0, lengths, joints, bend, tip, P):
    """Key points (world order) into ``P`` ``(K, 2)`` of the chain with the joints bent by ``bend``."""
    n = len(lengths)
    K = n + 1
    x, y, th = P0[0, 0], P0[0, 1], 0.0
    k_out = K - 1 if tip else 0
    P[k_out, 0], P[k_out, 1] = x, y
    j = 0
    for k in range(n):
        a = rel0[k]
        if j < len(joints) and joints[j] == k:  # key point k's joint is relative angle k
            a += bend[j]
            j += 1
        th += a
        x += lengths[k] * math.cos(th)
        y += lengths[k] * math.sin(th)
        k_out = K - 2 - k if tip else k + 1
        P[k_out, 0], P[k_out, 1] = x, y


@nb.njit(cache=True)
def _energy(P, ii, jj, va, vb, r, g, L, gap_floor):
    """E of the module docstring and the smallest true capsule gap (as :func:`self_gaps`)."""
    straight = 0.0
    for p in range(len(va)):
        straight += math.hypot(P[va[p], 0] - P[vb[p], 0], P[va[p], 1] - P[vb[p], 1])
    rep, gap = 0.0, np.inf
    for p in range(len(ii)):
        i, j = ii[p], jj[p]
        d = math.sqrt(kernel.segment_distance2(P[i, 0], P[i, 1], P[i + 1, 0], P[i + 1, 1],
                                               P[j, 0], P[j, 1], P[j + 1, 0], P[j + 1, 1])) - 2 * r
        gap = min(gap, d)
        s = d - gap_floor
        if s < g:
            rep += (r / s - r / g) ** 2 if s > 0 else np.inf  # a gap of ~0 repels with +inf
    return rep - straight / L, gap


@nb.njit(cache=True)
def _fold(rel0, joints, bend):
    f = 0.0
    for j in range(len(joints)):
        a = rel0[joints[j]] + bend[j]
        f += abs(kernel.wrap(a))
    return f


@nb.njit(cache=True)
def _configuration(P, ref, q):
    """:meth:`PlanarChain.from_keypoints` of ``P`` with every angle unwrapped next to ``ref``, into ``q``."""
    n = P.shape[0] - 1
    q[0], q[1] = P[0, 0], P[0, 1]
    prev = 0.0
    for k in range(n):
        th = math.atan2(P[k + 1, 1] - P[k, 1], P[k + 1, 0] - P[k, 0])
        a = th - prev if k else th
        a = kernel.wrap(a)
        prev = th
        q[2 + k] = ref[2 + k] + kernel.wrap(a - ref[2 + k])


@nb.njit(cache=True)
def _alone_valid(q, ii, jj, r, F, I, xs, ys):
    """The chain alone: no two non-adjacent links within 2r, joint limits kept (no obstacles, no walls)."""
    if not kernel.limits_ok(q, F, I) or not kernel.keypoints_xy(q, F, I, xs, ys):
        return False
    r2 = 4 * r * r
    for p in range(len(ii)):
        i, j = ii[p], jj[p]
        if kernel.segment_distance2(xs[i], ys[i], xs[i + 1], ys[i + 1], xs[j], ys[j], xs[j + 1], ys[j + 1]) <= r2:
            return False
    return True


@nb.njit(cache=True)
def _motion_valid(qa, qb, alone, ii, jj, r, F, I, d, q, xs, ys):
    """Every state of the judge's interpolation qa -> qb valid: by the World, or for the chain alone."""
    if not alone:
        return kernel.check_motion(qa, qb, F, I)
    m = kernel.motion_steps(qa, qb, F, I, d)
    if m < 0:
        return False
    for s in range(m + 1):
        t = s / m
        for k in range(len(qa)):
            q[k] = qa[k] + t * d[k]
        if not _alone_valid(q, ii, jj, r, F, I, xs, ys):
            return False
    return True


@nb.njit(cache=True)
def _descend(q0, P0, rel0, lengths, joints, tip, ii, jj, va, vb, r, L, alone, prm, F, I, states, folds, gaps):
    """The descent of :func:`unfold` into ``states``/``folds``/``gaps`` (row 0 = the start):
    (states kept, first valid index or -1, reason index into REASONS)."""
    (max_steps, max_separation_steps, step_frac, grow, shrink, min_step_frac, stuck_gap_frac, gap_step_frac,
     straight_frac, straight_tol, g_frac, certificate_margin, fd_step) = (
        int(prm[0]), int(prm[1]), prm[2], prm[3], prm[4], prm[5], prm[6], prm[7], prm[8], prm[9], prm[10],
        prm[11], prm[12])
    g = g_frac * r
    n, m, K = len(lengths), len(joints), len(lengths) + 1
    xs, ys = np.empty(K), np.empty(K)
    d, qs = np.empty(len(q0)), np.empty(len(q0))
    bend, trial, probe = np.zeros(m), np.zeros(m), np.zeros(m)
    P, Pt = np.empty((K, 2)), np.empty((K, 2))
    qt = np.empty(len(q0))
    q = q0.copy()
    _bent(P0, rel0, lengths, joints, bend, tip, P)
    gap = _energy(P, ii, jj, va, vb, r, g, L, 0.0)[1]
    is_valid = _alone_valid(q, ii, jj, r, F, I, xs, ys) if alone else kernel.valid_one(q, F, I)
    gap_floor = 0.0 if is_valid else min(gap, 0.0) - 0.5 * r
    states[0], folds[0], gaps[0] = q, _fold(rel0, joints, bend), gap
    size = 1
    first_valid = 0 if is_valid else -1
    fold0 = folds[0]
    budget = step_frac * L
    E = _energy(P, ii, jj, va, vb, r, g, L, gap_floor)[0]
    if m == 0:
        return size, first_valid, 0
    grad = np.empty(m)
    reason = 2
    for attempt in range(max_steps):
        if first_valid < 0 and attempt >= max_separation_steps:
            break
        if folds[size - 1] <= max(straight_frac * fold0, straight_tol):
            reason = 0
            break
        if budget < max(min_step_frac * L, stuck_gap_frac * min(max(gap, 0.0), L)):
            reason = 1
            break
        finite, nonzero = True, False
        for j in range(m):
            probe[:] = bend
            probe[j] += fd_step
            _bent(P0, rel0, lengths, joints, probe, tip, Pt)
            e_plus = _energy(Pt, ii, jj, va, vb, r, g, L, gap_floor)[0]
            probe[j] -= 2 * fd_step
            _bent(P0, rel0, lengths, joints, probe, tip, Pt)
            e_minus = _energy(Pt, ii, jj, va, vb, r, g, L, gap_floor)[0]
            grad[j] = (e_plus - e_minus) / (2 * fd_step)
            finite &= math.isfinite(grad[j])
            nonzero |= grad[j] != 0.0
        if not finite or not nonzero:
            reason = 1
            break
        # scale the descent direction so that the farthest point sweeps about `budget` in anchor order
        sweep, turned, j = 0.0, 0.0, 0
        for k in range(n):
            if j < m and joints[j] == k:
                turned += -grad[j]
                j += 1
            sweep += abs(turned) * lengths[k]
        step = min(budget, gap_step_frac * gap) if first_valid >= 0 else budget
        for j in range(m):
            trial[j] = bend[j] - grad[j] * (step / max(sweep, 1e-12))
        _bent(P0, rel0, lengths, joints, trial, tip, Pt)
        Et, gt = _energy(Pt, ii, jj, va, vb, r, g, L, gap_floor)
        _configuration(Pt, q, qt)
        ok = Et < E
        if ok and first_valid >= 0:
            ok = (gap + gt > (2 + certificate_margin) * kernel.motion_sweep(q, qt, F, I, d)
                  and _motion_valid(q, qt, alone, ii, jj, r, F, I, d, qs, xs, ys))
        if not ok:
            budget = step * shrink
            continue
        bend[:] = trial
        P[:] = Pt
        q[:] = qt
        gap, E = gt, Et
        states[size], folds[size], gaps[size] = q, _fold(rel0, joints, bend), gap
        size += 1
        budget = min(budget * grow, step_frac * L)
        if first_valid < 0 and (_alone_valid(q, ii, jj, r, F, I, xs, ys) if alone else kernel.valid_one(q, F, I)):
            # separation done: from here on the true gaps, the certified motions
            first_valid = size - 1
            gap_floor = 0.0
            E = _energy(P, ii, jj, va, vb, r, g, L, 0.0)[0]
    if first_valid < 0:
        reason = 3
    return size, first_valid, reason


def unfold(world: World, q0: np.ndarray, joints: np.ndarray | None = None, anchor: str = "base",
           opts: UnfoldOptions | None = None, deadline: float | None = None, alone: bool = False) -> Unfolding:
    """Unfold ``q0`` by energy descent on the joints ``joints`` (key-point indices 1..n-1, default
    all), the chain anchored at its ``"base"`` or ``"tip"``; see the module docstring.

    From the first valid state on, every linear motion between consecutive returned states is
    certified free of self-collision and accepted by ``world`` at the judge's resolution.
    ``deadline`` (a ``time.perf_counter()`` value): past it, no descent starts ("deadline"); one
    descent is at most ``max_steps`` steps (tens of milliseconds for a 20-link chain).
    ``alone``: validity of the chain alone (no self-contact, joint limits; obstacles and walls
    ignored) in place of the World's.
    """
    opts = opts or UnfoldOptions()
    chain, r = world.chain, world.r
    q0 = np.asarray(q0, dtype=float)
    joints = np.arange(1, chain.n) if joints is None else np.asarray(joints, dtype=int)
    view = _AnchoredChain(chain, q0, joints, anchor)
    # past the deadline: no step, only the start's fold, gap and validity
    steps = 0 if deadline is not None and time.perf_counter() > deadline else opts.max_steps
    # the descent visits key points in anchor order, sorted joints first
    order = np.argsort(view.joints, kind="stable")
    joints_sorted = view.joints[order]
    n = chain.n
    ii, jj = np.triu_indices(n, k=2)
    va, vb = np.triu_indices(n + 1, k=2)
    prm = np.array([steps, opts.max_separation_steps, opts.step_frac, opts.grow, opts.shrink,
                    opts.min_step_frac, opts.stuck_gap_frac, opts.gap_step_frac, opts.straight_frac,
                    opts.straight_tol, opts.repulsion_range, opts.certificate_margin, opts.fd_step], dtype=float)
    states = np.empty((steps + 1, len(q0)))
    folds, gaps = np.empty(steps + 1), np.empty(steps + 1)
    F, I = world.kernel_arrays()
    size, first_valid, reason = _descend(q0, view.P0, view.rel0, view.lengths, joints_sorted, view.tip, ii, jj, va, vb,
                                         float(r), float(chain.lengths.sum()), alone, prm, F, I, states, folds, gaps)
    why = "deadline" if steps == 0 and REASONS[reason] == "step cap" else REASONS[reason]
    return Unfolding(states[:size].copy(), folds[:size].copy(), gaps[:size].copy(),
                     None if first_valid < 0 else int(first_valid), why)


def unfolded_state(world: World, q_bad: np.ndarray, i: int, j: int, pinned_base: bool,
                   opts: UnfoldOptions | None = None, deadline: float | None = None) -> np.ndarray | None:
    """The intermediate state for a stretch whose links ``i`` and ``j`` (i < j) cross at the
    configuration ``q_bad``: the sub-chain of links i..j unfolded by :func:`unfold`, anchored at the
    base side (and, unless the base is pinned, at the tip side; the straighter end wins).

    Returns its key points ``(K, 2)``, or None when no unfolding reached a valid state at or below
    ``accept_frac`` of the starting fold.  ``deadline``: as for :func:`unfold`.
    """
    opts = opts or UnfoldOptions()
    joints = np.arange(i + 1, j + 1)
    best, best_fold = None, np.inf
    for anchor in ("base",) if pinned_base else ("base", "tip"):
        u = unfold(world, q_bad, joints, anchor, opts, deadline)
        if u.first_valid is None or len(u.states) < 2 or u.fold[-1] > opts.accept_frac * u.fold[0]:
            continue
        if u.fold[-1] < best_fold:
            best, best_fold = u.states[-1], u.fold[-1]
        if u.reason == "straight":
            break
    return None if best is None else world.chain.keypoints(best)[0]


def free_unfoldings(world: World, q_bad: np.ndarray, i: int, j: int, pinned_base: bool,
                    amplitudes: tuple[float, ...], opts: UnfoldOptions | None = None,
                    deadline: float | None = None) -> list[tuple[np.ndarray, str]]:
    """Unfoldings of links i..j at ``q_bad`` as if the chain were alone (``unfold(alone=True)``), for
    when the obstacles stop :func:`unfolded_state`: for each anchor (the base only when it is
    pinned), the states of the descent where the fold first falls to each fraction in
    ``amplitudes`` of its start (1 = the descent's end).  They may meet obstacles; the caller
    re-places the chain around them.  Returns (key points ``(K, 2)``, anchor) pairs."""
    opts = opts or UnfoldOptions()
    joints = np.arange(i + 1, j + 1)
    out = []
    for anchor in ("base",) if pinned_base else ("base", "tip"):
        u = unfold(world, q_bad, joints, anchor, opts, deadline, alone=True)
        if u.first_valid is None or len(u.states) - 1 <= u.first_valid:
            continue
        fold, start = u.fold[u.first_valid:], u.first_valid
        picks = {len(u.states) - 1 if a >= 1 else start + int(np.argmax(fold <= (1 - a) * u.fold[0] + a * fold[-1]))
                 for a in amplitudes}
        out += [(world.chain.keypoints(u.states[k])[0], anchor) for k in sorted(picks, reverse=True)]
    return out


def _compile() -> None:
    """Compile (or load from numba's cache) the descent at import, outside ``plan()``."""
    from scenarios import Robot, Scenario

    q = np.r_[2.0, 2.0, 0.0, 2.6, -2.6]
    world = World(Scenario("warm-up", (0, 0, 6, 6), [[(5, 5), (5.5, 5), (5.5, 5.5)]], Robot((1.0, 1.0, 1.0), 0.2),
                           q, q))
    for alone in (False, True):
        unfold(world, q, opts=UnfoldOptions(max_steps=3), alone=alone)
        unfold(world, q, anchor="tip", opts=UnfoldOptions(max_steps=3), alone=alone)


at_import(__name__, _compile)
