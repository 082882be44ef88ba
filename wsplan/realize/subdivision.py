"""Collision check of the coordinated stretches and their subdivision (paper Sections 3 and 5:
"the paths are then checked for collisions and further sub-divided if collisions were detected";
Fig. env1: "another intermediate state is introduced ... find the visibility path between two
endpoints and add the intermediate collision-free state as a transition").

Coordinated key-point samples become configurations with ``PlanarChain.from_keypoints`` (link
directions; lengths are the robot's, exactly) and every stretch is checked, batched, with the
shared World by the judge's rule (:mod:`wsplan.core.motion_check`: the samples at the judge's
resolution, then the certificate of each motion), so what is checked here is exactly what the
judge will check.  A stretch that fails gets an intermediate state where it first fails (its
first invalid sample, or where a motion's certificate failed):

* self-collision: first the joint-space motion between the stretch's ends, where it is valid
  (:meth:`Realizer._joint_motions`); else the unfolded state of :mod:`wsplan.states.self_collision`;
  where obstacles stop that unfolding, candidates chosen like the obstacle ones below: the
  crossing links unfolded as if the chain were alone with the chain re-placed around the
  obstacles by FindNextState, the states of the joint-space motion between the stretch's ends
  (no link passes through zero length there), then the obstacle candidates;
* obstacle or wall: candidates are tried in order and the first valid one is kept --
  (1) the paper's via point: the disc shortest path between the stretch's end positions of the
  colliding link's key points (and of the primary); where it bends, FindNextState from the
  colliding sample with that key point sent to the bend vertex nearest to it; (2) the colliding
  sample with the colliding link pushed out by its penetration depth and direction (a link that
  cuts a corner while both its key points stay clear has a straight disc path and needs this);
  (3) the colliding sample re-placed by FindNextState from the primary.

The stretch is replaced by the two stretches through the new state, which are re-coordinated.
Recursion depth and the total number of subdivisions are bounded; a stretch that cannot be made
free makes :meth:`Realizer.run` fail, and the planner asks for the next topological path.

A realized path is then shortened: :meth:`Realizer.prune` drops intermediate states whose
neighbours a shorter valid stretch joins, and :meth:`Realizer.shortcut` replaces spans of
waypoints anywhere on the path by one coordinated stretch (the paper's length objective over
longer spans), keeping a span only if it passes the judge's check and it sweeps less.
"""

from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from scenarios import World
from wsplan.core.budget import exhausted
from wsplan.core.keypoints import KeypointTree
from wsplan.core.motion_check import check_paths, motion_gaps, motion_sweeps
from wsplan.realize.coordination import CoordinationOptions, coordinate_stretches
from wsplan.realize.local_bridge import BridgeOptions, bridge
from wsplan.states.find_next_state import FNSOptions, KeypointSpace, find_next_state
from wsplan.states.self_collision import crossing_pairs, free_unfoldings, unfolded_state


@dataclass
class SubdivisionOptions:
    """Options of the subdivision and of the final shortening pass (:meth:`Realizer.shortcut`).

    max_depth: subdivisions of one original stretch, nested; max_subdivisions: in total.
    unfold_amplitudes: where obstacles stop the unfolding of a self-crossing, the crossing links
        are unfolded as if the chain were alone and the chain re-placed around the obstacles
        (:meth:`Realizer._unfolded_candidates`); these fractions of the way from the crossing's
        fold to the straight sub-chain are the candidates (the look-ahead picks one).
    shortcut_rounds: rounds of the shortening pass (0 = off).
    shortcut_min_gain: spans whose sweep exceeds their key points' straight moves by less than
        this fraction of the whole path's sweep are not tried (they cannot gain more).
    shortcut_max_turn: nor spans over which the chain turns by more than this (rad): straight
        initial paths through a turn pull the links through zero length and do not converge.
    shortcut_max_iter: optimizer iterations per shortening round; its configurations are rebuilt
        from link directions and checked, so it needs no exact convergence.
    shortcut_min_round_gain: no further round after one that shortened the path by less than
        this fraction of its sweep (a round after a small gain gains little again).
    bridge: where the subdivision gives up on a pool's gap (:meth:`Realizer.run_pool`), the local
        joint-space search between the gap's states (:mod:`wsplan.realize.local_bridge`, a departure from
        the paper; ``max_steps=0``: off).
    """

    max_depth: int = 6
    max_subdivisions: int = 80
    unfold_amplitudes: tuple[float, ...] = (1.0, 0.5)
    shortcut_rounds: int = 4
    shortcut_min_gain: float = 0.002
    shortcut_max_turn: float = np.pi / 2
    shortcut_max_iter: int = 15
    shortcut_min_round_gain: float = 0.0025
    bridge: BridgeOptions = field(default_factory=BridgeOptions)


@dataclass
class _Stretch:
    A: np.ndarray  # (K, 2)
    B: np.ndarray
    qA: np.ndarray
    qB: np.ndarray
    depth: int = 0
    P: np.ndarray | None = None  # coordinated samples (S+1, K, 2)
    Q: np.ndarray | None = None  # configurations (S+1, dof)
    bad: int | None = None  # index into Q of the first invalid sample's motion start (or state)
    bad_q: np.ndarray | None = None
    pool: tuple[int, int] | None = None  # pool indices of A and B when the pool's motions join them
    root: "_Stretch | None" = None  # the stretch this one was subdivided from (depth 0); None: itself
    gap: bool = False  # bridges a gap between runs of a pool's valid motions (:meth:`Realizer.run_pool`)


@dataclass
class Realized:
    ok: bool
    waypoints: np.ndarray  # (N, dof), first = start, last = goal when ok
    keypoint_paths: np.ndarray  # (N, K, 2) coordinated key points matching waypoints
    states: np.ndarray  # (M, K, 2) final intermediate states (after subdivision)
    reason: str = ""
    subdivisions: int = 0
    self_collision_fixes: int = 0
    coordinations: int = 0
    iterations: list[int] = field(default_factory=list)  # optimizer iterations per coordination call
    unconverged: int = 0
    stretch_iterations: list[int] = field(default_factory=list)  # per stretch of run / run_pool (not prune, shortcut)
    unconverged_stretches: int = 0  # of those, left unconverged at the iteration cap
    bridges: int = 0  # stretches the subdivision gave up on, joined by :func:`wsplan.realize.local_bridge.bridge`
    pruned: int = 0  # intermediate states dropped by :meth:`Realizer.prune`
    # failed at ``max_subdivisions`` with a stretch not yet at ``max_depth``: more might have freed it
    out_of_subdivisions: bool = False
    how: str = ""  # what produced the states (the planner's attempt kind)
    disc_paths: list = field(default_factory=list, repr=False)  # the leaders' paths (figures)
    stretches: list = field(default_factory=list, repr=False)  # the realized stretches, in order


class Realizer:
    """Coordinate, check and subdivide a sequence of intermediate states into a valid path."""

    def __init__(self, world: World, tree: KeypointTree, space: KeypointSpace,
                 disc_path: Callable[[np.ndarray, np.ndarray], tuple[float, np.ndarray]],
                 coord: CoordinationOptions, fns: FNSOptions, sub: SubdivisionOptions,
                 pinned: dict[int, np.ndarray] | None, timers: dict[str, float], deadline: float):
        self.world, self.tree, self.space, self.disc_path = world, tree, space, disc_path
        self.coord, self.fns, self.sub = coord, fns, sub
        self.pinned = pinned
        self.pinned_idx = np.array(list(pinned), dtype=int) if pinned else None
        self.timers = timers
        self.deadline = deadline
        self.chain = world.chain
        self._shortcut_coord = replace(coord, max_iter=min(coord.max_iter, sub.shortcut_max_iter))

    def until(self, deadline: float) -> "Realizer":
        """This realizer with another deadline (perf_counter time); the two share everything else."""
        other = copy.copy(self)
        other.deadline = deadline
        return other

    def _timed(self, stage: str, t0: float) -> None:
        self.timers[stage] = self.timers.get(stage, 0.0) + time.perf_counter() - t0

    def _q(self, P: np.ndarray) -> np.ndarray:
        return self.chain.from_keypoints(P)

    def run(self, states: np.ndarray, q_first: np.ndarray, q_last: np.ndarray) -> Realized:
        """``states`` ``(M, K, 2)``: consecutive intermediate states, the first being the key points
        of ``q_first`` and the last those of ``q_last`` (used exactly as the path's ends)."""
        qs = self._q(states)
        qs[0], qs[-1] = q_first, q_last
        stretches = [_Stretch(states[i], states[i + 1], qs[i], qs[i + 1]) for i in range(len(states) - 1)]
        return self._run(stretches, states, len(q_first))

    def run_pool(self, P: np.ndarray, Q: np.ndarray, motion_ok: np.ndarray) -> Realized:
        """Realize a pool of trail states ``P`` ``(M, K, 2)`` / ``Q`` ``(M, dof)`` (first = start, last =
        goal) whose linear motions ``Q[i] -> Q[i+1]`` are valid where ``motion_ok[i]``.

        Runs of valid motions are realized sparsely: one coordinated stretch from a run's first to
        its last state, split at the middle pool state wherever it collides, down to single pool
        motions (valid by construction), so the result is never worse than the pool.  A gap
        between runs (a follower folding at a cusp of the trail) is bridged by a coordinated
        stretch with the paper's subdivision, from the last valid state before the gap to the
        first one after it.
        """
        M = len(P)
        stretches, i = [], 0
        for a, b in motion_gaps(motion_ok) + [(M - 1, M - 1)]:
            if a > i:
                stretches.append(_Stretch(P[i], P[a], Q[i], Q[a], pool=(i, a)))
            if b > a:
                stretches.append(_Stretch(P[a], P[b], Q[a], Q[b], gap=True))
            i = max(i, b)
        self._pool = (P, Q)
        return self._run(stretches, P, Q.shape[1])

    def _run(self, stretches: list[_Stretch], states: np.ndarray, dof: int) -> Realized:
        out = Realized(False, np.zeros((0, dof)), np.zeros((0,) + states.shape[1:]), states)
        while True:
            todo = [s for s in stretches if s.P is None]
            if todo:
                S = self._coordinate(todo, out)
                out.stretch_iterations += S.stretch_iterations.tolist()
                out.unconverged_stretches += int((~S.stretch_converged).sum())
                self._check(todo)
            bad = [i for i, s in enumerate(stretches) if s.bad is not None]
            if not bad:
                break
            if time.perf_counter() > self.deadline:
                return self._out_of_time(stretches, out)
            self._joint_motions([s for s in stretches if s.bad is not None and s.pool is None])
            new: list[_Stretch] = []
            skip = None  # a subdivided stretch replaced by a bridge: the rest of its parts go
            for i, s in enumerate(stretches):
                if skip is not None and s.root is skip:
                    continue
                if s.bad is None:
                    new.append(s)
                    continue
                if s.pool is not None:  # split at the middle pool state, or fall back to the pool motion
                    a, b = s.pool
                    Pp, Qp = self._pool
                    if b - a == 1:
                        s.P, s.Q, s.bad, s.bad_q = np.stack([s.A, s.B]), np.stack([s.qA, s.qB]), None, None
                        new.append(s)
                        continue
                    m = (a + b) // 2
                    new.append(_Stretch(s.A, Pp[m], s.qA, Qp[m], s.depth, pool=(a, m)))
                    new.append(_Stretch(Pp[m], s.B, Qp[m], s.qB, s.depth, pool=(m, b)))
                    out.subdivisions += 1
                    continue
                M = None
                if s.depth >= self.sub.max_depth or out.subdivisions >= self.sub.max_subdivisions:
                    out.out_of_subdivisions = s.depth < self.sub.max_depth
                    why = (f"stretch {i} still collides after {s.depth} nested subdivisions"
                           f"{' (all %d used)' % out.subdivisions if out.out_of_subdivisions else ''} "
                           f"({self.world.invalid_reason(s.bad_q)})")
                else:
                    # a long chain's intermediate state costs tens of milliseconds: look at the
                    # deadline before each, not once per round of failing stretches
                    if time.perf_counter() > self.deadline:
                        return self._out_of_time(stretches, out)
                    t0 = time.perf_counter()
                    M, kind = self._intermediate(s)
                    self._timed("subdivision", t0)
                    if kind == "deadline":
                        return self._out_of_time(stretches, out)
                    why = f"no collision-free intermediate state for stretch {i} ({kind})"
                if M is None:
                    bridged, replaced = self._bridge(s)
                    if bridged is None:
                        out.reason = why
                        return self._assemble(stretches, out, ok=False)
                    out.bridges += 1
                    if replaced is not None:  # the whole subdivided stretch replaced: drop its other parts
                        while new and new[-1].root is replaced:
                            new.pop()
                        skip = replaced
                    new.append(bridged)
                    continue
                out.subdivisions += 1
                out.self_collision_fixes += kind == "self"
                qM = self._q(M[None])[0]
                root = s.root or s
                new.append(_Stretch(s.A, M, s.qA, qM, s.depth + 1, root=root))
                new.append(_Stretch(M, s.B, qM, s.qB, s.depth + 1, root=root))
            stretches = new
        return self._assemble(stretches, out, ok=True)

    def _out_of_time(self, stretches: list[_Stretch], out: Realized) -> Realized:
        """The failed realization of a subdivision that met the deadline."""
        out.reason = exhausted("checking") + " (subdivision)"
        return self._assemble(stretches, out, ok=False)

    # ------------------------------------------------------------------ steps
    def _coordinate(self, todo: list[_Stretch], out: Realized, coord: CoordinationOptions | None = None):
        """Coordinate the stretches ``todo`` as one batch (their samples and configurations set in
        place); returns the optimizer's :class:`~wsplan.realize.coordination.Stretches`."""
        t0 = time.perf_counter()
        A = np.stack([s.A for s in todo])
        B = np.stack([s.B for s in todo])
        S = coordinate_stretches(A, B, self.tree, self.world.delta, coord or self.coord, self.pinned_idx,
                                 self.space.push if self.coord.push_keypoints else None)
        out.coordinations += 1
        out.iterations.append(S.iterations)
        out.unconverged += int(not S.converged)
        self._timed("coordination", t0)
        t0 = time.perf_counter()
        Q_all = self._q(S.P)  # one conversion for the batch (row by row, so the same as per stretch)
        for b, s in enumerate(todo):
            s.P = S.stretch(b).copy()
            s.Q = Q_all[S.rows(b)].copy()
            s.Q[0], s.Q[-1] = s.qA, s.qB
        self._timed("conversion", t0)
        return S

    def _check(self, todo: list[_Stretch]) -> None:
        """Batched check of every new stretch by the judge's rule (:func:`wsplan.core.motion_check.check_paths`:
        the δ samples, then the certificate of the motions whose samples pass)."""
        t0 = time.perf_counter()
        for s, c in zip(todo, check_paths(self.world, [s.Q for s in todo])):
            s.bad = c.first_bad
            s.bad_q = None if s.bad is None else c.bad_q[s.bad]
        self._timed("checking", t0)

    def _intermediate(self, s: _Stretch) -> tuple[np.ndarray | None, str]:
        """A valid intermediate state for the failing stretch ``s``, and what kind of failure it was
        (``"deadline"``: the deadline passed before the candidates were weighed)."""
        q_bad = s.bad_q
        P_bad = self.chain.keypoints(q_bad)[0]
        hit, ii, jj = crossing_pairs(P_bad[None], self.world.r)
        unfolded = []
        if hit[0] and not self._collides_obstacle(q_bad):
            M = unfolded_state(self.world, q_bad, int(ii[0]), int(jj[0]), self.pinned is not None,
                               deadline=self.deadline)
            if M is not None:
                return M, "self"
            unfolded = self._unfolded_candidates(q_bad, P_bad, int(ii[0]), int(jj[0])) + self._joint_space_states(s)
        cands = unfolded + self._via_candidates(s, q_bad, P_bad)
        if not cands:
            return None, "obstacle"
        if time.perf_counter() > self.deadline:  # the look-ahead of _best_split costs as much again
            return None, "deadline"
        C = np.stack(cands)
        ok = self.world.is_valid_batch(self._q(C))
        # the state must also differ from the stretch ends, or the recursion makes no progress
        far = np.minimum(np.abs(C - s.A).max(axis=(1, 2)), np.abs(C - s.B).max(axis=(1, 2))) > 1e-6
        good = np.flatnonzero(ok & far)
        if not len(good):
            return None, "obstacle" if not hit[0] else "self"
        # _best_split indexes the valid candidates, not all of them
        best = int(good[self._best_split(s, C[good])])
        return C[best], "self" if best < len(unfolded) else "obstacle"

    def _bridge(self, s: _Stretch) -> tuple["_Stretch | None", "_Stretch | None"]:
        """A valid replacement for a stretch the subdivision gave up on, and the stretch it was
        subdivided from when it replaces all of that (else None): the joint-space motion between
        its ends where that is valid, else :func:`wsplan.realize.local_bridge.bridge` between the ends of
        the stretch it was subdivided from (the states the subdivision chose may be what blocks
        it); ``(None, None)`` when neither is found."""
        if self.sub.bridge.max_steps < 1 or not (s.root or s).gap:
            return None, None
        t0 = time.perf_counter()
        found, replaced = None, None
        if self.world.check_motion(s.qA, s.qB):
            found = _Stretch(s.A, s.B, s.qA, s.qB, s.depth, root=s.root)
            found.Q, found.P = np.stack([s.qA, s.qB]), np.stack([s.A, s.B])
        else:
            root = s.root or s
            W = bridge(self.world, root.qA, root.qB, self.sub.bridge, self.deadline)
            if W is not None:
                found, replaced = _Stretch(root.A, root.B, root.qA, root.qB), root
                found.Q, found.P = W, self.chain.keypoints(W)
                found.P[0], found.P[-1] = root.A, root.B
        if found is not None:
            self._check([found])
            if found.bad is not None:
                found = replaced = None
        self._timed("subdivision", t0)
        return found, replaced

    def _joint_motions(self, failing: list[_Stretch]) -> None:
        """Stretches that fail by a self-crossing alone become the joint-space motion between their
        ends (one motion, the judge's own interpolation) where that is valid: moving in joint
        angles no link passes through zero length, which is what folds the coordinated key points
        onto themselves.  Checked in one batch; the others are subdivided."""
        t0 = time.perf_counter()
        crossing = [s for s in failing if crossing_pairs(self.chain.keypoints(s.bad_q), self.world.r)[0][0]
                    and not self._collides_obstacle(s.bad_q)]
        if crossing:
            for s, c in zip(crossing, check_paths(self.world, [np.stack([s.qA, s.qB]) for s in crossing])):
                if c.first_bad is None:
                    s.P, s.Q, s.bad, s.bad_q = np.stack([s.A, s.B]), np.stack([s.qA, s.qB]), None, None
        self._timed("subdivision", t0)

    def _joint_space_states(self, s: _Stretch) -> list[np.ndarray]:
        """States on the joint-space motion qA -> qB (the judge's own interpolation), where the
        stretch first fails and half-way: moving in joint angles, no link passes through zero
        length, which is what folds coordinated key points onto themselves."""
        t = s.bad / max(len(s.Q) - 1, 1)
        d = self.chain.motion_delta(s.qA, s.qB)
        return list(self.chain.keypoints(np.stack([s.qA + f * d for f in dict.fromkeys((t, 0.5))])))

    def _unfolded_candidates(self, q_bad: np.ndarray, P_bad: np.ndarray, i: int, j: int) -> list[np.ndarray]:
        """Intermediate states for a crossing of links i < j that obstacles keep
        :func:`~wsplan.states.self_collision.unfolded_state` from unfolding: links i..j unfolded as if the
        chain were alone (:func:`~wsplan.states.self_collision.free_unfoldings`, at the amplitudes of
        ``unfold_amplitudes``), and the chain re-placed around the obstacles by FindNextState led
        by the far end of the unfolded links, with two sets of previous positions: the unfolded
        links and, for the rest, the crossing state (the rest trails back towards where it was
        instead of swinging rigidly with the unfolded links, which is what drives a long chain's
        remainder into the obstacles), or the free unfolding throughout (the rest pushed off the
        obstacles where it swung into them).  Self-contact is left to the caller's check."""
        out = []
        for P_unf, anchor in free_unfoldings(self.world, q_bad, i, j, self.pinned is not None,
                                             self.sub.unfold_amplitudes, deadline=self.deadline):
            lead = j + 1 if anchor == "base" else i
            if self.pinned and lead in self.pinned:
                continue
            trailing = P_bad.copy()
            trailing[i:j + 2] = P_unf[i:j + 2]
            for prev in (trailing, P_unf):
                out.append(find_next_state(self.tree.with_root(lead), prev, P_unf[lead], self.space, self.fns,
                                           self.pinned)[0])
        return out

    def _best_split(self, s: _Stretch, C: np.ndarray) -> int:
        """Look one step ahead: coordinate A -> M -> B for every candidate M at once and keep the one
        whose two stretches have the fewest invalid states (the first fully valid one wins).
        Without this, a candidate close to an end state makes no progress and the recursion
        runs out of depth."""
        if len(C) == 1:
            return 0
        m = len(C)
        A = np.concatenate([np.repeat(s.A[None], m, 0), C])
        B = np.concatenate([C, np.repeat(s.B[None], m, 0)])
        S = coordinate_stretches(A, B, self.tree, self.world.delta, self.coord, self.pinned_idx,
                                 self.space.push if self.coord.push_keypoints else None)
        qM = self._q(C)
        Q_all = self._q(S.P)  # one conversion for the batch (row by row: the same as per stretch)
        Qs = []
        for b in range(2 * m):
            Q = Q_all[S.rows(b)].copy()
            Q[0] = s.qA if b < m else qM[b - m]
            Q[-1] = qM[b] if b < m else s.qB
            Qs.append(Q)
        D, starts = self.chain.densify_paths(Qs)
        bad = np.add.reduceat((~self.world.is_valid_batch(D)).astype(int), starts[:-1])  # invalid states per stretch
        return int(np.argmin(bad[:m] + bad[m:]))

    def _collides_obstacle(self, q: np.ndarray) -> bool:
        return len(self.world.penetration(q, count=False)) > 0

    def _via_candidates(self, s: _Stretch, q_bad: np.ndarray, P_bad: np.ndarray) -> list[np.ndarray]:
        tree, space, fns = self.tree, self.space, self.fns
        contacts = self.world.penetration(q_bad)
        link = max(contacts, key=lambda c: c.depth) if contacts else None
        cands = []
        kps = [tree.root] if link is None else [link.part, link.part + 1, tree.root]
        seen = set()
        for k in kps:
            if k in seen or (self.pinned and k in self.pinned):
                continue
            seen.add(k)
            _, poly = self.disc_path(s.A[k], s.B[k])
            if len(poly) > 2:
                inner = poly[1:-1]
                via = inner[int(np.argmin(np.linalg.norm(inner - P_bad[k], axis=1)))]
                cands.append(find_next_state(tree.with_root(k), P_bad, via, space, fns, self.pinned)[0])
        if link is not None:
            push = (link.depth + space.margin * 2) * link.direction
            P = P_bad.copy()
            P[link.part] += push
            P[link.part + 1] += push
            root = tree.root if tree.root in (link.part, link.part + 1) else link.part + (tree.root > link.part)
            cands.append(find_next_state(tree.with_root(root), P, P[root], space, fns, self.pinned)[0])
        cands.append(find_next_state(tree, P_bad, P_bad[tree.root], space, fns, self.pinned)[0])
        return cands

    def _choose_valid(self, cand: list[_Stretch], gain: np.ndarray, spans: np.ndarray, n: int) -> list[int]:
        """The candidates to apply, greedily by gain: each valid one that overlaps no better valid
        one (candidate k replaces slots ``spans[k][0] .. spans[k][1] - 1`` of ``n``).

        The same choice as checking every candidate first, checked in at most two batches: first
        the greedy choice that assumes every candidate valid (the whole path's span, when valid,
        settles a shortening round in one check), then, if some of those fail, every candidate
        that no better valid one overlaps.  Candidates that a better valid one overlaps are never
        checked.
        """
        order = [int(k) for k in np.argsort(-gain, kind="stable") if gain[k] > 1e-9]
        valid: dict[int, bool] = {}
        optimistic = True
        while True:
            taken = np.zeros(n, dtype=bool)
            chosen, batch = [], []
            for k in order:
                i, j = spans[k]
                if valid.get(k) is False or taken[i:j].any():
                    continue
                if k in valid:
                    chosen.append(k)
                    taken[i:j] = True
                else:
                    batch.append(k)
                    taken[i:j] |= optimistic
            if not batch:
                return chosen
            self._check([cand[k] for k in batch])
            valid.update((k, cand[k].bad is None) for k in batch)
            optimistic = False

    def _assemble(self, stretches: list[_Stretch], out: Realized, ok: bool) -> Realized:
        Ws, Ps = [], []
        for i, s in enumerate(stretches):
            if s.Q is None:
                continue
            Ws.append(s.Q if i == 0 else s.Q[1:])
            Ps.append(s.P if i == 0 else s.P[1:])
        out.ok = ok
        if Ws:
            out.waypoints = np.concatenate(Ws)
            out.keypoint_paths = np.concatenate(Ps)
        out.states = np.stack([stretches[0].A] + [s.B for s in stretches]) if stretches else out.states
        out.stretches = stretches
        return out

    def _sweeps(self, Qs: list[np.ndarray]) -> np.ndarray:
        """Key-point sweep (the judge's :func:`scenarios.sweep_length`) of each waypoint path."""
        return np.array([m.sum() for m in motion_sweeps(self.world, Qs)])

    def prune(self, res: Realized, rounds: int = 3) -> Realized:
        """Drop intermediate states whose neighbours are joined by a valid and shorter coordinated
        stretch (the paper's objective, the sum of key-point path lengths); each round
        coordinates and checks every skip-one candidate in one batch and applies the best
        non-overlapping ones (skipping two as well gives no shorter paths).  Bridges and pool
        motions leave detours that a longer stretch across them straightens."""
        if not res.ok:
            return res
        st = list(res.stretches)
        for _ in range(rounds):
            if len(st) < 2 or time.perf_counter() > self.deadline:
                break
            sweep = self._sweeps([s.Q for s in st])
            cand = [_Stretch(a.A, b.B, a.qA, b.qB) for a, b in zip(st[:-1], st[1:])]
            self._coordinate(cand, res)
            gain = sweep[:-1] + sweep[1:] - self._sweeps([c.Q for c in cand])
            spans = np.array([(k, k + 2) for k in range(len(cand))])
            merge = {k: cand[k] for k in self._choose_valid(cand, gain, spans, len(st))}
            if not merge:
                break
            new, k = [], 0
            while k < len(st):
                new.append(merge.get(k, st[k]))
                k += 2 if k in merge else 1
            res.pruned += len(merge)
            st = new
        return self._assemble(st, res, ok=True)

    def _cum_sweep(self, W: np.ndarray) -> np.ndarray:
        """Cumulative key-point sweep at each waypoint of W (the judge's dense path)."""
        return np.r_[0.0, np.cumsum(motion_sweeps(self.world, [W])[0])]

    def shortcut(self, res: Realized, rounds: int | None = None, min_span: int = 2) -> Realized:
        """A final shortening pass over the whole path, at waypoint level (:meth:`prune` only joins
        stretch ends): spans ``i .. j`` of waypoints on a dyadic ladder (the whole path, halves,
        quarters, ... down to ``min_span`` motions, windows overlapping by half) are each replaced
        by one coordinated stretch P[i] -> P[j] (the paper's length objective), all checked in one
        batch by the judge's rule; the non-overlapping valid spans with the largest gain in
        sweep are applied.  ``rounds`` (default ``shortcut_rounds``) rounds, as a shorter path
        offers new spans.  ``res.stretches`` is left as realized (before the pass)."""
        rounds = self.sub.shortcut_rounds if rounds is None else rounds
        if not res.ok or rounds <= 0:
            return res
        W, P = res.waypoints, res.keypoint_paths
        unconverged = res.unconverged  # shortening spans need no convergence (see the options)
        for _ in range(rounds):
            N = len(W)
            if N < min_span + 1 or time.perf_counter() > self.deadline:
                break
            cum = self._cum_sweep(W)
            ladder: set[tuple[int, int]] = set()
            L = N - 1
            while L >= min_span:
                ladder.update((i, i + L) for i in range(0, N - L, max(1, L // 2)))
                ladder.add((N - 1 - L, N - 1))
                L //= 2
            ij = np.array(sorted(ladder))
            # a span can gain at most its sweep minus its key points' straight moves
            chord = np.linalg.norm(P[ij[:, 1]] - P[ij[:, 0]], axis=2).sum(axis=1)
            keep = (cum[ij[:, 1]] - cum[ij[:, 0]] - chord > self.sub.shortcut_min_gain * cum[-1])
            keep &= np.abs(_turn_angles(P[ij[:, 0]], P[ij[:, 1]])) < self.sub.shortcut_max_turn
            ij = ij[keep]
            if not len(ij):
                break
            cand = [_Stretch(P[i], P[j], W[i], W[j]) for i, j in ij]
            self._coordinate(cand, res, self._shortcut_coord)
            gain = cum[ij[:, 1]] - cum[ij[:, 0]] - self._sweeps([c.Q for c in cand])
            chosen = self._choose_valid(cand, gain, ij, N)  # spans of motions i..j-1
            if not chosen:
                break
            Ws, Ps, at = [], [], 0
            for k in sorted(chosen, key=lambda k: ij[k][0]):
                i, j = ij[k]
                Ws += [W[at:i], cand[k].Q[:-1]]
                Ps += [P[at:i], cand[k].P[:-1]]
                at = j
            W = np.concatenate(Ws + [W[at:]])
            P = np.concatenate(Ps + [P[at:]])
            res.pruned += len(chosen)
            if gain[chosen].sum() < self.sub.shortcut_min_round_gain * cum[-1]:
                break  # diminishing returns: the next round would gain less still
        res.waypoints, res.keypoint_paths, res.unconverged = W, P, unconverged
        return res


def _turn_angles(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Rotation angles (rad) that best map each state A[m] onto B[m] ``(M, K, 2)`` about their
    centroids (:func:`wsplan.states.reversal.alignment_angle`, vectorized)."""
    a = A - A.mean(axis=1, keepdims=True)
    b = B - B.mean(axis=1, keepdims=True)
    s = np.sum(a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0], axis=1)
    c = np.sum(a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1], axis=1)
    return np.arctan2(s, c)
