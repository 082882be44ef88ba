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
  the chain around the obstacles (``wsplan.subdivision.Realizer``); that state is only checked,
  not reached by a certified unfolding motion (the stretches into and out of it are checked).
* Joint limits are not part of E either; a step past a limit is rejected by the World check.

The intermediate state for the subdivision (:func:`unfolded_state`) is the end of that unfolding,
anchored at the base side or, for a mobile base, the tip side, whichever ends straighter.  The
stretches into and out of it are re-coordinated and checked like any other, so a poor choice
costs a further subdivision, never a wrong path.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from scenarios import PlanarChain, World, link_distances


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


class _AnchoredChain:
    """The chain seen from its anchor: key points in anchor order, the links' lengths in that
    order, and the joints (anchor-order key-point indices) that the unfolding bends."""

    def __init__(self, chain: PlanarChain, q0: np.ndarray, joints: np.ndarray, anchor: str):
        self.chain, self.q0 = chain, np.asarray(q0, dtype=float)
        self.tip = anchor == "tip"
        P = chain.keypoints(self.q0)[0]
        n = chain.n
        self.P0 = P[::-1] if self.tip else P
        self.lengths = chain.lengths[::-1] if self.tip else chain.lengths
        self.joints = (n - np.asarray(joints)) if self.tip else np.asarray(joints)
        d = np.diff(self.P0, axis=0)
        heading = np.arctan2(d[:, 1], d[:, 0])
        self.rel0 = np.r_[heading[0], np.angle(np.exp(1j * np.diff(heading)))]  # anchor-order angles

    def keypoints(self, bend: np.ndarray) -> np.ndarray:
        """Key points (world order) ``(B, K, 2)`` of the chain with the joints bent by ``bend`` ``(B, m)``."""
        rel = np.repeat(self.rel0[None], len(bend), axis=0)
        rel[:, self.joints] += bend  # key point k's joint is relative angle k (between links k-1, k)
        th = np.cumsum(rel, axis=1)
        steps = np.stack([np.cos(th), np.sin(th)], axis=-1) * self.lengths[None, :, None]
        P = np.concatenate([np.repeat(self.P0[None, :1], len(bend), 0), self.P0[0] + np.cumsum(steps, axis=1)], axis=1)
        return P[:, ::-1] if self.tip else P

    def fold(self, bend: np.ndarray) -> np.ndarray:
        return np.abs(np.angle(np.exp(1j * (self.rel0[self.joints][None] + bend)))).sum(axis=1)

    def configurations(self, P: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """Configurations of key points ``P``, angles unwrapped next to ``reference`` (the previous
        state, so that consecutive states are joined the way the motion turns)."""
        return self.chain.from_keypoints(P, reference=reference)


class _Energy:
    """E of the module docstring on key points ``(B, K, 2)``; ``gap_floor`` shifts the gaps for
    the separation phase (gaps are measured from it, so a colliding start has finite energy)."""

    def __init__(self, n: int, r: float, total_length: float, opts: UnfoldOptions):
        self.ii, self.jj = np.triu_indices(n, k=2)
        self.va, self.vb = np.triu_indices(n + 1, k=2)
        self.r, self.g, self.L = r, opts.repulsion_range * r, total_length

    def __call__(self, P: np.ndarray, gap_floor: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """E ``(B,)`` and the smallest true capsule gap ``(B,)`` (as :func:`self_gaps`)."""
        straight = np.linalg.norm(P[:, self.va] - P[:, self.vb], axis=-1).sum(axis=1) / self.L
        if not len(self.ii):
            return -straight, np.full(len(P), np.inf)
        gaps = link_distances(P, self.ii, self.jj) - 2 * self.r
        s = gaps - gap_floor
        with np.errstate(divide="ignore", over="ignore"):  # a gap of ~0 repels with +inf
            rep = np.where(s > 0, (self.r / np.maximum(s, 1e-300) - self.r / self.g) ** 2, np.inf)
        rep = np.where(s < self.g, rep, 0.0).sum(axis=1)
        return rep - straight, gaps.min(axis=1)


def unfold(world: World, q0: np.ndarray, joints: np.ndarray | None = None, anchor: str = "base",
           opts: UnfoldOptions | None = None, deadline: float | None = None,
           valid: Callable[[np.ndarray], np.ndarray] | None = None) -> Unfolding:
    """Unfold ``q0`` by energy descent on the joints ``joints`` (key-point indices 1..n-1, default
    all), the chain anchored at its ``"base"`` or ``"tip"``; see the module docstring.

    From the first valid state on, every linear motion between consecutive returned states is
    certified free of self-collision and accepted by ``world`` at the judge's resolution.
    ``deadline`` (a ``time.perf_counter()`` value) ends the descent early ("deadline").
    ``valid``: the validity test of a batch of configurations in place of
    ``world.is_valid_batch`` (:func:`self_valid` unfolds as if there were no obstacles).
    """
    opts = opts or UnfoldOptions()
    chain, r = world.chain, world.r
    valid = valid or world.is_valid_batch
    q0 = np.asarray(q0, dtype=float)
    joints = np.arange(1, chain.n) if joints is None else np.asarray(joints, dtype=int)
    view = _AnchoredChain(chain, q0, joints, anchor)
    length = float(chain.lengths.sum())
    energy = _Energy(chain.n, r, length, opts)
    m = len(joints)
    bend = np.zeros(m)
    P = view.keypoints(bend[None])[0]
    q = q0.copy()
    gap = float(self_gaps(P[None], r)[0])
    is_valid = bool(valid(q[None])[0])
    gap_floor = 0.0 if is_valid else min(gap, 0.0) - 0.5 * r
    states, folds, gaps = [q], [float(view.fold(bend[None])[0])], [gap]
    first_valid = 0 if is_valid else None
    fold0 = folds[0]
    budget = opts.step_frac * length
    E = float(energy(P[None], gap_floor)[0][0])
    reason = "step cap"
    if m == 0:
        return Unfolding(np.stack(states), np.array(folds), np.array(gaps), first_valid, "straight")
    eye = np.eye(m) * opts.fd_step
    for attempt in range(opts.max_steps):
        if first_valid is None and attempt >= opts.max_separation_steps:
            break
        if folds[-1] <= max(opts.straight_frac * fold0, opts.straight_tol):
            reason = "straight"
            break
        if deadline is not None and time.perf_counter() > deadline:
            reason = "deadline"
            break
        if budget < max(opts.min_step_frac * length, opts.stuck_gap_frac * min(max(gap, 0.0), length)):
            reason = "stuck"
            break
        probes = view.keypoints(np.concatenate([bend + eye, bend - eye]))
        e = energy(probes, gap_floor)[0]
        grad = (e[:m] - e[m:]) / (2 * opts.fd_step)
        if not np.all(np.isfinite(grad)) or not grad.any():
            reason = "stuck"
            break
        # scale the descent direction so that the farthest point sweeps about `budget` in anchor order
        direction = -grad
        sweep = float(np.abs(np.cumsum(_per_link(direction, view.joints, chain.n))) @ view.lengths)
        step = min(budget, opts.gap_step_frac * gap) if first_valid is not None else budget
        trial = bend + direction * (step / max(sweep, 1e-12))
        Pt = view.keypoints(trial[None])
        Et, gt = (float(x[0]) for x in energy(Pt, gap_floor))
        qt = view.configurations(Pt, q)[0]
        ok = Et < E
        if ok and first_valid is not None:
            d = float(chain.sweep_bound(q, qt))
            ok = (gap + gt > (2 + opts.certificate_margin) * d
                  and bool(valid(chain.interpolate(q, qt)).all()))
        if not ok:
            budget = step * opts.shrink
            continue
        bend, P, q, gap, E = trial, Pt[0], qt, gt, Et
        states.append(q)
        folds.append(float(view.fold(bend[None])[0]))
        gaps.append(gap)
        budget = min(budget * opts.grow, opts.step_frac * length)
        if first_valid is None and valid(q[None])[0]:
            # separation done: from here on the true gaps, the certified motions
            first_valid = len(states) - 1
            gap_floor = 0.0
            E = float(energy(P[None])[0][0])
    else:
        reason = "step cap"
    if first_valid is None:
        reason = "never valid"
    return Unfolding(np.stack(states), np.array(folds), np.array(gaps), first_valid, reason)


def _per_link(bend: np.ndarray, joints: np.ndarray, n: int) -> np.ndarray:
    """Joint increments ``(m,)`` at anchor-order key points -> per-link relative increments ``(n,)``."""
    out = np.zeros(n)
    out[joints] = bend
    return out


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


def self_valid(world: World) -> Callable[[np.ndarray], np.ndarray]:
    """The validity test of the chain alone (no self-contact, joint limits kept; obstacles and walls
    ignored), for :func:`unfold`'s ``valid``."""
    chain, r = world.chain, world.r

    def valid(Q: np.ndarray) -> np.ndarray:
        Q = np.atleast_2d(Q)
        return (self_gaps(chain.keypoints(Q), r) > 0) & chain.within_limits(Q)
    return valid


def free_unfoldings(world: World, q_bad: np.ndarray, i: int, j: int, pinned_base: bool,
                    amplitudes: tuple[float, ...], opts: UnfoldOptions | None = None,
                    deadline: float | None = None) -> list[tuple[np.ndarray, str]]:
    """Unfoldings of links i..j at ``q_bad`` as if the chain were alone (:func:`self_valid`), for
    when the obstacles stop :func:`unfolded_state`: for each anchor (the base only when it is
    pinned), the states of the descent where the fold first falls to each fraction in
    ``amplitudes`` of its start (1 = the descent's end).  They may meet obstacles; the caller
    re-places the chain around them.  Returns (key points ``(K, 2)``, anchor) pairs."""
    opts = opts or UnfoldOptions()
    joints = np.arange(i + 1, j + 1)
    out = []
    for anchor in ("base",) if pinned_base else ("base", "tip"):
        u = unfold(world, q_bad, joints, anchor, opts, deadline, valid=self_valid(world))
        if u.first_valid is None or len(u.states) - 1 <= u.first_valid:
            continue
        fold, start = u.fold[u.first_valid:], u.first_valid
        picks = {len(u.states) - 1 if a >= 1 else start + int(np.argmax(fold <= (1 - a) * u.fold[0] + a * fold[-1]))
                 for a in amplitudes}
        out += [(world.chain.keypoints(u.states[k])[0], anchor) for k in sorted(picks, reverse=True)]
    return out
