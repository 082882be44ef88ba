"""The strategies both pipelines run, in the order of a list, and the loop that runs them.

A strategy proposes a path within a deadline the :class:`~wsplan.pipelines.policy.BudgetPolicy`
gives it, given why the strategies before it failed; the first proposal with a path ends the list.
The paper (Algorithm 1 and Sections 4-5) has one: the FindNextState attempts
(:class:`FindNextStateAttempts`).  The default wsplan puts the trails
(:class:`wsplan.pipelines.trails.TrailLegs`) before them and two fallbacks after them: the trails
straight through narrow passages (:class:`wsplan.pipelines.trails.StraightThroughPassages`) and the
joint-space search (:class:`JointSpaceSearch`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from scenarios import Scenario, World
from wsplan.core.keypoints import KeypointTree
from wsplan.pipelines.attempts import Attempt, AttemptContext
from wsplan.pipelines.run import PathProgress, PlanRun, PlanStats, StageTimers
from wsplan.realize.local_bridge import SearchOptions
from wsplan.realize.subdivision import Realized
from wsplan.states.find_next_state import KeypointSpace
from wsplan.workspace.path_source import PathSource


@dataclass
class Job:
    """One ``plan()`` call's problem and the machinery every strategy shares, built once.

    ``trace`` is None unless the call records one; ``progress`` is the call's path snapshots.
    """

    scenario: Scenario
    world: World
    source: PathSource
    space: KeypointSpace
    ctx: AttemptContext
    tree: KeypointTree
    pinned: dict[int, np.ndarray] | None
    P_start: np.ndarray
    P_goal: np.ndarray
    stats: PlanStats
    timers: StageTimers
    trace: dict[str, Any] | None
    progress: PathProgress
    _attempts: list[Attempt] | None = field(default=None, repr=False)

    @property
    def fixed_base(self) -> bool:
        return self.pinned is not None

    def leading_attempts(self) -> list[Attempt]:
        """The FindNextState attempts in the default order (:meth:`AttemptContext.leading_attempts`),
        worked out once (time: ``topological_search``)."""
        if self._attempts is None:
            t0 = time.perf_counter()
            self._attempts = self.ctx.leading_attempts(self.P_start, self.P_goal)
            self.timers.add("topological_search", t0)
        return self._attempts


def build_job(run: PlanRun, scenario: Scenario, paths: str, leader_step: float) -> Job:
    """The problem of ``run`` and the shared machinery: the world, the path source (``paths``, time:
    ``decomposition``), the key-point space and the attempt context with FindNextState's
    ``leader_step``."""
    opts, timers = run.opts, run.timers
    world, P_start, P_goal, tree, pinned = run.chain_problem(scenario)
    t0 = time.perf_counter()
    source = PathSource(scenario, paths, run.budget)
    timers.add("decomposition", t0)
    run.stats.path_source = source.mode
    space = run.space = KeypointSpace(world, opts.fns.margin_frac * scenario.robot.radius, source.solid)
    ctx = AttemptContext(world, space, source, opts, tree, pinned, leader_step, timers, run.progress)
    return Job(scenario, world, source, space, ctx, tree, pinned, P_start, P_goal, run.stats, timers,
               run.trace if opts.record_trace else None, run.progress)


@dataclass
class Proposal:
    """What a strategy found: the path (None: none) and why the strategies so far found none.

    ``sweep_ratio``: for a trail path, its sweep over what the key points' own ways would sweep
    (:meth:`wsplan.pipelines.trails.Trails.own_ways`; None: not weighed)."""

    result: Realized | None
    reason: str
    sweep_ratio: float | None = None


class Strategy(Protocol):
    """One entry of a pipeline's list."""

    name: str  # the policy's key for its share: trails, attempts, passages, search

    def propose(self, job: Job, until: float, before: str) -> Proposal:
        """A path found by ``until`` (perf_counter time), or why none; ``before``: why the strategies
        before this one found none."""
        ...


@dataclass(frozen=True)
class FindNextStateAttempts:
    """The FindNextState attempts (:meth:`wsplan.pipelines.attempts.AttemptContext.realize`).

    order: ``leading`` (:meth:`Job.leading_attempts`) or ``most_neighbours`` (the paper's rule:
        the interior key points, most central first, each led directly).
    joint_pool: a fixed base also tries the joint-space motion's pool, ranked among the attempts.
    first_only: only the first direct attempt, in its first corridor (a second opinion).
    polish_rounds: prune rounds and a shortening of each realized path (None: none, the paper).
    The rest are :meth:`~wsplan.pipelines.attempts.AttemptContext.realize`'s switches.
    """

    order: str = "leading"
    joint_pool: bool = False
    corridors_first: bool = False
    defer_enclosing: bool = False
    drag_pools: bool = False
    drop_invalid: bool = True
    polish_rounds: int | None = None
    first_only: bool = False
    name: str = "attempts"

    def attempts(self, job: Job) -> list[Attempt]:
        """The attempts in the order they are tried (all of them: ``stats["attempts"]``)."""
        if self.order == "leading":
            attempts = job.leading_attempts()
        else:
            attempts = [Attempt("direct", k) for k in job.tree.most_neighbour_points()
                        if not (job.pinned and k in job.pinned)]
        if job.fixed_base and self.joint_pool and attempts:  # times itself (its pools' states)
            attempts = job.ctx.with_joint_pool(attempts, job.scenario, self.corridors_first, self.defer_enclosing)
        return attempts

    def propose(self, job: Job, until: float, before: str) -> Proposal:
        attempts = self.attempts(job)
        job.stats.attempts = [a.label() for a in attempts]
        if self.first_only:
            attempts = [a for a in attempts if a.kind == "direct"][:1]
        result, why = job.ctx.realize(
            attempts, job.scenario, job.stats, until, job.trace, drop_invalid=self.drop_invalid,
            polish_rounds=self.polish_rounds, corridors_first=self.corridors_first,
            max_corridors=1 if self.first_only else None, defer_enclosing=self.defer_enclosing,
            drag_pools=job.fixed_base and self.drag_pools)
        return Proposal(result, why if attempts else before)


@dataclass(frozen=True)
class JointSpaceSearch:
    """The last resort: a joint-space search from start to goal
    (:meth:`wsplan.pipelines.attempts.AttemptContext.joint_search`), led by the first attempt's primary."""

    options: SearchOptions
    polish_rounds: int | None
    name: str = "search"

    def propose(self, job: Job, until: float, before: str) -> Proposal:
        attempts = job.leading_attempts()
        primary = attempts[0].primary if attempts else int(job.tree.ends()[-1])
        result, why = job.ctx.joint_search(job.scenario, primary, self.options, job.stats, until, job.trace,
                                           self.polish_rounds)
        # the search's failure first: the budget ran out there (the attempts had their share)
        return Proposal(result, f"{why} (the attempts before it: {before})" if attempts else
                        f"{why} (no FindNextState attempt before it)")


def run_list(job: Job, strategies: list[Strategy], policy, reason: str = "no topological path"
             ) -> tuple[Proposal, int | None]:
    """Run ``strategies`` in order, each until the deadline ``policy`` gives it (skipped where it
    gives none), until one proposes a path: (its proposal, or the last failure; the index of the
    strategy that found the path, or None)."""
    proposal = Proposal(None, reason)
    for i, strategy in enumerate(strategies):
        until = policy.until(strategy.name, time.perf_counter())
        if until is None:
            continue
        proposal = strategy.propose(job, until, proposal.reason)
        if proposal.result is not None:
            return proposal, i
    return proposal, None
