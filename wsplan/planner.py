"""The wsplan planner: the paper's whole pipeline behind the shared ``plan()`` interface.

Pipeline (paper Sections 3-5), with the time of each stage in ``stats["stage_s"]``:

1. decomposition -- free-region graph of the workspace (``wsplan.decomposition`` /
   ``wsplan.regions``; with ``paths="roadmap"`` the shared conservative disc visibility roadmap
   of ``scenarios`` stands in and offers a single topological path);
2. topological search -- region sequences cheapest first (``wsplan.topology``), and the disc
   shortest path of the leading key point inside the first (``wsplan.disc_paths``);
3. intermediate states -- for a mobile base, FindNextState's placement along the leader's trail
   (``wsplan.trail``): the leader's disc path with clearance 2r, 1.6r, ... (first valid wins),
   bent by the trail relaxation until the followers' chords clear the corners, led by either
   chain end; with the start and goal chains as the trail's ends (exact ends) or, where the
   trail would have a cusp there, without them.  When both ends would have a cusp in a narrow
   place (dead-end corridors, Fig. env1) the chain leads out with one end to a spot with room,
   turns in place (``wsplan.reversal``) and leads in with the other; the turn first tries the
   angle that lines the chain up with its middle's way on to the goal (less than pi where that
   way bends back), then the full pi.  When no trail pool is valid throughout, FindNextState's
   own states (Algorithm 1's drag, led by either end through its first ranked corridor) join
   the candidates as pools of the same kind.  Every candidate's pool of states is checked in one
   batch at the judge's resolution; the cheapest candidate of each kind (by estimated sweep) is
   realized and the shortest result kept;
4. coordination -- the optimizer between the states kept (``wsplan.coordination``): the pool is
   realized sparsely (one coordinated stretch per run of valid motions, split at the middle
   state where it collides), gaps between runs are bridged with the paper's subdivision; then
   states are pruned and the whole path goes through the final shortening pass
   (``Realizer.shortcut``: spans of waypoints replaced by one coordinated stretch where that is
   valid and shorter -- the paper's length objective over longer spans);
5. checking -- configurations checked at the judge's resolution, subdivision and self-crossing
   repair (``wsplan.subdivision``, ``wsplan.self_collision``).

Fixed bases, and mobile ones the trails do not solve, go through the FindNextState drag
(``wsplan.find_next_state``) with the next primary candidate, then the next topological path
(``max_topological_paths``, ``max_primaries``); its paths are pruned and shortened the same way.
A trail path that sweeps much more than its key points' own short ways (``second_opinion_above``:
followers forced onto the leader's way when the chain must move sideways; plus a half turn when
the chain must turn round on its way) gets a second opinion from the first direct FindNextState
attempt, time-capped; the shorter path wins.  The result always goes through
``scenarios.finalize``: the judge decides, a rejected path is ``invalid_path``.

Departures from the paper, and why (measured with ``bench/wsplan_targets.py``):

* The primary key point is the chain end that leads along the path, not the point "with most
  neighbors": dragging a chain by its middle folds both halves in a narrow passage.
* Intermediate states follow the leader's trail (Algorithm 1's placement with the previous
  positions on the trail) instead of the drag towards the previous positions alone: the drag cuts
  corners in corridors, and repairing that took 30-290 subdivisions and failed in most of them.
* Topological paths are not always taken cheapest first: FindNextState's pool among the trail
  candidates takes the first corridor along which the dragged chain does not meet its goal (or
  leave its start) round the wrong side of an obstacle (``_Context.ranked_corridors``), and a
  trail pool whose bridge would have to sweep an obstacle is not realized
  (``wsplan.trail.loop_encloses``): cheap polygon tests in place of failed subdivisions
  (paper_rp_6r: 1.1-1.3 s -> 0.3-0.45 s).  The test is a heuristic -- on paper_rp_4r_1 it flags a
  corridor FindNextState does solve -- so the FindNextState attempts themselves (second opinion
  and fallback) keep the cheapest-first order.
* The reversal of Fig. env1 is an in-place turn at a roomy spot on the way, not at the goal itself
  (the goal of a dead-end corridor has no room to turn).
* The length objective also runs over long spans of the finished path (the shortening pass), not
  only between consecutive states; it is what brings the quality within ~10 % of the lower bound.

wsplan is deterministic; ``seed`` is accepted for the interface and recorded (no randomness is
used anywhere in the pipeline, so every seed gives the same path).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Iterator

import numpy as np

from scenarios import OptionError, PlanResult, Scenario, World, disc_roadmap, finalize

# the decomposition modules are imported with the planner, as the baselines import ompl: not on
# the first plan() call, inside the timed region (measured: 16 ms, cached bytecode)
from . import decomposition, disc_paths, regions, topology  # noqa: F401
from .budget import BUDGET_EXHAUSTED, NO_DEADLINE, BudgetExhausted, Deadline, exhausted
from .coordination import CoordinationOptions
from .find_next_state import FNSOptions, KeypointSpace, intermediate_states
from .keypoints import KeypointTree, primary_candidates
from .reversal import ReversalOptions, reversal_states, rotation_states, turn_spot
from .subdivision import Realizer, SubdivisionOptions, motion_gaps
from .trail import TrailOptions, TrailRelaxer, leg_states, loop_encloses, motions_ok

STAGES = ("decomposition", "topological_search", "intermediate_states", "coordination", "checking")


@dataclass
class PlannerOptions:
    """Options of :func:`plan` (all keyword options of ``plan`` land here).

    primary: which key point leads the FindNextState fallback (``leading`` | ``middle`` | ``base``
        | ``tip``; see :mod:`wsplan.keypoints`).
    use_trails: solve mobile bases with the trail pipeline first (:mod:`wsplan.trail`).
    paths: where disc paths come from: ``auto`` (the decomposition modules when present, else the
        roadmap), ``decomposition``, ``roadmap``.
    max_topological_paths: region sequences tried before giving up.
    max_primaries: primary key points tried per region sequence.
    second_opinion_above: when a trail path sweeps more than this times the summed straight
        key-point moves (followers forced onto the leader's way, e.g. a chain that must move
        sideways) times the ends' detour, plus a half turn when the chain must turn round
        (:meth:`_Trails.must_turn`), the first direct FindNextState attempt runs too, for at most
        as long as the trails took, and the shorter path wins; 0 = never.  (Measured:
        paper_rp_4r_1 1.39 -> 1.06; without the half turn quick_rp_narrow_4r spent 0.25 s on
        second opinions that all failed.)
    record_trace: keep disc paths, intermediate states and key-point paths in
        ``stats["trace"]`` (for :mod:`wsplan.figures`; off by default, it is bulky).
    trail, fns, coordination, subdivision, reversal: the stage options (dataclasses; dicts accepted).
    """

    primary: str = "leading"
    paths: str = "auto"
    use_trails: bool = True
    max_topological_paths: int = 4
    max_primaries: int = 3
    second_opinion_above: float = 1.35
    record_trace: bool = False
    trail: TrailOptions = field(default_factory=TrailOptions)
    fns: FNSOptions = field(default_factory=FNSOptions)
    coordination: CoordinationOptions = field(default_factory=CoordinationOptions)
    subdivision: SubdivisionOptions = field(default_factory=SubdivisionOptions)
    reversal: ReversalOptions = field(default_factory=ReversalOptions)

    @classmethod
    def from_kwargs(cls, **kw: Any) -> "PlannerOptions":
        known = {f.name: f for f in fields(cls)}
        sub_types = {"trail": TrailOptions, "fns": FNSOptions, "coordination": CoordinationOptions, "subdivision": SubdivisionOptions,
                     "reversal": ReversalOptions}
        args = {}
        for k, v in kw.items():
            if k not in known:
                raise OptionError(f"unknown wsplan option {k!r}; known: {', '.join(known)}")
            if k in sub_types and isinstance(v, dict):
                v = sub_types[k](**v)
            args[k] = v
        return cls(**args)


# ----------------------------------------------------------------------------- path source adapter


class PathSource:
    """Disc shortest paths and topological corridors for the planner.

    Codes against the decomposition API of issue 4 (``decompose``, ``build_region_graph``,
    ``topological_paths``, ``DiscPathFinder``); falls back to ``scenarios.disc_roadmap(...,
    conservative=True)`` (clearance >= r) with one corridor (``None``) when those modules are
    missing or ``mode="roadmap"``.
    """

    def __init__(self, scenario: Scenario, mode: str = "auto", deadline: Deadline = NO_DEADLINE):
        if mode not in ("auto", "decomposition", "roadmap"):
            raise ValueError(f"unknown paths mode {mode!r}; known: auto, decomposition, roadmap")
        self.scenario = scenario
        self.width = scenario.robot.width
        self.deadline = deadline
        self.mode = "roadmap"
        self._finders: dict[float, Any] = {}
        if mode != "roadmap":
            try:
                from .decomposition import decompose
                from .disc_paths import DiscPathFinder, DiscPathOptions
                from .regions import build_region_graph
                from .topology import topological_paths
            except ModuleNotFoundError as exc:
                if mode == "decomposition" or not (exc.name or "").startswith("wsplan."):
                    raise
            else:
                # paths without a corridor (the ends' unrestricted paths, the subdivision's via
                # points) by the lazy search over every region: the same lengths without the
                # global roadmap's O(V^2) build, which a fresh process paid on its first such
                # query (measured, one fresh process per run: paper_rp_4r_1 0.31 -> 0.21 s,
                # paper_rp_6r 0.42-0.57 -> 0.29-0.42 s, no scenario slower beyond noise)
                self._disc_options = DiscPathOptions(global_search="lazy")

                def build():
                    graph = build_region_graph(decompose(scenario, deadline), deadline)
                    return graph, DiscPathFinder(scenario, graph=graph, options=self._disc_options, deadline=deadline)

                self.graph, self.finder = deadline.bounded("decomposition", build)
                self._topological_paths = topological_paths
                self.mode = "decomposition"
        if self.mode == "roadmap":
            self.roadmap = deadline.bounded("decomposition", lambda: disc_roadmap(scenario, conservative=True))

    @property
    def solid(self):
        """The obstacles as one (Multi)Polygon, None without any."""
        import shapely

        if self.mode == "decomposition":
            solids = [g for g in self.graph.decomposition.solids if not g.is_empty]
            return self.graph.decomposition.solid if solids else None
        polygons = [shapely.Polygon(p) for p in self.scenario.obstacles]
        return shapely.union_all(polygons) if polygons else None

    def corridors(self, a: np.ndarray, b: np.ndarray) -> Iterator[list[int] | None]:
        if self.mode == "roadmap":
            yield None
            return
        any_path = False
        for corridor in self._topological_paths(self.graph, a, b, self.width, self.deadline):
            any_path = True
            yield corridor
        if not any_path:  # the region graph found no sequence: still try the unrestricted disc path
            yield None

    def path(self, a: np.ndarray, b: np.ndarray, corridor: list[int] | None = None,
             radius: float | None = None) -> tuple[float, np.ndarray]:
        """Shortest disc path (clearance ``radius``, default the robot's r) a -> b in ``corridor``."""
        r = self.width / 2 if radius is None else float(radius)
        if self.mode == "roadmap":
            rm = self.roadmap if radius is None else self.deadline.bounded(
                "topological_search", lambda: disc_roadmap(self.scenario, r, conservative=True))
            return rm.shortest_path(a, b)
        if radius is None:
            return self.finder.path(a, b, corridor)
        if r not in self._finders:
            from .disc_paths import DiscPathFinder

            self._finders[r] = self.deadline.bounded("topological_search", lambda: DiscPathFinder(
                self.scenario, r=r, graph=self.graph, options=self._disc_options, deadline=self.deadline))
        return self._finders[r].path(a, b, corridor)

    def free_path(self, a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray]:
        """A disc path ignoring corridors (subdivision's via points)."""
        return self.path(a, b, None)


# ----------------------------------------------------------------------------- plan


class _Timers(dict):
    def add(self, stage: str, t0: float) -> None:
        self[stage] = self.get(stage, 0.0) + time.perf_counter() - t0


def plan(scenario: Scenario, budget_s: float = 10.0, seed: int = 0, **options: Any) -> PlanResult:
    """Plan a path for ``scenario`` with the paper's workspace pipeline (see the module docstring)."""
    t_start, c_start = time.perf_counter(), time.process_time()
    opts = PlannerOptions.from_kwargs(**options)
    deadline = t_start + float(budget_s)
    budget = Deadline(deadline)
    timers = _Timers()
    stats: dict[str, Any] = {"seed": int(seed), "options": _jsonable(asdict(opts)), "topological_paths_tried": 0,
                             "primaries_tried": [], "intermediate_states": 0, "optimizer_iterations": [],
                             "subdivisions": 0, "self_collision_fixes": 0, "reversal": None}
    trace: dict[str, Any] = {"disc_paths": [], "intermediate_states": [], "keypoint_paths": None}
    world = space = None
    result, reason = None, ""
    try:
        # a big world takes long to load into the collision engine: bounded like the decomposition
        world = budget.bounded("decomposition", lambda: World(scenario))
        chain = world.chain
        robot = scenario.robot
        r = robot.radius
        P_start = chain.keypoints(scenario.start)[0]
        P_goal = chain.keypoints(scenario.goal)[0]
        tree0 = KeypointTree.chain(robot)
        fixed_base = robot.base == "fixed"
        pinned = {0: P_start[0].copy()} if fixed_base else None
        leader_step = opts.fns.leader_step if opts.fns.leader_step is not None else 0.5 * float(min(robot.links))

        t0 = time.perf_counter()
        source = PathSource(scenario, opts.paths, budget)
        timers.add("decomposition", t0)
        stats["path_source"] = source.mode
        space = KeypointSpace(world, opts.fns.margin_frac * r, source.solid)

        result = None
        reason = "no topological path"
        ctx = _Context(world, space, source, opts, tree0, pinned, leader_step, timers)
        if not fixed_base and opts.use_trails:
            trails = _Trails(scenario, world, source, opts.trail)
            realizer = Realizer(world, tree0.with_root(0), space, source.free_path, opts.coordination, opts.fns,
                                opts.subdivision, None, timers, deadline)
            res = None
            for k in range(opts.trail.corridors):  # a corridor too tight for the chain: try the next one
                trails.corridor = k
                pools = (lambda: _fns_pools(ctx, trails, P_start, P_goal, scenario)) if k == 0 else None
                res = _trail_solution(trails, scenario, P_start, P_goal, realizer, stats, timers, deadline, pools) or res
                if (res is not None and res.ok) or time.perf_counter() > deadline:
                    break
            timers["topological_search"] = timers.get("topological_search", 0.0) + trails.search_s
            timers["intermediate_states"] = timers.get("intermediate_states", 0.0) - trails.search_s
            stats["topological_paths_tried"] += len(trails.corridors)
            if res is not None:
                stats["pruned_states"] = res.pruned
                stats["intermediate_states"] = int(len(res.states))
                stats["optimizer_iterations"] += res.iterations
                stats["subdivisions"] += res.subdivisions
                stats["self_collision_fixes"] += res.self_collision_fixes
                if opts.record_trace:
                    trace["disc_paths"] = res.disc_paths
                    trace["intermediate_states"] = res.states.tolist()
                    trace["keypoint_paths"] = res.keypoint_paths.tolist()
                    trace["waypoints"] = res.waypoints.tolist()
                if res.ok:
                    result = res
                    stats["solved_by"] = res.how
                else:
                    reason = f"{res.how}: {res.reason}"
        attempts = []
        rival = None  # a trail path the FindNextState pipeline is asked to beat
        fns_deadline = deadline
        if result is not None and opts.second_opinion_above and time.perf_counter() < deadline:
            # the key points' straight moves times the detour of the ends' disc paths: about what a
            # chain that moves each key point on its own short way sweeps (a trail makes the
            # followers take the leader's way)
            est = float(np.linalg.norm(P_goal - P_start, axis=1).sum()) * trails.detour(P_start, P_goal)
            if trails.must_turn(P_start, P_goal):
                # and a chain that must turn round sweeps about a half turn more: pi times the key
                # points' distances from their centroid (the more folded of the start and goal chains)
                est += math.pi * min(float(np.linalg.norm(P - P.mean(axis=0), axis=1).sum()) for P in (P_start, P_goal))
            stats["trail_sweep_ratio"] = float(trails.sweep(result.waypoints) / est) if est > 0 else math.inf
            if stats["trail_sweep_ratio"] > opts.second_opinion_above:
                rival, result, rival_trace = result, None, dict(trace)
                # at most as long again as the trails took (at least 0.5 s): a second opinion, not a search
                now = time.perf_counter()
                fns_deadline = min(deadline, now + max(0.5, now - t_start))
        try:
            if result is None:  # the FindNextState pipeline: fixed bases, and what the trails did not solve
                t0 = time.perf_counter()
                ends = sorted({int(e) for e in tree0.ends()} | {tree0.most_neighbours()})
                # the ends' unrestricted disc paths decide which end leads; a fixed base has one candidate end
                plain = {} if fixed_base else {k: source.path(P_start[k], P_goal[k])[1] for k in ends}
                attempts = _attempts(tree0, P_start, P_goal, opts, plain, fixed_base)
                stats["attempts"] = [f"{kind}:{e}{':reversed' if rev else ''}" for kind, e, rev in attempts]
                if rival is not None:
                    attempts = [a for a in attempts if a[0] == "direct"][:1]  # a second opinion, not a search
                timers.add("topological_search", t0)
            for kind, primary, reverse in attempts:
                if result is not None:
                    break
                if time.perf_counter() > fns_deadline:
                    reason = exhausted("topological_search")
                    break
                Ps, Pg = (P_goal, P_start) if reverse else (P_start, P_goal)
                qs, qg = (scenario.goal, scenario.start) if reverse else (scenario.start, scenario.goal)
                t0 = time.perf_counter()
                corridors = source.corridors(Ps[primary], Pg[primary]) if kind == "direct" else iter([None])
                timers.add("topological_search", t0)
                for n_corr in range(opts.max_topological_paths):
                    if time.perf_counter() > fns_deadline:
                        reason = "time budget exhausted"
                        break
                    t0 = time.perf_counter()
                    corridor = next(corridors, StopIteration)
                    timers.add("topological_search", t0)
                    if corridor is StopIteration:
                        break
                    stats["topological_paths_tried"] += 1
                    stats["primaries_tried"].append(int(primary))
                    t0 = time.perf_counter()
                    states, why, disc = ctx.states(kind, primary, Ps, Pg, corridor)
                    timers.add("intermediate_states", t0)
                    if opts.record_trace:
                        trace["disc_paths"] = [np.asarray(d).tolist() for d in disc]
                    if states is None:
                        reason = f"{kind} {primary}: {why}"
                        continue
                    # states FindNextState could not make valid are dropped: the stretch between their valid
                    # neighbours is coordinated and, where needed, subdivided instead
                    valid = world.is_valid_batch(chain.from_keypoints(states))
                    valid[0] = valid[-1] = True
                    states = states[valid]
                    stats["dropped_states"] = stats.get("dropped_states", 0) + int((~valid).sum())
                    tree = tree0.with_root(primary)
                    realizer = Realizer(world, tree, space, source.free_path, opts.coordination, opts.fns, opts.subdivision,
                                        pinned, timers, fns_deadline)
                    res = realizer.run(states, qs, qg)
                    res = realizer.shortcut(realizer.prune(res, opts.trail.prune_rounds))
                    stats["intermediate_states"] = int(len(res.states))
                    stats["optimizer_iterations"] += res.iterations
                    stats["subdivisions"] += res.subdivisions
                    stats["self_collision_fixes"] += res.self_collision_fixes
                    stats["unconverged_coordinations"] = stats.get("unconverged_coordinations", 0) + res.unconverged
                    if reverse:
                        res.waypoints = res.waypoints[::-1].copy()
                        res.keypoint_paths = res.keypoint_paths[::-1].copy()
                        res.states = res.states[::-1].copy()
                    if opts.record_trace:  # the last attempt's internals, failed or not
                        trace["intermediate_states"] = res.states.tolist()
                        trace["keypoint_paths"] = res.keypoint_paths.tolist()
                        trace["waypoints"] = res.waypoints.tolist()
                    if res.ok:
                        result = res
                        stats["solved_by"] = f"{kind}:{primary}{':reversed' if reverse else ''}"
                        stats["reversal"] = ctx.last_turn
                        break
                    reason = f"{kind} {primary}{' reversed' if reverse else ''}, corridor {n_corr}: {res.reason}"
                if result is not None:
                    break
        except BudgetExhausted:
            if rival is None:
                raise
            # the budget ran out during the second opinion: the trail path stands
        if rival is not None:
            if result is None or trails.sweep(rival.waypoints) <= trails.sweep(result.waypoints):
                result, trace = rival, rival_trace
                stats["solved_by"] = rival.how
            stats["second_opinion"] = stats["solved_by"]

    except BudgetExhausted as exc:
        result, reason = None, str(exc)
        stats["budget_exhausted_in"] = exc.stage
    if result is None and BUDGET_EXHAUSTED in reason:  # a stage that stopped at the deadline without raising
        stats.setdefault("budget_exhausted_in", reason.split(BUDGET_EXHAUSTED, 1)[1].split()[0])
    # stage accounting: subdivision work is part of "checking"; conversion part of "coordination"
    stage_s = {s: timers.get(s, 0.0) for s in STAGES}
    stage_s["checking"] += timers.get("subdivision", 0.0)
    stage_s["coordination"] += timers.get("conversion", 0.0)
    stats["stage_s"] = stage_s
    stats["dominant_stage"] = max(stage_s, key=stage_s.get)
    stats["fns_collision_queries"] = space.queries if space is not None else 0
    its = stats["optimizer_iterations"]
    stats["optimizer_iterations_max"] = int(max(its)) if its else 0
    time_s = time.perf_counter() - t_start
    cpu_s = time.process_time() - c_start
    checks = (world.checks if world is not None else 0) + (space.queries if space is not None else 0)
    if result is None:
        if opts.record_trace:
            stats["trace"] = trace
        # running out of budget is "no_solution", as for OMPL's planners; "timeout" is the
        # runner's word for a run it had to kill
        return finalize(scenario, False, None, time_s, cpu_s, checks, stats, reason=reason)
    W = result.waypoints
    if opts.record_trace:
        stats["trace"] = trace
    stats["waypoints"] = int(len(W))
    return finalize(scenario, True, W, time_s, cpu_s, checks, stats)


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else np.zeros_like(v)


def _attempts(tree: KeypointTree, Ps: np.ndarray, Pg: np.ndarray, opts: PlannerOptions,
              plain: dict[int, np.ndarray], fixed_base: bool) -> list[tuple[str, int, bool]]:
    """(kind, primary, reversed) in the order they are tried.

    ``direct``: the primary leads from start to goal (reversal in place at the goal if needed).
    ``turn``: the end that leads out of the start drags the chain to a turning spot near the goal,
    the chain turns in place, and the other end leads into the goal.  ``reversed`` plans the
    problem backwards (goal to start) and reverses the path, so the turn happens near the start.
    """
    ends = [int(e) for e in tree.ends()]
    cands = primary_candidates(tree, Ps, Pg, opts.primary, plain, fixed_base)[: opts.max_primaries]
    out: list[tuple[str, int, bool]] = []
    if len(ends) == 2 and not fixed_base and opts.primary == "leading":
        def dep(e):
            o = ends[1] if e == ends[0] else ends[0]
            p = plain.get(e)
            return -2.0 if p is None or len(p) < 2 else float(_unit(Ps[e] - Ps[o]) @ _unit(p[1] - p[0]))

        def arr(e):
            o = ends[1] if e == ends[0] else ends[0]
            p = plain.get(e)
            return -2.0 if p is None or len(p) < 2 else float(_unit(Pg[e] - Pg[o]) @ _unit(p[-1] - p[-2]))

        best = cands[0]
        e_dep, e_arr = max(ends, key=dep), max(ends, key=arr)
        if e_dep == e_arr or (dep(best) > 0 and arr(best) > 0):
            out.append(("direct", best, False))
        else:
            out += [("turn", e_dep, False), ("turn", e_arr, True)]
    for e in cands:
        if ("direct", e, False) not in out:
            out.append(("direct", e, False))
    return out


class _Context:
    """What building the intermediate states of one attempt needs."""

    def __init__(self, world, space, source, opts, tree0, pinned, leader_step, timers):
        self.world, self.space, self.source, self.opts = world, space, source, opts
        self.tree0, self.pinned, self.leader_step, self.timers = tree0, pinned, leader_step, timers
        self.last_turn: dict[str, Any] | None = None
        self._leader_paths: dict[tuple, tuple[float, np.ndarray]] = {}

    def ranked_corridors(self, e: int, Ps: np.ndarray, Pg: np.ndarray) -> Iterator[list[int] | None]:
        """End ``e``'s corridors, cheapest first, but those whose leader path the chain cannot join
        and leave without sweeping an obstacle deferred (lazily: only corridors up to the first
        good one are looked at).  Dragged by its end, a mobile chain lies along the last chain
        length of the leader's path before it straightens into the goal chain (and leaves the
        start chain along the first): where the loop between the two encloses an obstacle -- the
        path comes round the wrong side of it -- the final stretch must cross it and subdivision
        cannot help (measured on paper_rp_6r: corridors 0-2 fail after 6 nested subdivisions
        each, 0.27 s; corridor 3, the first without such a loop, is solved in 0.04 s).  A fixed
        base is not dragged along the path: its corridors keep their order."""
        deferred = []
        for corridor in itertools.islice(self.source.corridors(Ps[e], Pg[e]), self.opts.max_topological_paths):
            length, path = self.leader_path(e, Ps, Pg, corridor)
            if (self.pinned is None and self.world.polygons and math.isfinite(length) and len(path) >= 2
                    and self._end_loops_blocked(e, path, Ps, Pg)):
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
        from .trail import arclength, point_at

        L = float(self.tree0.lengths.sum())
        c = arclength(path)
        order = np.arange(len(Ps)) if e == 0 else np.arange(len(Ps))[::-1]  # e first
        x_in = point_at(path, c, np.array([max(0.0, c[-1] - L)]))[0]
        x_out = point_at(path, c, np.array([min(c[-1], L)]))[0]
        loops = [np.vstack([x_in, path[c > c[-1] - L], Pg[order][1:]]),  # into the goal chain
                 np.vstack([x_out, path[c < L][::-1], Ps[order][1:]])]  # out of the start chain
        return any(loop_encloses(self.world.polygons, ring) for ring in loops)

    def _seq(self, root: int, P0: np.ndarray, path: np.ndarray) -> np.ndarray:
        return intermediate_states(self.tree0.with_root(root), P0, path, self.space, self.opts.fns,
                                   self.leader_step, self.pinned, self.source.deadline).states

    def states(self, kind: str, e: int, Ps: np.ndarray, Pg: np.ndarray, corridor):
        """(states (M, K, 2) ending at Pg, or None; why not; the disc paths used)."""
        if kind == "direct":
            length, leader = self.leader_path(e, Ps, Pg, corridor)
            if not math.isfinite(length):
                return None, "no disc path", []
            states = list(self._seq(e, Ps, leader))
            rev, info = reversal_states(self.world, states[-1], Pg, self.opts.reversal, self.pinned is not None)
            if rev is not None:
                states.extend(rev)
            self.last_turn = {"kind": "in_place_at_goal" if rev is not None else "none",
                              "angle": float(info["angle"]), "needed": bool(info["needed"])}
            states.append(Pg)
            return np.stack(states), "", [leader]
        # turn: lead out with e, turn in place at a spot near the goal, lead in with the other end
        ends = [int(x) for x in self.tree0.ends()]
        e2 = ends[1] if e == ends[0] else ends[0]
        half = 0.5 * float(self.tree0.lengths.sum())
        radius = half + 2 * self.world.r
        spots = turn_spot(self.world, Pg.mean(axis=0), radius, max(self.world.r * 2, radius / 8), self.space.obstacles)
        for c in spots[:4]:
            l1, p1 = self.source.path(Ps[e], c)
            if not math.isfinite(l1) or len(p1) < 2:
                continue
            T = c + half * _unit(p1[-1] - p1[-2])  # go past c so the trailing chain straddles it
            l2, p2 = self.source.path(Ps[e], T)
            if not math.isfinite(l2):
                continue
            s1 = self._seq(e, Ps, p2)
            L = s1[-1]
            rot = rotation_states(self.world, L, np.pi, [L.mean(axis=0), c], self.opts.reversal)
            if rot is None:
                continue
            l3, p3 = self.source.path(rot[-1][e2], Pg[e2])
            if not math.isfinite(l3):
                continue
            s2 = self._seq(e2, rot[-1], p3)
            self.last_turn = {"kind": "turn", "spot": [float(v) for v in c]}
            return np.concatenate([s1, rot, s2[1:], Pg[None]]), "", [p2, p3]
        return None, f"no turning spot with clearance {radius:.2f} reachable near the goal", []


def _jsonable(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _jsonable(v) for k, v in d.items()}
    if isinstance(d, float) and not math.isfinite(d):
        return str(d)
    return d


@dataclass
class _Candidate:
    """A pool of trail states, ready to be realized."""

    bad: int  # invalid motions (bridged when realized)
    pool: np.ndarray  # (M, K, 2) states, first = start, last = goal
    Q: np.ndarray  # (M, dof) their configurations
    motion_ok: np.ndarray  # (M - 1,) validity of each linear motion
    how: str  # kind: trail:<leader>[:cut] | turn
    bodies: list  # the leaders' relaxed disc paths (for the figures)
    cost: float  # estimated sweep (the paper's objective)
    blocked: bool = False  # a gap whose bridge must sweep an obstacle (not realized)


class _Trails:
    """Trail-following legs (:mod:`wsplan.trail`) for a mobile-base chain: pools of states whose
    motions are checked in one batch, tried leader by leader and clearance by clearance."""

    def __init__(self, scenario: Scenario, world: World, source: PathSource, opts: TrailOptions):

        self.world, self.source, self.opts = world, source, opts
        self.chain = world.chain
        self.r = world.r
        self.n = self.chain.n
        self.step = opts.step_frac * scenario.robot.width
        obst = source.solid  # the union the decomposition made (thousands of overlapping polygons: seconds)
        self.relaxer = TrailRelaxer(obst, scenario.bounds, opts.clear_frac * self.r, self.step, opts.relax_rounds)
        self.legs = 0
        self._paths: dict[tuple, tuple[float, np.ndarray]] = {}
        self.corridors: set = set()  # topological paths used
        self.corridor = 0  # which topological path of each query the legs take (0 = the cheapest)
        self.search_s = 0.0  # time of corridor and disc path queries (the topological search stage)

    def path(self, a: np.ndarray, b: np.ndarray, k: float) -> tuple[float, np.ndarray]:
        """The disc path a -> b with clearance k r in topological corridor number :attr:`corridor`
        of the query (cached); infinitely long when the query has no such corridor."""
        key = (tuple(np.round(a, 12)), tuple(np.round(b, 12)), float(k), self.corridor)
        if key not in self._paths:
            t0 = time.perf_counter()
            found, corridor = self._corridor(a, b)
            if found:
                self.corridors.add(tuple(corridor) if corridor is not None else None)
                self._paths[key] = self.source.path(a, b, corridor, radius=k * self.r)
            else:
                self._paths[key] = (math.inf, np.zeros((0, 2)))
            self.search_s += time.perf_counter() - t0
        return self._paths[key]

    def detour(self, P_start: np.ndarray, P_goal: np.ndarray) -> float:
        """The smaller ratio, over both chain ends e, of the first leg's disc path (end e to the
        goal of the other end, as :func:`_trail_solution` asks for it: cached) to its straight
        distance; 1 when there is none."""
        ratios = []
        for e in (0, self.n):
            for k in self.opts.radii:
                length, p = self.path(P_start[e], P_goal[self.n - e], k)
                if math.isfinite(length) and len(p) >= 2:
                    ratios.append(length / max(float(np.linalg.norm(p[-1] - p[0])), 1e-12))
                    break
        return min(ratios, default=1.0)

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
        cos = np.array([_unit(P_start[e] - P_start[nb]) @ _unit(p[1] - p[0]), _unit(p[-1] - p[-2]) @ _unit(goal_dir)])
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

    def _corridor(self, a: np.ndarray, b: np.ndarray) -> tuple[bool, list[int] | None]:
        """(whether it exists, corridor number :attr:`corridor` of the query a -> b)."""
        for i, corridor in enumerate(self.source.corridors(a, b)):
            if i == self.corridor:
                return True, corridor
        return False, None

    def legs_for(self, P_from: np.ndarray, e: int, P_to: np.ndarray | None, target: np.ndarray | None = None,
                 from_chain: bool = True, into_chain: bool = True):
        """Pools of one leg led by end ``e`` from P_from to P_to (or its leader to ``target``),
        one per clearance of :attr:`TrailOptions.radii`, each ``(M, K, 2)`` and starting with
        P_from, ending with P_to when given (see :func:`wsplan.trail.leg_states` for the modes).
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
            self.legs += 1
            head = P_from[order[::-1]] if from_chain else path[:1]
            tail_pts = P_to[order[::-1]] if into_chain else np.zeros((0, 2))
            body = self.relaxer.relax(head, path, tail_pts, self.chain.lengths)
            pool = leg_states(P_from, e, body, P_to, self.step, from_chain, into_chain)
            if not from_chain:
                pool = np.concatenate([P_from[None], pool])
            if P_to is not None and not into_chain:
                pool = np.concatenate([pool, P_to[None]])
            yield pool, body

    def sweep(self, W: np.ndarray) -> float:
        """The paper's objective: summed key-point path length along the dense path."""
        P = self.chain.keypoints(self.chain.densify(W))
        return float(np.linalg.norm(np.diff(P, axis=0), axis=2).sum())

    def candidate(self, pool: np.ndarray, q_first: np.ndarray, q_last: np.ndarray, how: str,
                  bodies: list) -> _Candidate:
        """The pool checked, with its estimated sweep: that of its linear motions, the invalid
        ones (to be bridged) counted pi/2 times their key points' straight moves (a swing)."""
        self.source.deadline.check("intermediate_states")
        Q, mo, sweep = self.configs(pool, q_first, q_last)
        chord = np.linalg.norm(np.diff(pool, axis=0), axis=2).sum(axis=1)
        cost = float(sweep[mo].sum() + 0.5 * np.pi * chord[~mo].sum())
        # a gap's bridge moves the chain from one side of the loop its end chains make to the other
        blocked = any(loop_encloses(self.world.polygons, np.vstack([pool[a], pool[b][::-1]]))
                      for a, b in motion_gaps(mo))
        return _Candidate(int((~mo).sum()), pool, Q, mo, how, bodies, cost, blocked)

    def configs(self, pool: np.ndarray, q_first: np.ndarray | None = None,
                q_last: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Configurations of a pool (ends replaced by the exact ones when given), the validity of
        each motion between consecutive ones and its key-point sweep."""
        Q = self.chain.unwrap_path(self.chain.from_keypoints(pool))
        if q_first is not None:
            Q[0] = q_first
        if q_last is not None:
            Q[-1] = q_last
        return (Q, *motions_ok(self.world, Q))


def _trail_solution(trails: _Trails, scenario: Scenario, P_start: np.ndarray, P_goal: np.ndarray,
                    realizer: Realizer, stats: dict[str, Any], timers: "_Timers", deadline: float,
                    fns_pools=None):
    """The trail pipeline (module docstring, stage 3): legs led by either end, through the start
    and goal chains or leaving out their cusps, and the turn in place (Fig. env1) first when both
    ends have a cusp in a narrow place, else when nothing else could be realized."""
    n = trails.n
    qs, qg = scenario.start, scenario.goal

    t0 = time.perf_counter()
    score = {e: trails.lead(P_start, P_goal, e) for e in (0, n)}
    turn_first = all(score[e][1] for e in score)
    out_ends = sorted(score, key=lambda e: -score[e][0][0])  # best departure first
    cands: list[_Candidate] = []
    if turn_first:
        cands += _turn_pool(trails, P_start, P_goal, qs, qg, out_ends, deadline)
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
    if fns_pools is not None and not any(c.bad == 0 for c in cands):
        cands += fns_pools()  # no trail pool is valid throughout: FindNextState's states compete
    timers.add("intermediate_states", t0)
    res = _realize_best(cands, realizer, stats, trails, deadline)
    if (res is None or not res.ok) and not turn_first and time.perf_counter() < deadline:
        t0 = time.perf_counter()
        turned = _turn_pool(trails, P_start, P_goal, qs, qg, out_ends, deadline)
        timers.add("intermediate_states", t0)
        res = _realize_best(turned, realizer, stats, trails, deadline) or res
    return res


def _fns_pools(ctx: "_Context", trails: _Trails, P_start: np.ndarray, P_goal: np.ndarray,
               scenario: Scenario) -> list[_Candidate]:
    """FindNextState's states led by either chain end through its first ranked corridor, as pools
    of the same kind as the trails' (their linear motions checked, their sweep estimated)."""
    out = []
    for e in (0, trails.n):
        corridor = next(ctx.ranked_corridors(e, P_start, P_goal), StopIteration)
        if corridor is StopIteration:
            continue
        states, _, disc = ctx.states("direct", e, P_start, P_goal, corridor)
        if states is not None:
            out.append(trails.candidate(states, scenario.start, scenario.goal, f"fns:{e}", disc))
    return out


def _realize_best(cands: list[_Candidate], realizer: Realizer, stats: dict[str, Any], trails: _Trails, deadline: float):
    """Realize the cheapest candidate (by estimate) of each kind -- led by either end, with or
    without the chains' cusps, turned -- cheapest first, and keep the shortest valid result; stop
    once a result is shorter than the next candidate's pool as it stands.  (Realizing shortens a
    pool a lot, so that stop is greedy: realizing every kind was measured, paper_door_4r 1.24 ->
    1.20, at 1.5-2x the time.)"""
    kinds: dict[str, _Candidate] = {}
    for c in cands:
        if c.blocked:  # measured on paper_rp_6r: such a bridge fails after 6 nested subdivisions (0.16 s)
            continue
        if c.how not in kinds or c.cost < kinds[c.how].cost:
            kinds[c.how] = c
    res, best_len, kept = None, math.inf, None
    for cand in sorted(kinds.values(), key=lambda c: c.cost)[: trails.opts.realize]:
        if best_len <= cand.cost:  # already shorter than this pool as it stands
            break
        r = _realize(cand, realizer, stats, trails)
        length = trails.sweep(r.waypoints) if r.ok else math.inf
        if res is None or length < best_len:
            res, best_len, kept = r, length, dict(stats["trail"])
        if time.perf_counter() > deadline:
            break
    if kept is not None:
        stats["trail"] = kept
    return res


def _realize(c: _Candidate, realizer: Realizer, stats: dict[str, Any], trails: _Trails):
    stats["trail"] = {"solved_by": c.how, "pool_states": int(len(c.pool)), "pool_bad_motions": c.bad,
                      "legs": trails.legs, "corridor": trails.corridor}
    res = realizer.run_pool(c.pool, c.Q, c.motion_ok)
    if trails.opts.prune_rounds:
        res = realizer.prune(res, trails.opts.prune_rounds)
    res = realizer.shortcut(res)
    res.how = c.how
    res.disc_paths = [np.asarray(b).tolist() for b in c.bodies]
    return res


def _turn_pool(trails: _Trails, P_start, P_goal, qs, qg, ends, deadline) -> list[_Candidate]:
    """Lead out with one end to a spot with room, turn the chain rigidly in place by pi, lead into
    the goal with the other end (the reversal of Fig. env1, done where there is room)."""
    world = trails.world
    half = 0.5 * float(trails.chain.lengths.sum())
    radius = half + 2 * world.r
    out: list[_Candidate] = []
    spots = [c for near in (P_goal.mean(axis=0), P_start.mean(axis=0))
             for c in turn_spot(world, near, radius, max(2 * world.r, radius / 8), trails.relaxer.solid)[:2]]
    for e in ends:  # the end that leaves the start best first
        for c in spots:
            if time.perf_counter() > deadline:
                return out
            for pool1, body1 in trails.legs_for(P_start, e, None, target=c):
                L = pool1[-1]
                for total in _turn_angles(trails, L, e, P_goal):
                    rot = rotation_states(world, L, total, [L.mean(axis=0), c], ReversalOptions(step_angle=0.1))
                    if rot is None:
                        continue
                    for pool2, body2 in trails.legs_for(rot[-1], trails.n - e, P_goal):
                        pool = np.concatenate([pool1, rot, pool2[1:]])
                        out.append(trails.candidate(pool, qs, qg, "turn", [body1, body2]))
                        if not out[-1].bad:
                            return out
                break
    return out


def _turn_angles(trails: _Trails, L: np.ndarray, e: int, P_goal: np.ndarray) -> list[float]:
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
        from .trail import arclength, point_at

        c = arclength(path)
        ahead = point_at(path, c, np.array([min(c[-1], 0.5 * float(trails.chain.lengths.sum()))]))[0]
        w, v = _unit(L[e2] - L[e]), _unit(ahead - mid)
        theta = float(np.arctan2(w[0] * v[1] - w[1] * v[0], w @ v))
        if abs(theta) < np.pi - 0.3:
            out.insert(0, theta)
    return out


def _validate_options(**options: Any) -> None:
    """``scenarios.check_options``: reject a bad option before any planning (bad input, exit 2)."""
    try:
        PlannerOptions.from_kwargs(**options)
    except TypeError as exc:  # a wrong field inside a stage's options dict
        raise OptionError(str(exc)) from None


plan.validate_options = _validate_options


# ----------------------------------------------------------------------------- plot hooks of `wsplan plan --plot`

PLOT_OPTIONS = {"record_trace": True}  # what plot_extras needs from plan()


def plot_extras(ax, scenario: Scenario, result: PlanResult) -> None:
    """wsplan's own layers on the `wsplan plan --plot` figure: disc paths and intermediate states."""
    from scenarios import PlanarChain

    from .figures import draw_disc_paths, draw_intermediate_states

    trace = result.stats.get("trace") or {}
    draw_disc_paths(ax, trace)
    draw_intermediate_states(ax, PlanarChain(scenario.robot), trace)
    ax.legend(fontsize=6, loc="best", framealpha=0.6)
