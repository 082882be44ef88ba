"""``wsplan_paper``: the paper's pipeline and nothing else, as its own planner.

The default ``wsplan`` (:mod:`wsplan.pipelines.default`) adds trails, a second opinion, corridor ranking,
pool realization and a global shortening pass to the paper's method.  This planner runs the
paper's steps alone, in the paper's order, through the same step modules, so that a benchmark
can tell the method from our additions.  Paper: Wang & Li, "Planning through Workspace
Constraint Satisfaction and Optimization" (``/work/shared/paper``).

Steps (section of the paper -> module):

1. **Decomposition** (Section 3, "Workspace Initial Paths": triangulation, free regions
   labelled by their adjacent obstacles, the adjacency graph) -> :mod:`wsplan.workspace.decomposition`,
   :mod:`wsplan.workspace.regions`, through :class:`wsplan.workspace.path_source.PathSource` in ``decomposition``
   mode.
2. **Topological paths** (Section 3, the enumerated steps 3-4: "select a path on the adjacency
   graph ... with a low estimated cost; test if the sequence of free regions can allow a path
   for the robot; if not, return to step three") -> :mod:`wsplan.workspace.topology`, cheapest first; a
   sequence whose realization fails hands over to the next one (at most
   ``max_topological_paths``), then the next primary key point.
3. **Disc paths** (Section 3, step 5: "collision-free visibility path for the key-point with
   most neighbors") -> :mod:`wsplan.workspace.disc_paths`, the primary's shortest path with clearance r
   inside the region sequence.
4. **FindNextState** (Section 3, Algorithm 1) -> :func:`wsplan.states.find_next_state.intermediate_states`
   through :meth:`wsplan.pipelines.attempts.AttemptContext.states`: the primary moves to the next
   point of its disc path, the others are placed breadth-first at their link length towards
   their previous position and adjusted out of collision.
5. **Coordination** (Section 4.1) -> :mod:`wsplan.realize.coordination` through
   :meth:`wsplan.realize.subdivision.Realizer.run`: straight-line initial paths between consecutive
   states, the three-point length objective (Eq. minlengthObj_alt) with a constant small step
   alpha (``coordination.alpha_decay = 1``: the paper has no decay), the velocity limit
   (Eq. velLimit) and the distance-constraint projection (Eq. updatep).
6. **Collision-triggered subdivision** (Sections 1 and 5: "the paths are then checked for
   collisions and further sub-divided", Fig. env1: "find the visibility path between two
   endpoints and add the intermediate collision-free state") -> :class:`wsplan.realize.subdivision.Realizer`.
7. **Self-collision intermediate states** (Section 4.1, Fig. self-intersection, "the unfolding
   of the carpenter's rule") -> :func:`wsplan.states.self_collision.unfolded_state`, called by the
   subdivision wherever non-adjacent links touch and no obstacle does.
8. **In-place reversal** (Section 5, Fig. env1: "the entire orientation ... is inverted.
   Therefore, a rotation in place is needed") -> :func:`wsplan.states.reversal.reversal_states` after
   the last FindNextState state, at the goal; and, where the chain must turn round but the goal
   has no room (a dead end), the same rigid rotation at the nearest spot with room
   (``turn`` attempts of :func:`wsplan.pipelines.attempts.attempt_order`).

Not used (the default planner's departures): trails (:mod:`wsplan.states.trail`), the second opinion,
corridor ranking and blocked-pool tests, pool realization (``Realizer.run_pool``), pruning and
the shortening pass (``Realizer.prune``, ``Realizer.shortcut``), the decaying objective step.

Where the paper is silent or its literal reading fails, what we chose (each choice is an option;
the measurements behind them: ``docs/tuning.md``):

* *Primary key point* (``primary``).  The paper's "most neighbors" is a tie on a chain (every
  interior key point has two); trying the ties most central first (``most_neighbours``) fails:
  dragged by its middle a chain folds both halves in a narrow passage.  The default (``leading``)
  is the default wsplan's order: the chain end that leads along its disc path, the other end,
  then the middle (:func:`wsplan.core.keypoints.primary_candidates`), with the turn attempts of
  step 8.
* *A FindNextState state that stays in collision* (``invalid_states``).  The paper: "if a
  collision cannot be avoided, we will choose another topological path" (``next_path``); with
  it no scenario is solved, since some state of every corridor stays in collision.  The default
  (``drop``) leaves the state out and lets the subdivision bridge its neighbours.
* *"Next point q on the shortest point path"*.  Jumping vertex to vertex (``fns.leader_step =
  inf``) drags the chain straight along long jumps and cuts corners; by default the path is
  resampled at one key-point radius (``leader_step_radii``, vertices kept), finer than the
  default wsplan's half the shortest link: the followers then trail closely enough behind the
  leader to leave a corridor without cutting its mouth's corners.
* *How a state is judged*: by the shared World (the whole robot, the judge's notion).
* *Coordination parameters* (discretization, alpha's scale, the velocity bound, the tolerance)
  are those of :class:`wsplan.realize.coordination.CoordinationOptions`; the paper gives none.
* *Subdivision*: the paper's via state (disc path between the stretch's end positions of the
  colliding link's key points, FindNextState towards its bend) is tried first; when it is not
  valid, two more candidates of the same module (push-out by penetration depth, FindNextState
  re-placement at the colliding sample) are tried, nesting at most ``subdivision.max_depth``.
* *Which way the chain turns* and about which pivot: the first rigid rotation whose swept
  motion is valid (:mod:`wsplan.states.reversal`).
* The budget is a hard limit (:mod:`wsplan.core.budget`), as for every planner; the path goes through
  ``scenarios.finalize`` (the judge).

Known failure: the dead-end corridor of paper_corridor_6r (a 6R chain that must leave one
corridor and turn round into another): FindNextState's drag leaves states that stay in self-
or wall collision, and every attempt ends in a stretch that still self-collides after the
unfolding and ``subdivision.max_depth`` nested subdivisions (the default wsplan solves it with
trails and a turn at a roomy spot).

wsplan_paper is deterministic; ``seed`` is recorded only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import scenarios.kernel  # noqa: F401 -- compiles (or loads) the collision kernel at import, outside plan()
from scenarios import PlanResult, Scenario, declare
from scenarios.options import AT_LEAST_ONE, POSITIVE, build_options, option
from wsplan.core.budget import BudgetExhausted, exhausted
from wsplan.pipelines.policy import BudgetPolicy
from wsplan.pipelines.run import PlanRun, plot_extras  # noqa: F401 (plot_extras: the `wsplan plan --plot` hook)
from wsplan.pipelines.strategies import FindNextStateAttempts, build_job, run_list
from wsplan.realize.coordination import CoordinationOptions
from wsplan.realize.local_bridge import BridgeOptions
from wsplan.realize.subdivision import SubdivisionOptions
from wsplan.states.find_next_state import FNSOptions
from wsplan.states.reversal import ReversalOptions


@dataclass
class PaperOptions:
    """Options of the ``wsplan_paper`` planner (defaults: the paper's choices, module docstring).

    primary: the key points tried as FindNextState's primary, in order: ``most_neighbours`` (the
        paper's rule; on a chain the interior points, most central first) or ``leading`` (the
        default wsplan's order: the chain end that leads along its disc path, the other end, then
        the middle; :func:`wsplan.core.keypoints.primary_candidates`).
    leader_step_radii: spacing at which the primary's disc path is resampled for FindNextState, in
        key-point radii (vertices kept); ``fns.leader_step``, when set, overrides it (``inf``: the
        paper's vertex-to-vertex jumps).
    max_topological_paths: region sequences tried per primary key point before the next one.
    max_primaries: primary key points tried with ``primary="leading"``.
    invalid_states: what a FindNextState state that stays in collision does: ``next_path`` (the
        paper: "we will choose another topological path") or ``drop`` (leave it out and let the
        subdivision bridge its neighbours).
    record_trace: keep disc paths, intermediate states and key-point paths in ``stats["trace"]``.
    fns: FindNextState options (default: the paper's placement, which avoids obstacles only,
        ``avoid_self = False``).
    coordination: optimizer options (default: constant step, ``alpha_decay = 1``).
    subdivision: subdivision options (only ``max_depth`` and ``max_subdivisions`` are used; no
        local bridge, :mod:`wsplan.realize.local_bridge`, which is not the paper's).
    reversal: options of the in-place reversal at the goal.
    """

    primary: str = option("leading", choices=("most_neighbours", "leading"))
    leader_step_radii: float = option(1.0, bounds=POSITIVE)
    max_topological_paths: int = option(4, bounds=AT_LEAST_ONE)
    max_primaries: int = option(3, bounds=AT_LEAST_ONE)
    invalid_states: str = option("drop", choices=("next_path", "drop"))
    record_trace: bool = False
    fns: FNSOptions = field(default_factory=lambda: FNSOptions(avoid_self=False))
    coordination: CoordinationOptions = field(default_factory=lambda: CoordinationOptions(alpha_decay=1.0))
    subdivision: SubdivisionOptions = field(
        default_factory=lambda: SubdivisionOptions(bridge=BridgeOptions(max_steps=0)))
    reversal: ReversalOptions = field(default_factory=ReversalOptions)

    @classmethod
    def from_kwargs(cls, **kw: Any) -> "PaperOptions":
        return build_options(cls, kw, "wsplan_paper")


def plan(scenario: Scenario, budget_s: float = 10.0, seed: int = 0, **options: Any) -> PlanResult:
    """Plan with the paper's pipeline alone (module docstring); the judge has the last word."""
    run = PlanRun(PaperOptions, options, seed, budget_s)
    opts = run.opts
    result, reason = None, ""
    try:
        leader_step = (opts.fns.leader_step if opts.fns.leader_step is not None
                       else opts.leader_step_radii * scenario.robot.radius)
        # 1. the decomposition
        job = build_job(run, scenario, "decomposition", leader_step)
        # 2. topological paths cheapest first, 3.-4. disc paths and FindNextState, 8. the reversal,
        # 5.-7. coordination, collision-triggered subdivision and the self-collision unfolding
        listed = [FindNextStateAttempts(opts.primary, drop_invalid=opts.invalid_states == "drop")]
        proposal, _ = run_list(job, listed, BudgetPolicy(run.t_start, run.deadline))
        result, reason = proposal.result, proposal.reason
    except BudgetExhausted as exc:
        result, reason = None, exhausted(exc.stage)
        run.stats.budget_exhausted_in = exc.stage
    return run.finish(scenario, result, reason, opts.record_trace)


declare(plan, "wsplan_paper", PaperOptions, optimizing=False, deterministic=True)

PLOT_OPTIONS = {"record_trace": True}  # `wsplan plan --plot`: the same layers as wsplan's (plot_extras)
