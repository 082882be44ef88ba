"""The trail pipeline of the planner (module docstring of :mod:`wsplan.pipelines.default`, stage 3):
pools of states along the leader's trail (:class:`Trails`), led by either chain end, with or
without the start and goal chains' cusps, turned in place (Fig. env1) where both ends have a cusp
in a narrow place, and FindNextState's own states as pools of the same kind; the cheapest
candidate of each kind is realized (:func:`realize_best`).

Paper: Algorithm 1's placement (Section 3) along the leader's trail, and the reversal of Fig. env1.
A departure in itself: the paper drags each follower towards its previous position (the
departures in :mod:`wsplan.pipelines.default`).
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass

import numpy as np

from scenarios import Scenario, World
from wsplan.core.budget import BudgetExhausted
from wsplan.core.motion_check import motion_gaps, path_sweep
from wsplan.core.polyline import arclength, clean_polyline, end_cosines, point_at, unit
from wsplan.pipelines.attempts import AttemptContext
from wsplan.pipelines.run import PathProgress, record_trail
from wsplan.pipelines.strategies import Job, Proposal
from wsplan.realize.subdivision import Realized, Realizer
from wsplan.states.reversal import turn_in_place, turn_spots
from wsplan.states.trail import (
    TrailOptions,
    TrailRelaxer,
    leg_states,
    loop_encloses,
    pool_configs,
    pool_estimate,
)
from wsplan.workspace.passages import build_walls, narrow_passages, straight_through
from wsplan.workspace.path_source import PathSource


@dataclass
class Candidate:
    """A pool of trail states, ready to be realized."""

    bad: int  # invalid motions (bridged when realized)
    pool: np.ndarray  # (M, K, 2) states, first = start, last = goal
    Q: np.ndarray  # (M, dof) their configurations
    motion_ok: np.ndarray  # (M - 1,) validity of each linear motion
    how: str  # kind: trail:<leader>[:cut] | turn
    bodies: list  # the leaders' relaxed disc paths (for the figures)
    cost: float  # estimated sweep (the paper's objective)
    blocked: bool = False  # a gap whose bridge must sweep an obstacle (not realized)


class _Shared:
    """What every view of one problem's trails shares: the disc path cache, the corridors used,
    the passages' walls, the legs built and the time of corridor and disc path queries."""

    def __init__(self):
        self.paths: dict[tuple, tuple[float, np.ndarray]] = {}
        self.corridors: set = set()
        self.walls = None
        self.legs = 0
        self.search_s = 0.0


class Trails:
    """Trail-following legs (:mod:`wsplan.states.trail`) for a mobile-base chain: pools of states whose
    motions are checked in one batch, tried leader by leader and clearance by clearance.

    A view of the problem fixed at one topological corridor of every query (:attr:`corridor`, 0 =
    the cheapest) and at plain or straight-through-passages legs (:attr:`axes`); :meth:`in_corridor`
    and :meth:`through_passages` give the other views, which share every cache."""

    def __init__(self, scenario: Scenario, world: World, source: PathSource, opts: TrailOptions,
                 progress: PathProgress | None = None):

        self.world, self.source, self.opts = world, source, opts
        self.progress = progress  # every realized path and its shortenings are offered to it
        self.chain = world.chain
        self.r = world.r
        self.n = self.chain.n
        self.step = opts.step_frac * scenario.robot.width
        obst = source.solid  # the union the decomposition made (thousands of overlapping polygons: seconds)
        self.relaxer = TrailRelaxer(world, obst, opts.clear_frac * self.r, self.step, opts.relax_rounds)
        self._shared = _Shared()
        self._corridor = 0
        self._axes = False

    def _view(self, corridor: int, axes: bool) -> "Trails":
        view = copy.copy(self)
        view._corridor, view._axes = corridor, axes
        return view

    def in_corridor(self, k: int) -> "Trails":
        """These trails with every leg in topological corridor number ``k`` of its query."""
        return self._view(k, self._axes)

    def through_passages(self) -> "Trails":
        """These trails in the cheapest corridor, every leg straight through the narrow passages its
        leader's path takes (:attr:`~wsplan.states.trail.TrailOptions.axis_width`)."""
        return self._view(0, True)

    @property
    def corridor(self) -> int:
        """Which topological path of each query the legs take (0 = the cheapest)."""
        return self._corridor

    @property
    def axes(self) -> bool:
        """Whether the legs go straight through narrow passages (:attr:`TrailOptions.axis_width`)."""
        return self._axes

    @property
    def legs(self) -> int:
        """Legs built so far, over every view."""
        return self._shared.legs

    @property
    def corridors(self) -> set:
        """The topological paths the legs used, over every view."""
        return self._shared.corridors

    @property
    def search_s(self) -> float:
        """Time of corridor and disc path queries, over every view (the topological search stage)."""
        return self._shared.search_s

    def path(self, a: np.ndarray, b: np.ndarray, k: float) -> tuple[float, np.ndarray]:
        """The disc path a -> b with clearance k r in topological corridor number :attr:`corridor`
        of the query (cached); infinitely long when the query has no such corridor."""
        key = (tuple(np.round(a, 12)), tuple(np.round(b, 12)), float(k), self._corridor, self._axes)
        paths = self._shared.paths
        if key not in paths and self._axes:
            paths[key] = self._through_passages(a, b, k)
        elif key not in paths:
            t0 = time.perf_counter()
            found, corridor = self._corridor_of(a, b)
            if found:
                self._shared.corridors.add(tuple(corridor) if corridor is not None else None)
                paths[key] = self.source.path(a, b, corridor, radius=k * self.r)
            else:
                paths[key] = (math.inf, np.zeros((0, 2)))
            self._shared.search_s += time.perf_counter() - t0
        return paths[key]

    def book_search_time(self, timers, since: float = 0.0) -> None:
        """Move the time of corridor and disc path queries made since :attr:`search_s` was
        ``since`` from the stage timer ``intermediate_states`` (which the pipeline's calls time as a
        whole) to ``topological_search``."""
        moved = self._shared.search_s - since
        timers["topological_search"] = timers.get("topological_search", 0.0) + moved
        timers["intermediate_states"] = timers.get("intermediate_states", 0.0) - moved

    def _through_passages(self, a: np.ndarray, b: np.ndarray, k: float) -> tuple[float, np.ndarray]:
        """The disc path a -> b (clearance k r) via the straight leg through each narrow passage
        the plain one takes (:mod:`wsplan.workspace.passages`); the plain path where a leg has no way."""
        plain = self._view(self._corridor, False)
        length, path = plain.path(a, b, k)
        if not math.isfinite(length) or len(path) < 2:
            return length, path
        if self._shared.walls is None:
            self._shared.walls = build_walls(self.world.bounds, self.relaxer.solid)
        walls = self._shared.walls
        passages = narrow_passages(walls, path, self.opts.axis_width * 2 * self.r, self.r)
        lead = self.opts.axis_lead * float(self.chain.lengths.max())
        parts, here = [], np.asarray(a, dtype=float)
        for passage in passages:
            A, B = straight_through(walls, passage, k * self.r, lead)
            to_A = plain.path(here, A, k)[1]
            if len(to_A) < 2:
                return length, path
            parts += [to_A, np.stack([A, B])]
            here = B
        rest = plain.path(here, b, k)[1]
        if not passages or len(rest) < 2:
            return length, path
        P = clean_polyline(np.concatenate(parts + [rest]))
        return float(arclength(P)[-1]), P

    def detour(self, P_start: np.ndarray, P_goal: np.ndarray) -> float:
        """The smaller ratio, over both chain ends e, of the first leg's disc path (end e to the
        goal of the other end, as :func:`trail_solution` asks for it: cached) to its straight
        distance; 1 when there is none."""
        ratios = []
        for e in (0, self.n):
            for k in self.opts.radii:
                length, p = self.path(P_start[e], P_goal[self.n - e], k)
                if math.isfinite(length) and len(p) >= 2:
                    ratios.append(length / max(float(np.linalg.norm(p[-1] - p[0])), 1e-12))
                    break
        return min(ratios, default=1.0)

    def own_ways(self, P_start: np.ndarray, P_goal: np.ndarray) -> float:
        """About what a chain that moves each key point on its own short way sweeps (a trail makes
        the followers take the leader's way): the key points' straight moves times the ends'
        :meth:`detour`, and where the chain :meth:`must_turn`, a half turn more (pi times the key
        points' distances from their centroid, of the more folded of the start and goal chains)."""
        est = float(np.linalg.norm(P_goal - P_start, axis=1).sum()) * self.detour(P_start, P_goal)
        if self.must_turn(P_start, P_goal):
            est += math.pi * min(float(np.linalg.norm(P - P.mean(axis=0), axis=1).sum()) for P in (P_start, P_goal))
        return est

    def lead(self, P_start: np.ndarray, P_goal: np.ndarray, e: int) -> tuple[np.ndarray, bool]:
        """How well end e leads: the cosines where the leader's disc path leaves the start chain
        and where it joins the goal chain (a smooth trail near 1, a cusp near -1), and whether a
        cusp lies in a narrow place (clearance < 3 r), where no bridge can turn the chain."""
        n = self.n
        nb, tail = (1, n) if e == 0 else (n - 1, 0)
        for k in self.opts.radii:  # the path the first leg will take
            length, p = self.path(P_start[e], P_goal[tail], k)
            if math.isfinite(length) and len(p) >= 2:
                break
        else:
            return np.array([-2.0, -2.0]), True
        goal_dir = P_goal[tail + (1 if tail == 0 else -1)] - P_goal[tail]
        cos = end_cosines(P_start[e] - P_start[nb], p, goal_dir)
        cusp = cos < self.opts.turn_below
        narrow = self.clearance(np.stack([P_start[e], P_goal[tail]])) < 3 * self.r
        return cos, bool((cusp & narrow).any())

    def must_turn(self, P_start: np.ndarray, P_goal: np.ndarray) -> bool:
        """Whether the chain has to turn round on its way: either end's trail has a cusp where it
        leaves the start chain or joins the goal chain (the end in front at the start is behind
        at the goal)."""
        return all(float(self.lead(P_start, P_goal, e)[0].min()) < self.opts.turn_below for e in (0, self.n))

    def clearance(self, pts: np.ndarray) -> np.ndarray:
        """Distance of points to the nearest obstacle or wall."""
        import shapely

        xmin, ymin, xmax, ymax = self.world.bounds
        d = np.minimum.reduce([pts[:, 0] - xmin, xmax - pts[:, 0], pts[:, 1] - ymin, ymax - pts[:, 1]])
        if self.world.polygons:
            d = np.minimum(d, shapely.distance(self.relaxer.solid, shapely.points(pts)))
        return d

    def _corridor_of(self, a: np.ndarray, b: np.ndarray) -> tuple[bool, list[int] | None]:
        """(whether it exists, corridor number :attr:`corridor` of the query a -> b)."""
        for i, corridor in enumerate(self.source.corridors(a, b)):
            if i == self.corridor:
                return True, corridor
        return False, None

    def legs_for(self, P_from: np.ndarray, e: int, P_to: np.ndarray | None, target: np.ndarray | None = None,
                 from_chain: bool = True, into_chain: bool = True):
        """Pools of one leg led by end ``e`` from P_from to P_to (or its leader to ``target``),
        one per clearance of :attr:`TrailOptions.radii`, each ``(M, K, 2)`` and starting with
        P_from, ending with P_to when given (see :func:`wsplan.states.trail.leg_states` for the modes).
        Where a mode leaves a cusp out, the first / last motion is left to the bridge."""
        tail = self.n - e
        order = np.arange(self.n + 1)[::-1] if e == self.n else np.arange(self.n + 1)  # leader first
        into_chain = into_chain and P_to is not None
        goal_pt = (P_to[tail] if into_chain else P_to[e]) if P_to is not None else target
        for k in self.opts.radii:
            self.source.deadline.check("intermediate_states")
            length, path = self.path(P_from[e], goal_pt, k)
            if not math.isfinite(length) or len(path) < 2:
                continue
            self._shared.legs += 1
            head = P_from[order[::-1]] if from_chain else path[:1]
            tail_pts = P_to[order[::-1]] if into_chain else np.zeros((0, 2))
            body = self.relaxer.relax(head, path, tail_pts, self.chain.lengths)
            pool = leg_states(P_from, e, body, P_to, self.step, from_chain, into_chain)
            if not from_chain:
                pool = np.concatenate([P_from[None], pool])
            if P_to is not None and not into_chain:
                pool = np.concatenate([pool, P_to[None]])
            yield pool, body

    def offer(self, res: Realized) -> None:
        """Offer a realized path to the call's snapshots (:class:`wsplan.pipelines.run.PathProgress`)."""
        if self.progress is not None:
            self.progress.offer(self.world, res)

    def sweep(self, W: np.ndarray) -> float:
        """The paper's objective: summed key-point path length along the dense path."""
        return path_sweep(self.world, W)

    def candidate(self, pool: np.ndarray, q_first: np.ndarray, q_last: np.ndarray, how: str,
                  bodies: list) -> Candidate:
        """The pool checked, with its estimated sweep: that of its linear motions, the invalid
        ones (to be bridged) counted pi/2 times their key points' straight moves (a swing)."""
        self.source.deadline.check("intermediate_states")
        Q = pool_configs(self.chain, pool, q_first, q_last)
        cost, mo = pool_estimate(self.world, pool, Q)
        # a gap's bridge moves the chain from one side of the loop its end chains make to the other
        blocked = any(loop_encloses(self.world.polygons, np.vstack([pool[a], pool[b][::-1]]))
                      for a, b in motion_gaps(mo))
        return Candidate(int((~mo).sum()), pool, Q, mo, how, bodies, cost, blocked)



def trail_solution(trails: Trails, scenario: Scenario, P_start: np.ndarray, P_goal: np.ndarray,
                   realizer: Realizer, stats, timers, deadline: float, pool_share: float,
                   fns: AttemptContext | None = None):
    """The trail pipeline (module docstring, stage 3): legs led by either end, through the start
    and goal chains or leaving out their cusps, and the turn in place (Fig. env1) first when both
    ends have a cusp in a narrow place, else when nothing else could be realized.  ``fns``: where
    given, FindNextState's states join the candidates as pools (:func:`fns_pools`);
    ``pool_share``: of the time left, what one pool's subdivision may take (:func:`realize_best`)."""
    n = trails.n
    qs, qg = scenario.start, scenario.goal

    t0 = time.perf_counter()
    score = {e: trails.lead(P_start, P_goal, e) for e in (0, n)}
    turn_first = all(score[e][1] for e in score)
    out_ends = sorted(score, key=lambda e: -score[e][0][0])  # best departure first
    cands: list[Candidate] = []
    if turn_first:
        cands += turn_pool(trails, P_start, P_goal, qs, qg, out_ends, deadline)
    if not any(c.bad == 0 for c in cands):
        for e in sorted(score, key=lambda e: -score[e][0].min()):
            if any(c.bad == 0 and c.how == f"trail:{n - e}" and score[n - e][0].min() >= 0 for c in cands):
                break  # the other end leads smoothly through both chains and its pool is valid
            # the trail through the start and goal chains, and the one that leaves out their cusps;
            # each with its first clearance whose pool is valid throughout (else its best, trying
            # smaller clearances while they reduce the invalid motions)
            smooth = tuple(bool(v) for v in score[e][0] >= trails.opts.turn_below)
            for mode in dict.fromkeys([(True, True), smooth]):
                mine = []
                for pool, body in trails.legs_for(P_start, e, P_goal, from_chain=mode[0], into_chain=mode[1]):
                    mine.append(trails.candidate(pool, qs, qg, f"trail:{e}" + ("" if all(mode) else ":cut"), [body]))
                    if mine[-1].bad == 0 or (len(mine) > 1 and mine[-1].bad >= mine[-2].bad):
                        break  # valid, or a smaller clearance does not help
                if mine:
                    cands.append(min(mine, key=lambda c: c.bad))
    # FindNextState's states compete (the paper's own placement) -- but not with a valid turn in
    # place tried first: its drag does not turn a chain round in a narrow place either
    if fns is not None and (not any(c.bad == 0 for c in cands) or (trails.opts.fns_always and not turn_first)):
        cands += fns_pools(fns, trails, P_start, P_goal, scenario)
    timers.add("intermediate_states", t0)
    res = realize_best(cands, realizer, stats, trails, deadline, pool_share)
    if (res is None or not res.ok) and not turn_first and time.perf_counter() < deadline:
        t0 = time.perf_counter()
        turned = turn_pool(trails, P_start, P_goal, qs, qg, out_ends, deadline)
        timers.add("intermediate_states", t0)
        res = realize_best(turned, realizer, stats, trails, deadline, pool_share) or res
    return res


def through_passages(trails: Trails, scenario: Scenario, P_start: np.ndarray, P_goal: np.ndarray,
                     realizer: Realizer, stats, timers, deadline: float, pool_share: float):
    """The trail pipeline once more, every leg straight through the narrow passages its leader's
    path takes (:attr:`~wsplan.states.trail.TrailOptions.axis_width`, :mod:`wsplan.workspace.passages`),
    in the cheapest corridor (:meth:`Trails.through_passages`); the result's ``how`` ends in ``:axes``.
    The planner's retry where neither the trails nor the FindNextState attempts found a path."""
    searched = trails.search_s
    try:
        res = trail_solution(trails.through_passages(), scenario, P_start, P_goal, realizer, stats, timers, deadline,
                             pool_share)
    finally:
        trails.book_search_time(timers, searched)
    if res is not None:
        res.how += ":axes"
    return res


def fns_pools(ctx: "AttemptContext", trails: Trails, P_start: np.ndarray, P_goal: np.ndarray,
               scenario: Scenario) -> list[Candidate]:
    """FindNextState's states led by either chain end through its first ranked corridor, as pools
    of the same kind as the trails' (their linear motions checked, their sweep estimated)."""
    out = []
    for e in (0, trails.n):
        corridors = (ctx.ranked_corridors(e, P_start, P_goal) if trails.opts.rank_corridors
                     else ctx.source.corridors(P_start[e], P_goal[e]))
        corridor = next(corridors, StopIteration)
        if corridor is StopIteration:
            continue
        states, _, disc, _ = ctx.states("direct", e, P_start, P_goal, corridor)
        if states is not None:
            out.append(trails.candidate(states, scenario.start, scenario.goal, f"fns:{e}", disc))
    return out


def realize_best(cands: list[Candidate], realizer: Realizer, stats, trails: Trails, deadline: float,
                 pool_share: float):
    """Realize the cheapest candidate (by estimate) of each kind -- led by either end, with or
    without the chains' cusps, turned -- cheapest first, and keep the shortest valid result; stop
    once a result is shorter than the next candidate's pool as it stands, or after
    :attr:`~wsplan.states.trail.TrailOptions.realize` candidates with a result
    (:attr:`~wsplan.states.trail.TrailOptions.realize_unsolved` without one).  Realizing shortens a
    pool a lot, so that stop is greedy: realizing every kind gains little at much more time."""
    kinds: dict[str, Candidate] = {}
    for c in cands:
        # such a bridge fails after the subdivision's whole depth (docs/tuning.md)
        if c.blocked and trails.opts.rank_corridors:
            continue
        if c.how not in kinds or c.cost < kinds[c.how].cost:
            kinds[c.how] = c
    res, best_len, kept = None, math.inf, None
    todo = sorted(kinds.values(), key=lambda c: c.cost)[: max(trails.opts.realize, trails.opts.realize_unsolved)]
    for i, cand in enumerate(todo):
        if best_len <= cand.cost:  # already shorter than this pool as it stands
            break
        if i >= (trails.opts.realize if math.isfinite(best_len) else trails.opts.realize_unsolved):
            break
        # the subdivision of one pool may take at most pool_share of the time left (the last one all
        # of it), so that a pool it cannot realize leaves the next ones their chance
        now = time.perf_counter()
        cap = deadline if i == len(todo) - 1 else now + pool_share * max(deadline - now, 0.0)
        r = realize_candidate(cand, realizer, stats, trails, cap)
        length = trails.sweep(r.waypoints) if r.ok else math.inf
        if res is None or length < best_len:
            res, best_len, kept = r, length, dict(stats.trail)
        if time.perf_counter() > deadline:
            break
    if kept is not None:
        stats.trail = kept
    return res


def realize_candidate(c: Candidate, realizer: Realizer, stats, trails: Trails, cap: float | None = None):
    """Realize pool ``c``, its subdivision stopped at ``cap`` (perf_counter time; None: the
    realizer's deadline), then prune and shorten it."""
    stats.trail = {"solved_by": c.how, "pool_states": int(len(c.pool)), "pool_bad_motions": c.bad,
                      "legs": trails.legs, "corridor": trails.corridor}
    capped = realizer if cap is None else realizer.until(min(cap, realizer.deadline))
    res = (capped.run_pool(c.pool, c.Q, c.motion_ok) if trails.opts.realize_pools
           else capped.run(c.pool, c.Q[0], c.Q[-1]))
    trails.offer(res)
    if trails.opts.prune_rounds:
        res = realizer.prune(res, trails.opts.prune_rounds)
        trails.offer(res)
    res = realizer.shortcut(res)
    trails.offer(res)
    res.how = c.how
    res.disc_paths = [np.asarray(b).tolist() for b in c.bodies]
    return res


def turn_pool(trails: Trails, P_start, P_goal, qs, qg, ends, deadline) -> list[Candidate]:
    """Lead out with one end to a spot with room, turn the chain rigidly in place by pi, lead into
    the goal with the other end (the reversal of Fig. env1, done where there is room)."""
    world = trails.world
    out: list[Candidate] = []
    spots, _ = turn_spots(world, float(trails.chain.lengths.sum()), [P_goal.mean(axis=0), P_start.mean(axis=0)], 2,
                          trails.relaxer.solid)
    for e in ends:  # the end that leaves the start best first
        for c in spots:
            if time.perf_counter() > deadline:
                return out
            for pool1, body1 in trails.legs_for(P_start, e, None, target=c):
                L = pool1[-1]
                for total in turn_angles(trails, L, e, P_goal):
                    rot = turn_in_place(world, L, total, c, trails.opts.turn_step_angle)
                    if rot is None:
                        continue
                    for pool2, body2 in trails.legs_for(rot[-1], trails.n - e, P_goal):
                        pool = np.concatenate([pool1, rot, pool2[1:]])
                        out.append(trails.candidate(pool, qs, qg, "turn", [body1, body2]))
                        if not out[-1].bad:
                            return out
                break
    return out


def turn_angles(trails: Trails, L: np.ndarray, e: int, P_goal: np.ndarray) -> list[float]:
    """Rotations to try for the turn of chain L (led so far by end ``e``): the one that lines the
    chain (e -> the other end, the new leader) up with the way its middle takes to the goal, so
    the new leader sets off without a cusp; then the full pi.  Where the way on bends back (the
    goal lies behind the spot) the first is much less than pi: a K-turn's reversing instead of a
    full turn in place."""
    e2 = trails.n - e
    mid = L.mean(axis=0)
    length, path = trails.path(mid, P_goal[e], trails.opts.radii[0])
    out = [float(np.pi)]
    if math.isfinite(length) and len(path) >= 2:
        c = arclength(path)
        ahead = point_at(path, c, np.array([min(c[-1], 0.5 * float(trails.chain.lengths.sum()))]))[0]
        w, v = unit(L[e2] - L[e]), unit(ahead - mid)
        theta = float(np.arctan2(w[0] * v[1] - w[1] * v[0], w @ v))
        if abs(theta) < np.pi - 0.3:
            out.insert(0, theta)
    return out


@dataclass(frozen=True)
class TrailLegs:
    """The trail pipeline (:func:`wsplan.pipelines.trails.trail_solution`) in each of ``corridors``
    topological corridors in turn, FindNextState's states among the candidates of the first; a path
    found is weighed against the key points' own ways when ``weigh_above`` > 0."""

    trails: Trails
    realizer: Realizer
    corridors: int
    pool_share: float
    weigh_above: float = 0.0
    name: str = "trails"

    def propose(self, job: Job, until: float, before: str) -> Proposal:
        trails = self.trails
        res = None
        for k in range(self.corridors):  # a corridor too tight for the chain: try the next one
            view = trails.in_corridor(k)
            res = trail_solution(view, job.scenario, job.P_start, job.P_goal, self.realizer, job.stats,
                                 job.timers, until, self.pool_share, job.ctx if k == 0 else None) or res
            if (res is not None and res.ok) or time.perf_counter() > until:
                break
        trails.book_search_time(job.timers)
        job.stats.topological_paths_tried += len(trails.corridors)
        if res is None:
            return Proposal(None, before)
        record_trail(res, job.stats, job.trace)
        if not res.ok:
            return Proposal(None, f"{res.how}: {res.reason}")
        return Proposal(res, "", self._sweep_ratio(view, job, res, until))

    def _sweep_ratio(self, view: Trails, job: Job, res: Realized, until: float) -> float | None:
        """The path's sweep over the key points' own ways in the corridor that found it (None: not
        weighed, or the budget ran out weighing it; the path stands)."""
        if not self.weigh_above or time.perf_counter() >= until:
            return None
        try:
            est = view.own_ways(job.P_start, job.P_goal)
        except BudgetExhausted:
            return None
        ratio = float(view.sweep(res.waypoints) / est) if est > 0 else math.inf
        job.stats.trail_sweep_ratio = ratio
        return ratio


@dataclass(frozen=True)
class StraightThroughPassages:
    """The trail pipeline once more, straight through narrow passages
    (:func:`wsplan.pipelines.trails.through_passages`)."""

    trails: Trails
    realizer: Realizer
    pool_share: float
    name: str = "passages"

    def propose(self, job: Job, until: float, before: str) -> Proposal:
        res = through_passages(self.trails, job.scenario, job.P_start, job.P_goal, self.realizer, job.stats,
                               job.timers, until, self.pool_share)
        if res is not None and res.ok:
            record_trail(res, job.stats, job.trace)
            return Proposal(res, "")
        return Proposal(None, f"{before}; then {res.how}: {res.reason}" if res is not None else before)
