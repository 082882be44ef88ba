"""The FindNextState attempts of the planner (paper Section 4, Algorithm 1): which key point
leads in which order (:func:`attempt_order`) and the intermediate states of one attempt
(:class:`AttemptContext`), for fixed bases and for the mobile chains the trails do not solve.

Departure: a fixed base also tries the ``joint`` pool (:func:`joint_motion`, the planner's
``joint_pool`` option, ranked by :meth:`AttemptContext.with_joint_pool`): the states of the
joint-space motion from start to goal, realized like a trail pool
(:meth:`wsplan.realize.subdivision.Realizer.run_pool`: runs of valid motions coordinated, the gaps where
the motion collides subdivided and, where the subdivision gives up, bridged).  A long arm dragged
by its tip (Algorithm 1) sweeps round its base along the tip's disc path and folds onto itself or
the obstacles the path skirts; the joint-space motion keeps every link's own turn, and what it hits
is repaired locally.

Departure: when the attempts have not found a path by a share of the budget, a joint-space search
from start to goal (:meth:`AttemptContext.joint_search`, the planner's ``joint_search`` option: the
local bridge's RRT-Connect over the whole world, restarted, :func:`wsplan.realize.local_bridge.search`,
with the rest of the budget) is the last resort; its path is realized as a pool and shortened like the
others."""

from __future__ import annotations

import itertools
import math
import time
from typing import Any, Iterator, NamedTuple

import numpy as np

from wsplan.core.budget import BUDGET_EXHAUSTED, exhausted
from wsplan.core.keypoints import KeypointTree, primary_candidates
from wsplan.core.motion_check import check_paths
from wsplan.core.polyline import arclength, end_cosines, point_at, unit
from wsplan.pipelines.run import PathProgress
from wsplan.realize.local_bridge import SearchOptions, search
from wsplan.realize.subdivision import Realized, Realizer
from wsplan.states.find_next_state import intermediate_states
from wsplan.states.reversal import reversal_states, turn_in_place, turn_spots
from wsplan.states.trail import loop_encloses, pool_configs, pool_estimate


class Attempt(NamedTuple):
    """One FindNextState attempt: its ``kind`` (``direct``, ``turn``, ``joint``), the ``primary`` key
    point that leads, and whether the problem is planned backwards (``reverse``)."""

    kind: str
    primary: int
    reverse: bool = False

    def label(self) -> str:
        """``kind:primary``, with ``:reversed`` when planned backwards (``stats["attempts"]``, ``solved_by``).

        Examples
        --------
        >>> Attempt("direct", 4).label(), Attempt("turn", 0, True).label()
        ('direct:4', 'turn:0:reversed')
        """
        return f"{self.kind}:{self.primary}{':reversed' if self.reverse else ''}"

    def backwards(self) -> "Attempt":
        """The same attempt planned the other way round."""
        return self._replace(reverse=not self.reverse)


class StateSequence(NamedTuple):
    """What :meth:`AttemptContext.states` builds: the states ``(M, K, 2)`` (None: none), why not, the
    disc paths used, and the turn the sequence makes (``stats["reversal"]`` when it solves)."""

    states: np.ndarray | None
    why: str
    disc: list
    turn: dict[str, Any] | None


def planned_ends(scenario, reverse: bool) -> tuple[np.ndarray, np.ndarray]:
    """(first, last) configuration of the problem as planned: goal to start when ``reverse``."""
    return (scenario.goal, scenario.start) if reverse else (scenario.start, scenario.goal)


def joint_motion(chain, q_a: np.ndarray, q_b: np.ndarray, step: float) -> np.ndarray:
    """States ``(M, dof)`` on the joint-space motion ``q_a -> q_b`` (the judge's own interpolation),
    both ends included, no key point moving more than ``step`` between consecutive ones
    (:meth:`scenarios.PlanarChain.sweep_bound`).

    Examples
    --------
    >>> import numpy as np
    >>> from scenarios import Robot, Scenario, World
    >>> s = Scenario("open", (0, 0, 4, 4), [], Robot((1.0, 1.0), 0.1, base="fixed"),
    ...              np.r_[2, 2, 0.0, 0.0], np.r_[2, 2, np.pi / 2, 0.0])
    >>> chain = World(s).chain
    >>> Q = joint_motion(chain, s.start, s.goal, 0.5)
    >>> len(Q), bool(np.linalg.norm(np.diff(chain.keypoints(Q), axis=0), axis=2).max() <= 0.5)
    (8, True)
    """
    n = max(1, int(np.ceil(float(chain.sweep_bound(q_a, q_b)) / step - 1e-9)))
    Q = chain.interpolate(q_a, q_b, n)
    Q[-1] = q_b  # exactly (the interpolation ends at it up to rounding, or 2 pi away)
    return Q


def attempt_order(tree: KeypointTree, Ps: np.ndarray, Pg: np.ndarray, opts,
              plain: dict[int, np.ndarray], fixed_base: bool) -> list[Attempt]:
    """The attempts in the order they are tried.

    ``direct``: the primary leads from start to goal (reversal in place at the goal if needed).
    ``turn``: the end that leads out of the start drags the chain to a turning spot near the goal,
    the chain turns in place, and the other end leads into the goal.  ``reversed`` plans the
    problem backwards (goal to start) and reverses the path, so the turn happens near the start.
    Every attempt is also tried reversed, after all of them have been tried forwards.
    """
    ends = [int(e) for e in tree.ends()]
    cands = primary_candidates(tree, Ps, Pg, opts.primary, plain, fixed_base)[: opts.max_primaries]
    out: list[Attempt] = []
    if len(ends) == 2 and not fixed_base and opts.primary == "leading":
        def cosines(e):  # (departure, arrival) of end e leading the chain along its plain path
            o = ends[1] if e == ends[0] else ends[0]
            p = plain.get(e)
            return (-2.0, -2.0) if p is None or len(p) < 2 else tuple(map(float, end_cosines(Ps[e] - Ps[o], p,
                                                                                               Pg[e] - Pg[o])))

        cos = {e: cosines(e) for e in dict.fromkeys(ends + [cands[0]])}
        best = cands[0]
        e_dep, e_arr = max(ends, key=lambda e: cos[e][0]), max(ends, key=lambda e: cos[e][1])
        if e_dep == e_arr or (cos[best][0] > 0 and cos[best][1] > 0):
            out.append(Attempt("direct", best))
        else:
            out += [Attempt("turn", e_dep), Attempt("turn", e_arr, True)]
    for e in cands:
        if Attempt("direct", e) not in out:
            out.append(Attempt("direct", e))
    # then the same leads planned backwards: the subdivision that failed one way round (a stretch
    # folding the chain onto itself, say) meets the obstacles in another order the other way round
    return out + [a.backwards() for a in out if a.backwards() not in out]


class AttemptContext:
    """What building the intermediate states of one attempt needs, and realizing attempts in turn
    (:meth:`realize`).  ``opts`` has the planner's ``fns``, ``reversal``, ``coordination``,
    ``subdivision``, ``primary``, ``max_primaries`` and ``max_topological_paths`` options."""

    def __init__(self, world, space, source, opts, tree0, pinned, leader_step, timers,
                 progress: PathProgress | None = None):
        self.world, self.space, self.source, self.opts = world, space, source, opts
        self.tree0, self.pinned, self.leader_step, self.timers = tree0, pinned, leader_step, timers
        self.progress = progress  # every realized path and its shortenings are offered to it
        self._leader_paths: dict[tuple, tuple[float, np.ndarray]] = {}
        self._states: dict[tuple, StateSequence] = {}  # states(), per query
        self._joint: tuple | None = None  # joint_pool()

    def leading_attempts(self, Ps: np.ndarray, Pg: np.ndarray) -> list[Attempt]:
        """:func:`attempt_order` for this problem: the ends' unrestricted disc paths decide which end
        leads (a fixed base has one candidate end)."""
        ends = sorted({int(e) for e in self.tree0.ends()} | {self.tree0.most_neighbours()})
        plain = {} if self.pinned else {k: self.source.path(Ps[k], Pg[k])[1] for k in ends}
        return attempt_order(self.tree0, Ps, Pg, self.opts, plain, self.pinned is not None)

    def realize(self, attempts: list[Attempt], scenario, stats, deadline: float,
                trace: dict[str, Any] | None = None, drop_invalid: bool = True,
                polish_rounds: int | None = None,
                corridors_first: bool = False,
                max_corridors: int | None = None, defer_enclosing: bool = False,
                drag_pools: bool = False) -> tuple[Realized | None, str]:
        """Realize the attempts, each through its topological paths cheapest first (at most
        ``max_topological_paths``; a ``turn`` has one), until one gives a valid path.

        ``corridors_first``: every attempt in its cheapest corridor before any attempt in its
        second, and so on (:meth:`candidates`); else each attempt through all its corridors
        before the next attempt (the paper's order: "choose another topological path").
        A corridor whose leader path is that of a corridor the same attempt tried already (two
        region sequences widened to the same regions, :meth:`wsplan.workspace.path_source.PathSource.path`)
        would give the same states and the same failure: it is skipped.
        ``max_corridors``: corridors per attempt (default ``max_topological_paths``).
        ``defer_enclosing``: a fixed base's corridors in the order of :meth:`ranked_corridors`.
        ``drag_pools``: FindNextState's states are realized as a pool (:meth:`realize_states`),
        not stretch by stretch.

        A state FindNextState could not make valid is dropped (the stretch between its valid
        neighbours is coordinated and, where needed, subdivided instead) or, without
        ``drop_invalid``, sends the attempt on to its next topological path.  ``polish_rounds``: each
        realized sequence is pruned in that many rounds and shortened (:meth:`polished`; None: as
        realized, the paper).
        ``stats`` (a :class:`wsplan.pipelines.default.PlanStats`) is updated; ``trace`` keeps the last
        attempt's internals.  Returns the path (None if none) and why the last attempt failed."""
        world, chain, timers = self.world, self.world.chain, self.timers
        P_start, P_goal = chain.keypoints(scenario.start)[0], chain.keypoints(scenario.goal)[0]
        reason = "no topological path"
        tried: set[tuple] = set()  # (attempt, leader path) pairs realized
        for attempt, n_corr, corridor in self.candidates(attempts, P_start, P_goal, corridors_first, max_corridors,
                                                         defer_enclosing):
            if time.perf_counter() > deadline:
                return None, reason if BUDGET_EXHAUSTED in reason else exhausted("topological_search")
            kind, primary, reverse = attempt
            how = attempt.label()
            Ps, Pg = (P_goal, P_start) if reverse else (P_start, P_goal)
            if kind == "joint":  # a pool: its invalid states are left to the gaps between valid motions
                Q, motion_ok = self.joint_pool(scenario)[1:]
                states, pool, turn, where = chain.keypoints(Q), (Q, motion_ok), None, how
            else:
                if kind == "direct":
                    t0 = time.perf_counter()
                    leader = self.leader_path(primary, Ps, Pg, corridor)[1]  # cached: states() takes it from there
                    timers.add("intermediate_states", t0)
                    key = (kind, primary, reverse, np.asarray(leader).tobytes())
                    if key in tried:
                        stats.duplicate_corridors = (stats.duplicate_corridors or 0) + 1
                        continue
                    tried.add(key)
                stats.topological_paths_tried += 1
                stats.primaries_tried.append(int(primary))
                where = f"{how}, corridor {n_corr}"
                t0 = time.perf_counter()
                states, why, disc, turn = self.states(kind, primary, Ps, Pg, corridor)
                timers.add("intermediate_states", t0)
                if trace is not None:
                    trace["disc_paths"] = [np.asarray(d).tolist() for d in disc]
                if states is None:
                    reason = f"{where}: {why}"
                    continue
                valid = world.is_valid_batch(chain.from_keypoints(states))
                valid[0] = valid[-1] = True
                if not valid.all() and not drop_invalid:
                    reason = f"{where}: {int((~valid).sum())} FindNextState states stay in collision"
                    continue
                stats.dropped_states = (stats.dropped_states or 0) + int((~valid).sum())
                states, pool = states[valid], None
                if drag_pools:
                    pool = self.checked_pool(pool_configs(chain, states, *planned_ends(scenario, reverse)))
            res = self.realize_states(how, primary, reverse, states, turn, scenario, stats, deadline, trace,
                                      polish_rounds, pool)
            if res.ok:
                return res, ""
            reason = f"{where}: {res.reason}"
        return None, reason

    def realize_states(self, how: str, primary: int, reverse: bool, states: np.ndarray, turn, scenario, stats,
                       deadline: float, trace, polish_rounds: int | None,
                       pool: tuple[np.ndarray, np.ndarray] | None = None) -> Realized:
        """Coordinate, check and subdivide one candidate's states (:meth:`realize`), with primary
        ``primary``, planned backwards when ``reverse``; on success ``stats.solved_by`` is
        ``how`` and ``stats.reversal`` the candidate's ``turn``.  ``pool``: the states' configurations
        ``(M, dof)`` and the validity of each linear motion between them: the states are a pool,
        realized as runs of valid motions and gaps (:meth:`wsplan.realize.subdivision.Realizer.run_pool`)."""
        o = self.opts
        qs, qg = planned_ends(scenario, reverse)
        realizer = Realizer(self.world, self.tree0.with_root(primary), self.space, self.source.free_path,
                            o.coordination, o.fns, o.subdivision, self.pinned, self.timers, deadline)
        if pool is not None:
            res = realizer.run_pool(states, *pool)
        else:
            res = realizer.run(states, qs, qg)
        self._offer(res, reverse)
        if polish_rounds is not None:
            res = realizer.prune(res, polish_rounds)
            self._offer(res, reverse)
            res = realizer.shortcut(res)
            self._offer(res, reverse)
        stats.intermediate_states = int(len(res.states))
        stats.record_realization(res)
        stats.unconverged_coordinations = (stats.unconverged_coordinations or 0) + res.unconverged
        if reverse:
            res.waypoints = res.waypoints[::-1].copy()
            res.keypoint_paths = res.keypoint_paths[::-1].copy()
            res.states = res.states[::-1].copy()
        if trace is not None:  # the last attempt's internals, failed or not
            trace["intermediate_states"] = res.states.tolist()
            trace["keypoint_paths"] = res.keypoint_paths.tolist()
            trace["waypoints"] = res.waypoints.tolist()
        if res.ok:
            stats.solved_by = how
            stats.reversal = turn
        return res

    def joint_search(self, scenario, primary: int, options: SearchOptions, stats, deadline: float, trace,
                     polish_rounds: int | None) -> tuple[Realized | None, str]:
        """The last resort: a joint-space path from start to goal by :func:`wsplan.realize.local_bridge.search`
        with ``options``, until ``deadline``; its motions, cut at the leader's step, are realized as
        a pool (:meth:`realize_states`: coordinated where that is valid, else the search's own) and
        polished (``polish_rounds``), the chain rooted at ``primary`` (the search's own path where the deadline comes
        first).  ``stats.solved_by`` is ``search:<primary>`` on success.  Returns the path (or None)
        and why there is none."""
        chain = self.world.chain
        t0 = time.perf_counter()
        length = self.leader_path(primary, chain.keypoints(scenario.start)[0], chain.keypoints(scenario.goal)[0],
                                  None)[0]
        self.timers.add("topological_search", t0)
        if not np.isfinite(length):  # no key point can move where it need be: no search can help
            return None, f"no disc path for key point {primary}: no joint-space search"
        t0 = time.perf_counter()
        W = search(self.world, scenario.start, scenario.goal, options, deadline)
        self.timers.add("joint_search", t0)
        if W is None:
            return None, exhausted("joint_search")
        Q = np.concatenate([joint_motion(chain, a, b, self.leader_step)[:-1] for a, b in zip(W[:-1], W[1:])]
                           + [W[-1:]])
        how = f"search:{primary}"
        res = self.realize_states(how, primary, False, chain.keypoints(Q), None, scenario, stats, deadline, trace,
                                  polish_rounds, pool=self.checked_pool(Q))
        if not res.ok:  # the deadline came in the realization: the search's own path is valid
            P = chain.keypoints(W)
            res, stats.solved_by = Realized(True, W, P, P, how=how), how
            self._offer(res, False)
        return res, ""

    def _offer(self, res: Realized, reverse: bool) -> None:
        if self.progress is not None:
            self.progress.offer(self.world, res, reverse)

    def checked_pool(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A pool for :meth:`realize_states`: configurations ``Q`` and whether each linear motion
        between consecutive ones passes the judge's rule (time: ``checking``)."""
        t0 = time.perf_counter()
        ok = check_paths(self.world, [Q])[0].ok
        self.timers.add("checking", t0)
        return Q, ok

    def joint_pool(self, scenario) -> tuple[float, np.ndarray, np.ndarray]:
        """(estimated sweep, configurations, validity of each motion) of the pool on the joint-space
        motion from start to goal (:func:`joint_motion` at the leader's step; computed once)."""
        if self._joint is None:
            t0 = time.perf_counter()
            chain = self.world.chain
            Q = joint_motion(chain, scenario.start, scenario.goal, self.leader_step)
            cost, motion_ok = pool_estimate(self.world, chain.keypoints(Q), Q)
            self._joint = (cost, Q, motion_ok)
            self.timers.add("intermediate_states", t0)
        return self._joint

    def with_joint_pool(self, attempts: list[Attempt], scenario, corridors_first: bool,
                        defer_enclosing: bool) -> list[Attempt]:
        """``attempts`` with the joint-space pool (kind ``joint``, led by the first attempt's
        primary) before them where its estimated sweep (:func:`wsplan.states.trail.pool_estimate`) is below
        that of the first attempt's states in its first corridor, or that attempt has none; else
        right after that attempt: the cheaper pool first, as the trail candidates are ranked (a
        short arm's drag needs no subdivision where the joint-space motion needs several)."""
        joint = Attempt("joint", attempts[0].primary)
        chain = self.world.chain
        P_start, P_goal = chain.keypoints(scenario.start)[0], chain.keypoints(scenario.goal)[0]
        first = next(self.candidates(attempts[:1], P_start, P_goal, corridors_first, 1, defer_enclosing), None)
        if first is not None:
            (kind, e, reverse), _, corridor = first
            qs, qg = planned_ends(scenario, reverse)
            t0 = time.perf_counter()
            Ps, Pg = (P_goal, P_start) if reverse else (P_start, P_goal)
            states = self.states(kind, e, Ps, Pg, corridor).states
            theirs = math.inf if states is None else pool_estimate(self.world, states,
                                                                   pool_configs(chain, states, qs, qg))[0]
            self.timers.add("intermediate_states", t0)
            if theirs <= self.joint_pool(scenario)[0]:
                return attempts[:1] + [joint] + attempts[1:]
        return [joint] + attempts

    def candidates(self, attempts: list[Attempt], P_start: np.ndarray, P_goal: np.ndarray,
                   corridors_first: bool, max_corridors: int | None = None, defer_enclosing: bool = False
                   ) -> Iterator[tuple[Attempt, int, list[int] | None]]:
        """(attempt, corridor number, corridor) in the order :meth:`realize` tries them, lazily:
        a corridor is searched for only when its turn comes (time: ``topological_search``).

        Attempt after attempt, each through its corridors; or, ``corridors_first``, corridor
        number 0 of every attempt, then number 1 of those that have one, and so on: on dead-end
        corridors the turns and the forward leads fail in all their corridors before the backward
        lead solves in its first.  At most ``max_corridors``
        (default ``max_topological_paths``) per attempt; ``defer_enclosing``: a fixed base's
        corridors in the order of :meth:`ranked_corridors`."""
        n_max = self.opts.max_topological_paths if max_corridors is None else max_corridors

        def corridors(attempt):
            kind, primary, reverse = attempt
            Ps, Pg = (P_goal, P_start) if reverse else (P_start, P_goal)
            if kind != "direct":
                yield None
            elif defer_enclosing and self.pinned is not None:
                yield from itertools.islice(self.ranked_corridors(primary, Ps, Pg), n_max)
            else:
                yield from itertools.islice(self.source.corridors(Ps[primary], Pg[primary]), n_max)

        def timed(it):
            while True:
                t0 = time.perf_counter()
                item = next(it, StopIteration)
                self.timers.add("topological_search", t0)
                if item is StopIteration:
                    return
                yield item

        if not corridors_first:
            for attempt in attempts:
                for n_corr, corridor in enumerate(timed(corridors(attempt))):
                    yield attempt, n_corr, corridor
            return
        live = [(attempt, timed(corridors(attempt))) for attempt in attempts]
        n_corr = 0
        while live:
            still = []
            for attempt, it in live:
                corridor = next(it, StopIteration)
                if corridor is not StopIteration:
                    still.append((attempt, it))
                    yield attempt, n_corr, corridor
            live, n_corr = still, n_corr + 1

    def ranked_corridors(self, e: int, Ps: np.ndarray, Pg: np.ndarray) -> Iterator[list[int] | None]:
        """End ``e``'s corridors, cheapest first, but those whose leader path the chain cannot join
        and leave without sweeping an obstacle deferred (lazily: only corridors up to the first
        good one are looked at).  Dragged by its end, a mobile chain lies along the last chain
        length of the leader's path before it straightens into the goal chain (and leaves the
        start chain along the first): where the loop between the two encloses an obstacle -- the
        path comes round the wrong side of it -- the final stretch must cross it and subdivision
        cannot help.

        A fixed base is not dragged along the path; its chain sweeps from the start chain to the
        goal chain while the leader follows its path, so the loop from the base along the start
        chain to the leader, along the leader's path and back along the goal chain must enclose
        no obstacle (:meth:`_base_loop_blocked`)."""
        blocked = self._end_loops_blocked if self.pinned is None else self._base_loop_blocked
        deferred = []
        for corridor in itertools.islice(self.source.corridors(Ps[e], Pg[e]), self.opts.max_topological_paths):
            length, path = self.leader_path(e, Ps, Pg, corridor)
            if (self.world.polygons and math.isfinite(length) and len(path) >= 2
                    and blocked(e, path, Ps, Pg)):
                deferred.append(corridor)
            else:
                yield corridor
        yield from deferred

    def leader_path(self, e: int, Ps: np.ndarray, Pg: np.ndarray, corridor) -> tuple[float, np.ndarray]:
        """End e's disc path Ps[e] -> Pg[e] in ``corridor`` (cached: ranking and placing both ask)."""
        key = (e, Ps[e].tobytes(), Pg[e].tobytes(), None if corridor is None else tuple(corridor))
        if key not in self._leader_paths:
            self._leader_paths[key] = self.source.path(Ps[e], Pg[e], corridor)
        return self._leader_paths[key]

    def _end_loops_blocked(self, e: int, path: np.ndarray, Ps: np.ndarray, Pg: np.ndarray) -> bool:
        L = float(self.tree0.lengths.sum())
        c = arclength(path)
        order = np.arange(len(Ps)) if e == 0 else np.arange(len(Ps))[::-1]  # e first
        x_in = point_at(path, c, np.array([max(0.0, c[-1] - L)]))[0]
        x_out = point_at(path, c, np.array([min(c[-1], L)]))[0]
        loops = [np.vstack([x_in, path[c > c[-1] - L], Pg[order][1:]]),  # into the goal chain
                 np.vstack([x_out, path[c < L][::-1], Ps[order][1:]])]  # out of the start chain
        return any(loop_encloses(self.world.polygons, ring) for ring in loops)

    def _base_loop_blocked(self, e: int, path: np.ndarray, Ps: np.ndarray, Pg: np.ndarray) -> bool:
        """Whether the loop from the pinned base (key point 0) along the start chain to ``e``, along
        e's path and back along the goal chain encloses an obstacle: the chain would have to sweep
        it (the leader's path goes round the other side of it from the goal chain)."""
        ring = np.vstack([Ps[: e + 1], path[1:-1], Pg[e::-1]])
        return loop_encloses(self.world.polygons, ring)

    def _seq(self, root: int, P0: np.ndarray, path: np.ndarray) -> np.ndarray:
        return intermediate_states(self.tree0.with_root(root), P0, path, self.space, self.opts.fns,
                                   self.leader_step, self.pinned, self.source.deadline).states

    def states(self, kind: str, e: int, Ps: np.ndarray, Pg: np.ndarray, corridor) -> StateSequence:
        """The states of attempt ``kind`` led by ``e`` from Ps to Pg in ``corridor`` (ending at Pg).
        Cached: FindNextState's pools among the trail candidates (:func:`wsplan.pipelines.trails.fns_pools`)
        and the attempts after them ask for the same ones (deterministic, so the same states; a copy
        each time)."""
        key = (kind, e, Ps.tobytes(), Pg.tobytes(), None if corridor is None else tuple(corridor))
        if key not in self._states:
            self._states[key] = self._states_of(kind, e, Ps, Pg, corridor)
        seq = self._states[key]
        return seq._replace(states=None if seq.states is None else seq.states.copy())

    def _states_of(self, kind: str, e: int, Ps: np.ndarray, Pg: np.ndarray, corridor) -> StateSequence:
        if kind == "direct":
            length, leader = self.leader_path(e, Ps, Pg, corridor)
            if not math.isfinite(length):
                return StateSequence(None, "no disc path", [], None)
            states = list(self._seq(e, Ps, leader))
            rev, info = reversal_states(self.world, states[-1], Pg, self.opts.reversal, self.pinned is not None)
            if rev is not None:
                states.extend(rev)
            turn = {"kind": "in_place_at_goal" if rev is not None else "none",
                    "angle": float(info["angle"]), "needed": bool(info["needed"])}
            states.append(Pg)
            return StateSequence(np.stack(states), "", [leader], turn)
        # turn: lead out with e, turn in place at a spot near the goal, lead in with the other end
        ends = [int(x) for x in self.tree0.ends()]
        e2 = ends[1] if e == ends[0] else ends[0]
        half = 0.5 * float(self.tree0.lengths.sum())
        spots, radius = turn_spots(self.world, float(self.tree0.lengths.sum()), [Pg.mean(axis=0)], 4,
                                   self.space.obstacles)
        for c in spots:
            l1, p1 = self.source.path(Ps[e], c)
            if not math.isfinite(l1) or len(p1) < 2:
                continue
            T = c + half * unit(p1[-1] - p1[-2])  # go past c so the trailing chain straddles it
            l2, p2 = self.source.path(Ps[e], T)
            if not math.isfinite(l2):
                continue
            s1 = self._seq(e, Ps, p2)
            L = s1[-1]
            rot = turn_in_place(self.world, L, np.pi, c, self.opts.reversal.step_angle)
            if rot is None:
                continue
            l3, p3 = self.source.path(rot[-1][e2], Pg[e2])
            if not math.isfinite(l3):
                continue
            s2 = self._seq(e2, rot[-1], p3)
            return StateSequence(np.concatenate([s1, rot, s2[1:], Pg[None]]), "", [p2, p3],
                                 {"kind": "turn", "spot": [float(v) for v in c]})
        return StateSequence(None, f"no turning spot with clearance {radius:.2f} reachable near the goal", [], None)
