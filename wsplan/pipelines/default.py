"""The wsplan planner: the paper's whole pipeline behind the shared ``plan()`` interface.

Pipeline (paper Sections 3-5), with the time of each stage in ``stats["stage_s"]``:

1. decomposition -- free-region graph of the workspace (``wsplan.workspace.decomposition`` /
   ``wsplan.workspace.regions``; with ``paths="roadmap"`` the shared conservative disc visibility roadmap
   of ``scenarios`` stands in and offers a single topological path);
2. topological search -- region sequences cheapest first (``wsplan.workspace.topology``), and the disc
   shortest path of the leading key point inside the first (``wsplan.workspace.disc_paths``);
3. intermediate states -- for a mobile base, FindNextState's placement along the leader's trail
   (``wsplan.states.trail``, the pipeline in ``wsplan.pipelines.trails``): the leader's disc path with
   clearance 2r, 1.6r, ... (first valid wins),
   bent by the trail relaxation until the followers' chords clear the corners, led by either
   chain end; with the start and goal chains as the trail's ends (exact ends) or, where the
   trail would have a cusp there, without them.  When both ends would have a cusp in a narrow
   place (dead-end corridors, Fig. env1) the chain leads out with one end to a spot with room,
   turns in place (``wsplan.states.reversal``) and leads in with the other; the turn first tries the
   angle that lines the chain up with its middle's way on to the goal (less than pi where that
   way bends back), then the full pi.  FindNextState's own states (Algorithm 1's drag, led by
   either end through its first ranked corridor) join the candidates as pools of the same kind
   (``trail.fns_always``, unless the turn in place tried first is valid; off: only when no trail
   pool is valid throughout).  Every candidate's
   pool of states is checked in one batch by the judge's rule; the cheapest candidate of each
   kind (by estimated sweep) is realized and the shortest result kept;
4. coordination -- the optimizer between the states kept (``wsplan.realize.coordination``): the pool is
   realized sparsely (one coordinated stretch per run of valid motions, split at the middle
   state where it collides), gaps between runs are bridged with the paper's subdivision; then
   states are pruned and the whole path goes through the final shortening pass
   (``Realizer.shortcut``: spans of waypoints replaced by one coordinated stretch where that is
   valid and shorter -- the paper's length objective over longer spans);
5. checking -- motions checked by the judge's rule (``wsplan.core.motion_check``: samples, then
   certificates), subdivision and self-crossing repair (``wsplan.realize.subdivision``,
   ``wsplan.states.self_collision``);
6. joint_search -- not the paper's: the last resort, a joint-space RRT-Connect after half the budget
   (``joint_search``, :func:`wsplan.realize.local_bridge.search`; see the departures below);
7. joint_shortcut -- not the paper's: random joint-space shortcuts over the finished path
   (``wsplan.realize.joint_shortcut``, what the baselines' ``PathSimplifier`` does to theirs).

Fixed bases, and mobile ones the trails do not solve, go through the FindNextState drag
(``wsplan.states.find_next_state``, the attempts in ``wsplan.pipelines.attempts``): every attempt (lead,
turn, either way round; ``max_primaries``) in its cheapest topological path before any in its
next (``corridors_first``, ``max_topological_paths``), so that no attempt spends the budget in
corridors it cannot use before another is tried; its paths are pruned and shortened the same way.
Where those attempts find no path either, the trail pipeline runs once more with every leg straight
through the narrow passages its leader's path takes (``trail.axis_width``, :mod:`wsplan.workspace.passages`;
``stats["solved_by"]`` ends in ``:axes``), before the last resort.
A trail path that sweeps much more than its key points' own short ways (``second_opinion_above``:
followers forced onto the leader's way when the chain must move sideways; plus a half turn when
the chain must turn round on its way) gets a second opinion from the first direct FindNextState
attempt, time-capped; the shorter path wins.  The result always goes through
``scenarios.finalize``: the judge decides, a rejected path is ``invalid_path``.

The budget is a hard limit (``wsplan.core.budget``): every stage checks the deadline, the
decomposition (and the collision world of a big scene) runs under ``Deadline.bounded``, which
returns at the deadline even inside a long GEOS call, and a plan that runs out of time is
``no_solution`` with ``reason`` "time budget exhausted in stage <stage>" and the stage in
``stats["budget_exhausted_in"]``.  ``plan()`` itself orchestrates: disc paths and corridors come
from ``wsplan.workspace.path_source``, and it fills one :class:`PlanStats`.

Departures from the paper, and why (the measurements behind them: ``docs/tuning.md``):

* The primary key point is the chain end that leads along the path, not the point "with most
  neighbors": dragging a chain by its middle folds both halves in a narrow passage.
* Intermediate states follow the leader's trail (Algorithm 1's placement with the previous
  positions on the trail) instead of the drag towards the previous positions alone: the drag cuts
  corners in corridors, and repairing that took many subdivisions and failed in most of them.
* Topological paths are not always taken cheapest first: FindNextState's pool among the trail
  candidates takes the first corridor along which the dragged chain does not meet its goal (or
  leave its start) round the wrong side of an obstacle
  (:meth:`wsplan.pipelines.attempts.AttemptContext.ranked_corridors`), and a trail pool whose bridge would have to
  sweep an obstacle is not realized (``wsplan.states.trail.loop_encloses``): cheap polygon tests in place of failed
  subdivisions.  The test is a heuristic -- on paper_rp_4r_1 it flags a
  corridor FindNextState does solve -- so the FindNextState attempts themselves (second opinion
  and fallback) keep the cheapest-first order.
* A fixed base's FindNextState attempts take first the corridors along which the chain can sweep
  from its start to its goal without crossing an obstacle: where the loop of the start chain,
  the leader's path and the goal chain encloses one, the leader's path goes round the wrong side
  of it (``defer_enclosing``).
* A fixed base also tries the joint-space motion from start to goal as a pool of states
  (``joint_pool``, :func:`wsplan.pipelines.attempts.joint_motion`), realized like a trail pool: runs of
  valid motions coordinated, the gaps where it collides subdivided and, where the subdivision gives
  up, bridged; it goes before FindNextState's drag where its estimated sweep is the lower
  (:meth:`wsplan.pipelines.attempts.AttemptContext.with_joint_pool`).  Dragged by its tip (Algorithm 1),
  a long arm sweeps round its base along the tip's disc path and folds onto itself and the
  obstacles that path skirts; the joint-space motion keeps each link's own turn.
* A fixed base's FindNextState states are realized as a pool (``drag_pools``), as the trail pools
  are: the paper coordinates and subdivides every stretch between consecutive states, and where the
  subdivision of a long arm's coordinated stretch fails the attempt fails; as a pool, the drag's
  own valid linear motions stand where a coordinated stretch collides, and only the gaps between
  them are subdivided (and bridged).
* FindNextState keeps each placed link clear of the links placed before it, not only of the
  obstacles (``fns.avoid_self``, :mod:`wsplan.states.find_next_state`): a 16-link chain dragged by its tip
  folds onto itself, and the states that self-collide are dropped, leaving stretches of several
  chain lengths that the subdivision cannot free.
* The FindNextState attempts take every lead's cheapest corridor first (the paper: the next
  topological path of the same primary): on dead-end corridors the forward leads fail in all
  their corridors before the backward lead solves in its first.
* The reversal of Fig. env1 is an in-place turn at a roomy spot on the way, not at the goal itself
  (the goal of a dead-end corridor has no room to turn).
* The length objective also runs over long spans of the finished path (the shortening pass), not
  only between consecutive states; it is what brings the quality close to the lower bound.
* A gap of a trail pool (where the chain reconfigures instead of following its trail) that the
  paper's subdivision cannot free is bridged by a small joint-space RRT-Connect between the gap's
  states (:mod:`wsplan.realize.local_bridge`, at most 500 tree steps each; counted in ``stats["local_bridges"]``).
  It joins the gaps of pools only (the trail pools, a fixed base's joint-space and FindNextState
  pools), never a stretch of the mobile FindNextState attempts.
* Where the trails and the FindNextState attempts fail, the trails are tried once more (with at
  most half the time left) straight along the axis of each narrow passage (narrowest chord under
  ``trail.axis_width`` robot widths) the leader's path takes, a link and a half before and after its
  middle (:mod:`wsplan.workspace.passages`): the shortest disc path reaches a door between a wall's end and the
  box edge on the diagonal and turns at its mouth, where the followers' links cut its corners.  Where
  a trail path gets a second opinion and the FindNextState attempt finds none, this retry is the
  second opinion.
* The last resort is a sampling-based search (``joint_search``): where the FindNextState attempts
  have found no path by half the budget, the same RRT-Connect searches from start to goal over the
  whole world with the rest of it, restarted afresh every 1000 steps, its trees' nearest neighbours
  by OMPL's joint metric (:func:`wsplan.realize.local_bridge.search`), and its path is realized as a pool
  and shortened (``stats["solved_by"]`` ``search:<primary>``).  It runs only where the leader has a disc path to
  its goal.  A 16-link fixed-base arm whose start and goal chains are curled defeats the drag, the
  joint-space pool and their subdivision in every corridor.
  With it, wsplan is a workspace planner with a sampling-based fallback; the results say which
  paths came from where.
* The finished path, whatever produced it, goes through random joint-space shortcuts
  (``joint_shortcut``, :mod:`wsplan.realize.joint_shortcut`; OMPL's ``partialShortcutPath`` by the judge's
  rule): the coordination moves all key points at once and leaves a joint that swings out and
  back while the others are right; the baselines' paths get OMPL's simplifier.

Each departure can be switched off for an ablation (``python -m bench.experiments.ablations``):
``use_trails=false``, ``second_opinion_above=0``, ``trail.rank_corridors=false``, ``trail.fns_always=false``,
``trail.realize_pools=false``, ``subdivision.shortcut_rounds=0``, ``subdivision.bridge.max_steps=0``,
``coordination.alpha_decay=1``, ``corridors_first=false``, ``defer_enclosing=false``, ``fns.avoid_self=false``,
``joint_pool=false``, ``drag_pools=false``, ``joint_search.restart_steps=0``, ``joint_shortcut.tries=0``;
``wsplan_paper`` (:mod:`wsplan.pipelines.paper`) is the paper's pipeline without any of them.

wsplan is deterministic but for the budget; ``seed`` is accepted for the interface and recorded (the
local bridge's random stream is seeded from its two states, so every seed gives the same path).
What is found within the budget depends on the machine where the attempts give way to the search
at a share of it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any

import scenarios.judge  # noqa: F401 -- the judge finalize() calls, loaded at import as the baselines load it
import scenarios.kernel  # noqa: F401 -- compiles (or loads) the collision kernel at import, outside plan()
from scenarios import PlanResult, Scenario, declare
from scenarios.options import AT_LEAST_ONE, UNIT_INTERVAL, Range, build_options, option
from wsplan.core.budget import BudgetExhausted
from wsplan.core.motion_check import path_sweep
from wsplan.pipelines.policy import BudgetPolicy
from wsplan.pipelines.run import PlanRun, plot_extras  # noqa: F401 -- plot_extras: `wsplan plan --plot`
from wsplan.pipelines.strategies import FindNextStateAttempts, Job, JointSpaceSearch, Strategy, build_job, run_list
from wsplan.pipelines.trails import StraightThroughPassages, TrailLegs, Trails
from wsplan.realize.coordination import CoordinationOptions
from wsplan.realize.joint_shortcut import JointShortcutOptions, shortcut_path
from wsplan.realize.local_bridge import SearchOptions
from wsplan.realize.subdivision import Realized, Realizer, SubdivisionOptions
from wsplan.states.find_next_state import FNSOptions
from wsplan.states.reversal import ReversalOptions
from wsplan.states.trail import TrailOptions

# the decomposition modules are imported with the planner, as the baselines import ompl: not on
# the first plan() call, inside the timed region
from wsplan.workspace import decomposition, disc_paths, regions, topology  # noqa: F401


@dataclass
class PlannerOptions:
    """Options of :func:`plan` (all keyword options of ``plan`` land here).

    primary: which key point leads the FindNextState fallback (``leading`` | ``middle`` | ``base``
        | ``tip``; see :mod:`wsplan.core.keypoints`).
    use_trails: solve mobile bases with the trail pipeline first (:mod:`wsplan.states.trail`).
    paths: where disc paths come from: ``decomposition`` (the free-region graph, Section 3 of
        the paper), ``roadmap`` (the shared conservative disc roadmap of ``scenarios``, one
        corridor), or ``auto``, which is ``decomposition``.
    max_topological_paths: region sequences tried before giving up.
    max_primaries: primary key points tried per region sequence.
    corridors_first: the FindNextState attempts each in their cheapest corridor before any in
        its second, and so on (:meth:`wsplan.pipelines.attempts.AttemptContext.candidates`); off = each
        attempt through all its corridors before the next (the paper's order).
    defer_enclosing: a fixed base's corridors whose loop (start chain, leader path, goal chain)
        encloses an obstacle are tried after the others
        (:meth:`wsplan.pipelines.attempts.AttemptContext.ranked_corridors`); off = cheapest first.
    joint_pool: a fixed base also tries the pool of states on the joint-space motion from start to
        goal (:func:`wsplan.pipelines.attempts.joint_motion`), realized like a trail pool (its gaps
        subdivided, and bridged where the subdivision gives up), before or right after the first
        FindNextState attempt by their pools' estimated sweeps; off = FindNextState's drag alone
        (the paper).
    drag_pools: a fixed base's FindNextState states are realized as a pool, as the trail pools
        are (:meth:`wsplan.realize.subdivision.Realizer.run_pool`: runs of valid linear motions coordinated
        sparsely, the gaps between them subdivided and, where the subdivision gives up, bridged);
        off = every stretch between consecutive states coordinated and subdivided (the paper).
    joint_search: the last resort (:meth:`wsplan.pipelines.attempts.AttemptContext.joint_search`): where
        the FindNextState attempts have found no path by ``joint_search_after`` of the budget, they
        stop and the local bridge's joint-space RRT-Connect, restarted (:func:`wsplan.realize.local_bridge.search`),
        searches from start to goal with the rest of it, over the whole world; its path is
        realized as a pool and shortened.  ``joint_search.restart_steps=0``: no search, the
        attempts have the whole budget (the paper).
    joint_search_after: the share of the budget after which the attempts give way to the search.
    second_opinion_above: when a trail path sweeps more than this times the summed straight
        key-point moves (followers forced onto the leader's way, e.g. a chain that must move
        sideways) times the ends' detour, plus a half turn when the chain must turn round
        (:meth:`wsplan.pipelines.trails.Trails.must_turn`), the first direct FindNextState attempt runs too, for at most
        as long as the trails took, and the shorter path wins; 0 = never.
    record_trace: keep disc paths, intermediate states and key-point paths in
        ``stats["trace"]`` (for :mod:`wsplan.figures.layers`; off by default, it is bulky).
    trail, fns, coordination, subdivision, reversal: the stage options (dataclasses; dicts accepted).
    joint_shortcut: the random joint-space shortcuts over the finished path
        (:class:`wsplan.realize.joint_shortcut.JointShortcutOptions`; ``tries=0``: none, as the paper).
    """

    primary: str = option("leading", choices=("leading", "middle", "base", "tip"))
    paths: str = option("auto", choices=("auto", "decomposition", "roadmap"))
    use_trails: bool = True
    max_topological_paths: int = option(4, bounds=AT_LEAST_ONE)
    max_primaries: int = option(3, bounds=AT_LEAST_ONE)
    corridors_first: bool = True
    defer_enclosing: bool = True
    joint_pool: bool = True
    drag_pools: bool = True
    joint_search: SearchOptions = field(default_factory=SearchOptions)
    joint_search_after: float = option(0.5, bounds=UNIT_INTERVAL)
    second_opinion_above: float = option(1.35, bounds=Range(0.0))
    record_trace: bool = False
    trail: TrailOptions = field(default_factory=TrailOptions)
    fns: FNSOptions = field(default_factory=FNSOptions)
    coordination: CoordinationOptions = field(default_factory=CoordinationOptions)
    subdivision: SubdivisionOptions = field(default_factory=SubdivisionOptions)
    reversal: ReversalOptions = field(default_factory=ReversalOptions)
    joint_shortcut: JointShortcutOptions = field(default_factory=JointShortcutOptions)

    @classmethod
    def from_kwargs(cls, **kw: Any) -> "PlannerOptions":
        """The options checked against this declaration (name, type, range; stage options from dicts)."""
        return build_options(cls, kw, "wsplan")


# ----------------------------------------------------------------------------- plan

def strategies(opts: PlannerOptions, job: Job, policy: BudgetPolicy, deadline: float) -> list[Strategy]:
    """The default pipeline's list, in the order it is tried: the trails (a mobile base), the
    FindNextState attempts, the trails straight through narrow passages (a mobile base) and the
    joint-space search (see the module docstring); the trails' realizer stops at ``deadline``."""
    trails = realizer = None
    if job.pinned is None and opts.use_trails:
        trails = Trails(job.scenario, job.world, job.source, opts.trail, job.progress)
        realizer = Realizer(job.world, job.tree.with_root(0), job.space, job.source.free_path, opts.coordination,
                            opts.fns, opts.subdivision, None, job.timers, deadline)
    out: list[Strategy] = []
    if trails is not None:
        out.append(TrailLegs(trails, realizer, opts.trail.corridors, policy.pool_share, opts.second_opinion_above))
    out.append(FindNextStateAttempts("leading", joint_pool=opts.joint_pool, corridors_first=opts.corridors_first,
                                     defer_enclosing=opts.defer_enclosing, drag_pools=opts.drag_pools,
                                     polish_rounds=opts.trail.prune_rounds))
    if trails is not None and opts.trail.axis_width > 0:
        out.append(StraightThroughPassages(trails, realizer, policy.pool_share))
    if opts.joint_search.restart_steps > 0:
        out.append(JointSpaceSearch(opts.joint_search, opts.trail.prune_rounds))
    return out


def second_opinion_list(listed: list[Strategy]) -> list[Strategy]:
    """What gives a second opinion on a trail path: the strategies after the trails, the attempts
    reduced to the first direct one in its first corridor, and no last resort (an opinion, not a
    search)."""
    return [replace(s, first_only=True) if isinstance(s, FindNextStateAttempts) else s
            for s in listed[1:] if not isinstance(s, JointSpaceSearch)]


def second_opinion(job: Job, rival: Realized, listed: list[Strategy], policy: BudgetPolicy) -> Realized:
    """The trail path ``rival`` or what :func:`second_opinion_list` finds under ``policy``, whichever
    sweeps less (the trail path on a tie, or where the budget runs out)."""
    kept_trace = dict(job.trace) if job.trace is not None else None
    try:
        result = run_list(job, listed, policy)[0].result
    except BudgetExhausted:  # the budget ran out while the trail path was second-guessed: it stands
        result = None
    if result is None or path_sweep(job.world, rival.waypoints) <= path_sweep(job.world, result.waypoints):
        result = rival
        job.stats.solved_by = rival.how
        if job.trace is not None:
            job.trace.clear()
            job.trace.update(kept_trace)
    job.stats.second_opinion = job.stats.solved_by
    return result


def plan(scenario: Scenario, budget_s: float = 10.0, seed: int = 0, **options: Any) -> PlanResult:
    """Plan a path for ``scenario`` with the default pipeline (see the module docstring)."""
    run = PlanRun(PlannerOptions, options, seed, budget_s)
    opts = run.opts
    result, reason = None, ""
    try:
        job = build_job(run, scenario, opts.paths, opts.fns.leader_step_for(scenario.robot.links))
        search = opts.joint_search.restart_steps > 0
        policy = BudgetPolicy(run.t_start, run.deadline, opts.joint_search_after if search else None)
        listed = strategies(opts, job, policy, run.deadline)
        proposal, solver = run_list(job, listed, policy)
        result, reason = proposal.result, proposal.reason
        if solver is not None and isinstance(listed[solver], TrailLegs) and (
                proposal.sweep_ratio or 0.0) > opts.second_opinion_above:
            result = second_opinion(job, result, second_opinion_list(listed),
                                    policy.second_opinion(time.perf_counter()))
    except BudgetExhausted as exc:
        result, reason = None, str(exc)
        run.stats.budget_exhausted_in = exc.stage
    if result is not None and opts.joint_shortcut.tries > 0 and time.perf_counter() < run.deadline:
        t0 = time.perf_counter()
        cut = shortcut_path(run.world, result.waypoints, opts.joint_shortcut, run.deadline)
        run.timers.add("joint_shortcut", t0)
        for at, W in cut.snapshots:  # each chunk of tries that shortened the path, then the rejoined path
            run.progress.offer_path(run.world, W, at)
        result.waypoints = cut.waypoints
        run.stats.joint_shortcut = cut.summary()
        run.progress.offer(run.world, result)
    return run.finish(scenario, result, reason, opts.record_trace)


# the one declaration of this planner: ``scenarios.check_options`` and ``wsplan plan --help-options`` read it
declare(plan, "wsplan", PlannerOptions, optimizing=False, deterministic=True)


PLOT_OPTIONS = {"record_trace": True}  # `wsplan plan --plot`: the trace plot_extras draws
