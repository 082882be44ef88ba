"""The bookkeeping one ``plan()`` call of either pipeline shares: its clocks, options and budget
(:class:`PlanRun`), stage timers, the stats it reports (:class:`PlanStats`), its path snapshots
(:class:`PathProgress`), the judge's verdict at the end (:func:`finish`) and the ``wsplan plan --plot``
layers.

Paper: no step of it: the bookkeeping of the shared ``plan()`` interface; the path snapshots serve
the benchmark's anytime measures, which the paper does not report.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from scenarios import PlanResult, Scenario, World, finalize, jsonable
from wsplan.core.budget import BUDGET_EXHAUSTED, Deadline
from wsplan.core.keypoints import KeypointTree
from wsplan.core.motion_check import path_sweep

STAGES = ("decomposition", "topological_search", "intermediate_states", "coordination", "checking", "joint_search",
          "joint_shortcut")

@dataclass
class PlanStats:
    """What :func:`plan` reports in ``PlanResult.stats`` (as the dict :meth:`as_dict`).

    The first group is always reported; the rest only once set (``None`` = not reported)."""

    seed: int
    options: dict[str, Any]  # the PlannerOptions used, as JSON
    topological_paths_tried: int = 0
    primaries_tried: list[int] = field(default_factory=list)  # primary key point of each FindNextState attempt
    intermediate_states: int = 0  # states of the last realized sequence
    optimizer_iterations: list[int] = field(default_factory=list)  # per coordination call
    # per coordinated stretch of every realization (claim 3)
    stretch_iterations: list[int] = field(default_factory=list)
    unconverged_stretches: int = 0  # of those, stopped at the iteration cap
    subdivisions: int = 0
    self_collision_fixes: int = 0
    local_bridges: int = 0  # stretches the subdivision gave up on, joined by the local bridge (not the paper)
    reversal: dict[str, Any] | None = None  # the turn of the FindNextState attempt that solved (always reported)
    fns_collision_queries: int = 0  # key-point free-space tests of FindNextState
    optimizer_iterations_max: int = 0
    stretch_iterations_max: int = 0
    stretch_iterations_median: float | None = None  # over stretch_iterations (None: no stretch coordinated)
    coordinated_stretches: int = 0  # len(stretch_iterations)
    stage_s: dict[str, float] | None = None  # seconds per stage (STAGES)
    dominant_stage: str | None = None
    path_source: str | None = None  # "decomposition" | "roadmap"
    pruned_states: int | None = None  # trail states dropped by pruning
    solved_by: str | None = None  # the attempt or trail candidate kind that produced the path
    trail: dict[str, Any] | None = None  # the realized trail candidate (kind, pool size, bad motions, ...)
    trail_sweep_ratio: float | None = None  # trail sweep / estimate (PlannerOptions.second_opinion_above)
    attempts: list[str] | None = None  # FindNextState attempts in the order tried
    duplicate_corridors: int | None = None  # corridors skipped: an attempt's leader path as in one it tried
    dropped_states: int | None = None  # FindNextState states that could not be made valid
    unconverged_coordinations: int | None = None
    second_opinion: str | None = None  # what won when the trail path got a second opinion
    joint_shortcut: dict[str, Any] | None = None  # tries, accepted, sweep_before/after (wsplan.realize.joint_shortcut)
    budget_exhausted_in: str | None = None  # the stage that noticed the deadline (dominant_stage: where time went)
    waypoints: int | None = None
    trace: dict[str, Any] | None = None  # PlannerOptions.record_trace

    def record_realization(self, res) -> None:
        """Add the counters of one realized sequence (:class:`wsplan.realize.subdivision.Realized`)."""
        self.optimizer_iterations += res.iterations
        self.stretch_iterations += res.stretch_iterations
        self.unconverged_stretches += res.unconverged_stretches
        self.subdivisions += res.subdivisions
        self.self_collision_fixes += res.self_collision_fixes
        self.local_bridges += res.bridges

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)
                if getattr(self, f.name) is not None or f.name == "reversal"}


class PathProgress:
    """The anytime record of one ``plan()`` call (``PlanResult.progress``): a snapshot ``(t_s, waypoints)``
    each time the pipeline holds a path it has certified (valid by the judge's rule) that sweeps
    less, by the paper's objective (:func:`~wsplan.core.motion_check.path_sweep`), than every path
    recorded before; ``t_s`` in seconds since ``t_start`` (perf_counter time).  The pipelines offer
    each realized path and each shortening of it; :func:`finish` closes the record with the returned
    path.  Snapshots are copies: the pipeline's own arrays are never shared or changed."""

    def __init__(self, t_start: float):
        self.t_start = t_start
        self.snapshots: list[tuple[float, np.ndarray]] = []
        self._best = math.inf

    def offer(self, world: World, res, reverse: bool = False) -> None:
        """Record the realized path ``res`` (a :class:`wsplan.realize.subdivision.Realized`; only when
        ``res.ok``) if it sweeps less than every path recorded so far; ``reverse``: its waypoints run
        from the goal to the start (a problem planned backwards), the snapshot from start to goal."""
        if res is not None and res.ok:
            self.offer_path(world, res.waypoints[::-1] if reverse else res.waypoints)

    def offer_path(self, world: World, waypoints: np.ndarray, at: float | None = None) -> None:
        """Record ``waypoints``, a path from start to goal the pipeline has certified, held since
        ``at`` (perf_counter time; None: now), if it sweeps less than every path recorded so far."""
        if len(waypoints) < 2:
            return
        sweep = path_sweep(world, waypoints)
        if sweep < self._best:
            self._best = sweep
            at = time.perf_counter() if at is None else at
            self.snapshots.append((at - self.t_start, np.array(waypoints, dtype=float, copy=True)))

    def closed(self, waypoints: np.ndarray | None, t_s: float) -> list[tuple[float, np.ndarray]]:
        """The snapshots, with the returned path (None: unsolved, none) as the last one at ``t_s``."""
        if waypoints is None:
            return list(self.snapshots)
        return self.snapshots + [(t_s, np.array(waypoints, dtype=float, copy=True))]


class StageTimers(dict):
    def add(self, stage: str, t0: float) -> None:
        self[stage] = self.get(stage, 0.0) + time.perf_counter() - t0


class PlanRun:
    """What one ``plan()`` call starts with (shared by :func:`plan` and ``wsplan.pipelines.paper``):
    its clocks (``t_start`` wall, ``c_start`` CPU), options, ``deadline`` (perf_counter time) and
    ``budget`` (:class:`~wsplan.core.budget.Deadline`), stage timers, stats, path snapshots and trace, and
    the world and key-point space once built (their collision checks are counted at the end)."""

    def __init__(self, options_cls: type, options: dict[str, Any], seed: int, budget_s: float):
        self.t_start, self.c_start = time.perf_counter(), time.process_time()
        self.opts = options_cls.from_kwargs(**options)
        self.deadline = self.t_start + float(budget_s)
        self.budget = Deadline(self.deadline)
        self.timers = StageTimers()
        self.stats = PlanStats(int(seed), jsonable(asdict(self.opts)))
        self.progress = PathProgress(self.t_start)
        self.trace: dict[str, Any] = {"disc_paths": [], "intermediate_states": [], "keypoint_paths": None}
        self.world: World | None = None
        self.space = None

    def chain_problem(self, scenario: Scenario):
        """(world, start key points, goal key points, key-point tree, pinned key points or None)."""
        # a big world takes long to load into the collision engine: bounded like the decomposition
        n_vertices = sum(len(p) for p in scenario.obstacles)
        world = self.world = self.budget.bounded("decomposition", lambda: World(scenario), n_vertices)
        P_start = world.chain.keypoints(scenario.start)[0]
        P_goal = world.chain.keypoints(scenario.goal)[0]
        pinned = {0: P_start[0].copy()} if scenario.robot.base == "fixed" else None
        return world, P_start, P_goal, KeypointTree.chain(scenario.robot), pinned

    def finish(self, scenario: Scenario, result, reason: str, record_trace: bool) -> PlanResult:
        """:func:`finish` with this call's stats, timers, world, space, trace and clocks."""
        return finish(scenario, result, reason, self.stats, self.timers, self.world, self.space,
                      self.trace if record_trace else None, self.t_start, self.c_start, self.progress)


def record_trail(res, stats: PlanStats, trace: dict[str, Any] | None) -> None:
    """Count a realized trail path in ``stats`` (``solved_by`` when it is valid), and keep its
    disc paths, states and key-point paths in ``trace`` when one is recorded."""
    stats.pruned_states = res.pruned
    stats.intermediate_states = int(len(res.states))
    stats.record_realization(res)
    if trace is not None:
        trace["disc_paths"] = res.disc_paths
        trace["intermediate_states"] = res.states.tolist()
        trace["keypoint_paths"] = res.keypoint_paths.tolist()
        trace["waypoints"] = res.waypoints.tolist()
    if res.ok:
        stats.solved_by = res.how


def finish(scenario: Scenario, result, reason: str, stats: PlanStats, timers: StageTimers, world, space,
           trace: dict[str, Any] | None, t_start: float, c_start: float,
           progress: PathProgress | None = None) -> PlanResult:
    """The end of a plan: stage times, counters and the judge's verdict (``scenarios.finalize``).

    ``result``: the realized path (``.waypoints``) or None with ``reason``; ``trace``: what
    ``record_trace`` kept (None when off); ``progress``: the call's snapshots, closed here with the
    returned path at the time of return.  Shared by :func:`plan` and ``wsplan.pipelines.paper``.
    """
    if result is None and BUDGET_EXHAUSTED in reason:  # a stage that stopped at the deadline without raising
        stats.budget_exhausted_in = stats.budget_exhausted_in or reason.split(BUDGET_EXHAUSTED, 1)[1].split()[0]
    # stage accounting: subdivision work is part of "checking"; conversion part of "coordination"
    stage_s = {s: timers.get(s, 0.0) for s in STAGES}
    stage_s["checking"] += timers.get("subdivision", 0.0)
    stage_s["coordination"] += timers.get("conversion", 0.0)
    stats.stage_s = stage_s
    stats.dominant_stage = max(stage_s, key=stage_s.get)
    if result is None and stats.budget_exhausted_in:
        # the stage that noticed the deadline is often not the one that spent the budget: say both
        reason = f"{reason} (most of the time in {stats.dominant_stage}: {stage_s[stats.dominant_stage]:.2f} s)"
    stats.fns_collision_queries = space.queries if space is not None else 0
    its = stats.optimizer_iterations
    stats.optimizer_iterations_max = int(max(its)) if its else 0
    stats.stretch_iterations_max = int(max(stats.stretch_iterations, default=0))
    stats.coordinated_stretches = len(stats.stretch_iterations)
    if stats.stretch_iterations:
        stats.stretch_iterations_median = float(np.median(stats.stretch_iterations))
    time_s = time.perf_counter() - t_start
    cpu_s = time.process_time() - c_start
    checks = (world.checks if world is not None else 0) + (space.queries if space is not None else 0)
    if result is None:
        if trace is not None:
            stats.trace = trace
        # running out of budget is "no_solution", as for OMPL's planners; "timeout" is the
        # runner's word for a run it had to kill
        return finalize(scenario, False, None, time_s, cpu_s, checks, stats.as_dict(), reason=reason,
                        progress=progress.closed(None, time_s) if progress is not None else None)
    W = result.waypoints
    if trace is not None:
        stats.trace = trace
    stats.waypoints = int(len(W))
    return finalize(scenario, True, W, time_s, cpu_s, checks, stats.as_dict(),
                    progress=progress.closed(W, time_s) if progress is not None else None)


# ----------------------------------------------------------------------------- plot hooks of `wsplan plan --plot`

PLOT_OPTIONS = {"record_trace": True}  # what plot_extras needs from plan()


def plot_extras(ax, scenario: Scenario, result: PlanResult) -> None:
    """wsplan's own layers on the `wsplan plan --plot` figure: disc paths and intermediate states."""
    from scenarios import PlanarChain
    from wsplan.figures.layers import draw_disc_paths, draw_intermediate_states

    trace = result.stats.get("trace") or {}
    draw_disc_paths(ax, trace)
    draw_intermediate_states(ax, PlanarChain(scenario.robot), trace)
    ax.legend(fontsize=6, loc="best", framealpha=0.6)
