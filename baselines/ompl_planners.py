"""OMPL's geometric planners behind the project's one interface ``plan(scenario, budget_s, seed, **options)``.

Run the way OMPL's own benchmark runs them:

* **Seeding.** ``ompl.util.RNG.setSeed`` is process-global and takes effect only once, before
  any RNG exists; so a reproducible run is one ``plan()`` call in a fresh process (the bench
  runner and ``wsplan plan`` do that).  A second call in the same process still plans, with
  ``stats["seed_applied"] = False``.  OMPL rejects seed 0, so OMPL gets ``seed + 1``.
  PRM and PRM* build their roadmap while a second thread searches it, so only the
  single-threaded planners (RRT, RRTConnect, RRT*, ...) are bit-for-bit reproducible.
* **Termination.** Non-optimizing planners (PRM, RRT, RRTConnect, KPIECE1, BKPIECE1, LBKPIECE1,
  FMT, BFMT) stop at their first exact solution (PRM via an objective whose cost threshold any
  path meets); optimizing ones (PRM*, RRT*, Informed RRT*, SORRT*, BIT*, AORRTC) use the whole
  budget and the time and cost of their first solution are recorded (polling ``bestCost()``;
  PRM* has no such binding and runs in two phases: until its first solution, then on with the
  same roadmap).  Approximate solutions never count.
* **Progress** (``PlanResult.progress``, judged by the benchmark after the call).  OMPL hands a
  path to the problem definition only when ``solve()`` returns, and the bindings take no
  intermediate-solution callback, so an optimizing planner's termination condition polls
  ``bestCost()`` (at most every :data:`POLL_S`) and ends ``solve()`` when it improves; the path
  is copied and ``solve()`` resumes on the same tree (every one of these planners keeps its
  graph across calls).  PRM* is resumed in timed slices (:data:`SLICE_S`) and copied when
  its path got shorter.  A non-optimizing planner records its raw first path (the returned,
  simplified path is the last point).  A snapshot that cannot be read (a binding error, a
  non-finite cost) ends the recording, not the run: ``stats["progress_error"]`` says why.
* **Anytime shortcutting** (``rrtconnect_shortcut``): RRTConnect's first path, then rounds of
  ``PathSimplifier`` (vertex reduction, partial shortcuts, collapsing close vertices; B-spline
  smoothing as an option) until the
  budget, keeping a round's path only when it is valid and shorter; each kept one is a
  snapshot.  The bindings lack ``AnytimePathShortening``; this is what it does for one path.
* **Simplification.** The raw path and OMPL's ``PathSimplifier.simplify`` result are both
  kept; ``time_s``/``collision_checks`` cover ``solve()`` only (as OMPL's "time"), the
  simplifier's time and checks are ``stats["simplify_time_s"]``/``["simplify_checks"]``.
  The returned waypoints are the simplified path (``simplify=False`` returns the raw one).

Every result goes through :func:`scenarios.finalize`, the judge: a path it rejects is
``invalid_path``.  BIT* and Informed RRT*: ompl 2.0.1's direct informed sampler refuses compound
spaces, so they get a one-term ``MultiOptimizationObjective`` (same path-length cost, rejection
informed sampling).  The bindings accept no Python cost-to-go heuristic
(``setCostToGoHeuristic`` has no caster for the callable), so their heuristics are zero:
informed sampling and BIT*'s queue ordering degrade to uninformed -- a handicap of the
Python bindings on compound spaces, stated in baselines/README.md.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Any, Callable

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou

import scenarios.kernel  # noqa: F401 -- compiles (or loads) the collision kernel at import, outside plan()
from scenarios import OptionError, PlanResult, Scenario, World, declare, finalize
from scenarios.options import AT_LEAST_ONE, POSITIVE, UNIT_INTERVAL, build_options, option

from .ompl_problem import OmplProblem

_LOG_LEVELS = {"none": ou.LogLevel.LOG_NONE, "error": ou.LogLevel.LOG_ERROR, "warn": ou.LogLevel.LOG_WARN,
               "info": ou.LogLevel.LOG_INFO, "debug": ou.LogLevel.LOG_DEBUG}

_seed_state: dict[str, int | None] = {"ompl_seed": None}


@dataclass
class OmplOptions:
    """Options every OMPL planner takes (pass as keyword arguments to ``plan_*``).

    simplify: return OMPL's simplified path (True) or the raw one (False); both are measured.
    simplify_max_s: time cap of the simplifier in seconds (None: the planning budget).
    weights: metric weight of each angle a1..an, n positive numbers (None: mean key-point lever,
        see ompl_problem).
    log_level: OMPL console output.
    collision_backend: the collision world the planner checks with: kernel (compiled, the
        default) | shapely | fcl; for measuring what the checker costs.  The judge always
        uses the default.
    motion_check: how motions are checked: certified (by conservative advancement, the
        kernel's default and what the judge requires) | sampled (every state at the δ rule);
        None: the backend's default.
    test_coarse_steps: TEST ONLY -- check each motion at this many sub-steps instead of the δ
        rule, to prove the judge catches a loose checker.
    """

    simplify: bool = True
    simplify_max_s: float | None = option(None, bounds=POSITIVE)
    weights: tuple[float, ...] | None = option(None, bounds=POSITIVE)
    log_level: str = option("none", choices=tuple(_LOG_LEVELS))
    collision_backend: str = option("kernel", choices=("kernel", "shapely", "fcl"))
    motion_check: str | None = option(None, choices=("certified", "sampled"))
    test_coarse_steps: int | None = option(None, bounds=AT_LEAST_ONE)

    @classmethod
    def from_kwargs(cls, options: dict[str, Any], planner: str = "OMPL") -> "OmplOptions":
        """The options checked against this class (name, type, range); :class:`OptionError` if bad."""
        opts = build_options(cls, options, planner)
        if opts.motion_check == "certified" and opts.collision_backend != "kernel":
            raise OptionError(f"{planner} option motion_check: certified needs collision_backend=kernel")
        return opts


@dataclass
class RangeOptions(OmplOptions):
    """Options of RRTConnect.

    range: extension length of tree planners in the planner's metric (None: OMPL's default,
        0.2 x the space's maximum extent).
    """

    range: float | None = option(None, bounds=POSITIVE)


@dataclass
class TreeOptions(RangeOptions):
    """Options of RRT, RRT*, Informed RRT* and KPIECE1.

    goal_bias: goal-sampling probability (None: OMPL's default 0.05).
    """

    goal_bias: float | None = option(None, bounds=UNIT_INTERVAL)


@dataclass
class RoadmapOptions(OmplOptions):
    """Options of PRM and PRM*.

    max_samples: stop once the roadmap holds this many milestones (valid samples, start and goal
        included), or at the first solution, or at the budget (None: no sample limit).
    """

    max_samples: int | None = option(None, bounds=AT_LEAST_ONE)


@dataclass
class FMTOptions(OmplOptions):
    """Options of FMT.

    fmt_samples: number of samples of its single batch (None: OMPL's default 1000).
    """

    fmt_samples: int | None = option(None, bounds=AT_LEAST_ONE)


@dataclass
class ShortcutOptions(RangeOptions):
    """Options of the anytime shortcutting planner (RRTConnect, then path simplification to the budget).

    bspline_steps: B-spline smoothing steps per round (0, the default: none; each step subdivides
        the path, so repeated rounds multiply its states).
    """

    bspline_steps: int = option(0, bounds=(0, None))


@dataclass(frozen=True)
class PlannerSpec:
    """One OMPL planner: its class, its options and what :class:`scenarios.PlannerDeclaration` says of it.

    deterministic: single-threaded planners replay bit for bit from their seed; PRM and PRM*
    grow their roadmap while a second thread searches it.
    """

    name: str
    factory: Callable[[ob.SpaceInformation], Any]
    options: type
    optimizing: bool
    deterministic: bool


SPECS: dict[str, PlannerSpec] = {
    "prm": PlannerSpec("prm", og.PRM, RoadmapOptions, False, False),
    "prmstar": PlannerSpec("prmstar", og.PRMstar, RoadmapOptions, True, False),
    "rrt": PlannerSpec("rrt", og.RRT, TreeOptions, False, True),
    "rrtconnect": PlannerSpec("rrtconnect", og.RRTConnect, RangeOptions, False, True),
    "rrtstar": PlannerSpec("rrtstar", og.RRTstar, TreeOptions, True, True),
    "informedrrtstar": PlannerSpec("informedrrtstar", og.InformedRRTstar, TreeOptions, True, True),
    "bitstar": PlannerSpec("bitstar", og.BITstar, OmplOptions, True, True),
    "sorrtstar": PlannerSpec("sorrtstar", og.SORRTstar, TreeOptions, True, True),
    "aorrtc": PlannerSpec("aorrtc", og.AORRTC, RangeOptions, True, True),
    "kpiece1": PlannerSpec("kpiece1", og.KPIECE1, TreeOptions, False, True),
    "bkpiece1": PlannerSpec("bkpiece1", og.BKPIECE1, RangeOptions, False, True),
    "lbkpiece1": PlannerSpec("lbkpiece1", og.LBKPIECE1, RangeOptions, False, True),
    "fmt": PlannerSpec("fmt", og.FMT, FMTOptions, False, True),
    "bfmt": PlannerSpec("bfmt", og.BFMT, FMTOptions, False, True),
    # RRTConnect's first path, then PathSimplifier rounds to the budget (anytime: it uses the whole budget)
    "rrtconnect_shortcut": PlannerSpec("rrtconnect_shortcut", og.RRTConnect, ShortcutOptions, True, True),
}

# ompl 2.0.1's direct informed sampler refuses compound spaces: these get rejection sampling
_NEEDS_REJECTION_SAMPLING = ("bitstar", "informedrrtstar", "sorrtstar", "aorrtc")
_PROJECTED = ("kpiece1", "bkpiece1", "lbkpiece1")  # the KPIECE family needs a projection
# AORRTC adds each improved path to the problem during solve(), and a solve() ended and resumed
# can crash or outrun its deadline: its paths are copied while it runs (the others only between calls)
_IN_FLIGHT = ("aorrtc",)
POLL_S = 0.001  # an optimizing planner's bestCost() is read at most this often (s of wall time)


def _seed(seed: int) -> tuple[int, bool]:
    """Seed OMPL once per process; returns (OMPL seed, whether this call's seed is in effect)."""
    ompl_seed = int(seed) % (2**31 - 2) + 1
    if _seed_state["ompl_seed"] is None:
        ou.RNG.setSeed(ompl_seed)
        _seed_state["ompl_seed"] = ompl_seed
        return ompl_seed, True
    return ompl_seed, False  # the RNG of this process was seeded by an earlier call


def _status_name(status) -> str:
    try:
        return str(status.asString())
    except Exception:  # noqa: BLE001
        return str(status)


def _configure(spec: PlannerSpec, planner, problem: OmplProblem, opts: OmplOptions) -> None:
    # each spec's options class holds only what its planner has a setter for
    if getattr(opts, "range", None) is not None:
        planner.setRange(float(opts.range))
    if getattr(opts, "goal_bias", None) is not None:
        planner.setGoalBias(float(opts.goal_bias))
    if spec.name in _PROJECTED:
        problem.projection_evaluator = problem.projection()
        planner.setProjectionEvaluator(problem.projection_evaluator)
    if getattr(opts, "fmt_samples", None) is not None:
        planner.setNumSamples(int(opts.fmt_samples))


def _objective(spec: PlannerSpec, problem: OmplProblem):
    si = problem.si
    length = ob.PathLengthOptimizationObjective(si)
    if spec.name in _NEEDS_REJECTION_SAMPLING:
        obj = ob.MultiOptimizationObjective(si)
        obj.addObjective(length, 1.0)
    else:
        obj = length
    # Non-optimizing (and the shortcutting planner's RRTConnect): any path satisfies the objective,
    # so PRM stops at its first solution.  Optimizing: nothing beats cost 0, so they run to the budget.
    searches_once = not spec.optimizing or spec.name in _SHORTCUTTING
    obj.setCostThreshold(obj.infiniteCost() if searches_once else ob.Cost(0.0))
    return obj


# PRM and PRM* search their roadmap in a second thread that also evaluates the termination
# condition.  solve() does not release the GIL, so a Python condition deadlocks at the final
# join (measured: 5 of 6 runs hung).  They get OMPL's C++ timed condition instead, in slices
# when a sample budget has to be watched between slices.
_ROADMAP_PLANNERS = ("prm", "prmstar")
_SHORTCUTTING = ("rrtconnect_shortcut",)
SLICE_S = 0.02  # PRM/PRM*: length of a timed solve() slice when something is watched between slices (s)


class Recorder:
    """The path snapshots of one run (``PlanResult.progress``), in the planner's own metric.

    ``take`` copies the problem definition's solution path when it is shorter than the last
    one (OMPL's path length: the planner's measure; the judge's quality is the benchmark's
    business).  A path that cannot be read, or whose cost is not finite, stops the recording
    (``error`` says why) and never the run.
    """

    def __init__(self, problem: OmplProblem, wall0: float):
        self.problem, self.wall0 = problem, wall0
        self.snapshots: list[tuple[float, np.ndarray]] = []
        self.cost = math.inf
        self.error = ""

    def take(self, path=None, at: float | None = None) -> bool:
        """Copy ``path`` (default: the problem's solution path) if shorter; True if copied."""
        if self.error:
            return False
        try:
            path = path if path is not None else self.problem.pdef.getSolutionPath()
            cost = self.problem.path_cost(path)
            if not math.isfinite(cost):
                raise ValueError(f"non-finite path cost {cost}")
            if cost >= self.cost:
                return False
            W = self.problem.path_to_waypoints(path)
        except Exception as exc:  # noqa: BLE001 -- progress is a record; the run goes on without it
            self.error = f"{type(exc).__name__}: {exc}"[:60]
            return False
        self.cost = cost
        now = time.perf_counter() if at is None else at
        self.snapshots.append((now - self.wall0, W))
        return True


def _solve_roadmap(planner, problem: OmplProblem, obj, spec: PlannerSpec, deadline: float, max_samples: int | None,
                   first: dict[str, float], t_start: float, recorder: Recorder):
    """Run PRM/PRM* to the deadline (roadmap kept across solve calls); returns (status, stopped_by_samples).

    PRM* runs in slices after its first solution, its path copied between slices when shorter.
    """
    status = None
    if spec.optimizing:  # phase 1 runs to the first solution: any path satisfies the threshold
        obj.setCostThreshold(obj.infiniteCost())
    while True:
        remaining = deadline - time.perf_counter()
        if remaining <= 0:
            break
        if max_samples is not None and planner.milestoneCount() >= max_samples:
            return status, True
        sliced = max_samples is not None or (spec.optimizing and "time" in first)
        step = min(remaining, SLICE_S) if sliced else remaining
        status = planner.solve(ob.timedPlannerTerminationCondition(step))
        if problem.pdef.hasExactSolution():
            if "time" not in first:
                first["time"] = time.perf_counter() - t_start
                first["checks"] = problem.world.checks
                first["cost"] = problem.path_cost(problem.pdef.getSolutionPath())
            if not spec.optimizing:
                break
            recorder.take()
            obj.setCostThreshold(ob.Cost(0.0))  # phase 2: improve until the deadline
    return status, False


def _solve_polling(planner, problem: OmplProblem, deadline: float, first: dict[str, float], t_start: float,
                   recorder: Recorder, in_flight: bool = False):
    """Run an optimizing planner to the deadline, copying its path each time ``bestCost()`` improves.

    The Python termination condition reads ``bestCost()`` at most every :data:`POLL_S`.  When it
    dropped, the path is copied: ``in_flight`` (a planner that adds each improved path to the
    problem during ``solve()``, :data:`_IN_FLIGHT`) right there, ``solve()`` going on; otherwise
    ``solve()`` is ended, the path copied and ``solve()`` resumed on the same graph.  A
    ``bestCost()`` that cannot be read ends the polling (the planner then runs on to the deadline
    with nothing more recorded).  Returns the last ``solve()`` status.
    """
    state = {"best": math.inf, "next_poll": 0.0, "improved_at": None}

    def should_stop() -> bool:
        try:
            now = time.perf_counter()
            if now >= deadline or state["improved_at"] is not None:  # sticky: a planner may ask again
                return True
            if recorder.error or now < state["next_poll"]:
                return False
            state["next_poll"] = now + POLL_S
            c = planner.bestCost().value()
            if not c < state["best"]:  # inf before the first solution; NaN never counts
                return False
            if "time" not in first:
                first["time"], first["cost"], first["checks"] = now - t_start, c, problem.world.checks
            state["best"] = c
            if in_flight:
                if problem.pdef.hasExactSolution():
                    recorder.take(at=now)
                return False
            state["improved_at"] = now
            return True
        except Exception as exc:  # noqa: BLE001 -- an exception escaping into C++ can kill the process
            problem.counters.errors += 1
            recorder.error = recorder.error or f"bestCost: {type(exc).__name__}: {exc}"[:60]
            return time.perf_counter() >= deadline

    while True:
        state["improved_at"] = None
        status = planner.solve(ob.PlannerTerminationCondition(should_stop))  # a fresh one: a stop is sticky
        improved_at = state["improved_at"]
        if improved_at is not None and problem.pdef.hasExactSolution():
            recorder.take(at=improved_at)
        if improved_at is None or time.perf_counter() >= deadline:  # the deadline, or the planner ended itself
            return status


def _shortcut_rounds(problem: OmplProblem, obj, path, deadline: float, opts: ShortcutOptions,
                     recorder: Recorder) -> tuple[Any, int]:
    """Anytime shortcutting: rounds of ``PathSimplifier`` on a copy of ``path`` until the deadline, a
    round's path kept when valid and shorter (each kept one copied into the progress).  Returns the
    best path and the number of rounds."""
    simplifier = og.PathSimplifier(problem.si, problem.pdef.getGoal(), obj)
    best, rounds = path, 0
    while time.perf_counter() < deadline:
        candidate = og.PathGeometric(best)
        simplifier.reduceVertices(candidate)
        simplifier.partialShortcutPath(candidate)
        simplifier.collapseCloseVertices(candidate)
        if opts.bspline_steps:
            simplifier.smoothBSpline(candidate, opts.bspline_steps)
        rounds += 1
        if problem.path_cost(candidate) < problem.path_cost(best) and candidate.check():
            best = candidate
            recorder.take(best)
    return best, rounds


def plan_with(name: str, scenario: Scenario, budget_s: float, seed: int, **options: Any) -> PlanResult:
    """Plan with the OMPL planner ``name`` (a key of :data:`SPECS`)."""
    keep: dict[str, Any] = {}
    try:
        return _plan_with(name, scenario, budget_s, seed, keep, **options)
    finally:
        # BIT* keeps shared_ptr cycles through its graph; clearing the planner frees the
        # SpaceInformation (else nanobind reports "leaked instances" at interpreter exit).
        if "planner" in keep:
            try:
                keep["planner"].clear()
            except Exception:  # noqa: BLE001
                pass


def _plan_with(name: str, scenario: Scenario, budget_s: float, seed: int, keep: dict[str, Any],
               **options: Any) -> PlanResult:
    spec = SPECS[name]
    opts = spec.options.from_kwargs(options, name)
    ou.setLogLevel(_LOG_LEVELS[opts.log_level])
    ompl_seed, seed_applied = _seed(seed)
    stats: dict[str, Any] = {"ompl_planner": name, "seed": int(seed), "ompl_seed": ompl_seed,
                             "seed_applied": seed_applied, "budget_s": float(budget_s), "approximate": False,
                             "optimizing": spec.optimizing,
                             "options": {k: v for k, v in asdict(opts).items() if v is not None}}
    wall0, cpu0 = time.perf_counter(), time.process_time()
    try:
        problem = OmplProblem(scenario, World(scenario, backend=opts.collision_backend, motions=opts.motion_check),
                              coarse_steps=opts.test_coarse_steps, weights=opts.weights)
        obj = _objective(spec, problem)
        problem.pdef.setOptimizationObjective(obj)
        planner = keep["planner"] = spec.factory(problem.si)
        _configure(spec, planner, problem, opts)
        planner.setProblemDefinition(problem.pdef)
        planner.setup()
    except Exception as exc:  # noqa: BLE001 -- a setup failure is this planner's error, not the caller's
        return PlanResult(False, np.zeros((0, scenario.robot.dof)), time.perf_counter() - wall0,
                          time.process_time() - cpu0, 0, "error", f"OMPL setup failed: {exc}", stats)
    world = problem.world
    stats["valid_segment_length"] = problem.valid_segment_length
    stats["max_extent"] = float(problem.space.getMaximumExtent())

    first: dict[str, float] = {}
    recorder = Recorder(problem, wall0)
    t_start = time.perf_counter()
    deadline = t_start + float(budget_s)
    status = None
    stopped_by_samples = False
    try:
        if name in _ROADMAP_PLANNERS:
            status, stopped_by_samples = _solve_roadmap(planner, problem, obj, spec, deadline, opts.max_samples, first,
                                                        t_start, recorder)
        elif spec.optimizing and name not in _SHORTCUTTING and hasattr(planner, "bestCost"):
            status = _solve_polling(planner, problem, deadline, first, t_start, recorder, name in _IN_FLIGHT)
        else:  # OMPL's C++ timed condition: a Python one would call into the interpreter every iteration
            status = planner.solve(ob.timedPlannerTerminationCondition(max(0.0, deadline - time.perf_counter())))
    except Exception as exc:  # noqa: BLE001
        stats["solve_exception"] = f"{type(exc).__name__}: {exc}"
    solve_time = time.perf_counter() - t_start
    time_s = time.perf_counter() - wall0
    cpu_s = time.process_time() - cpu0
    checks = world.checks

    status_name = _status_name(status) if status is not None else "exception"
    exact = status is not None and problem.pdef.hasExactSolution()
    stats.update({
        "ompl_status": status_name, "solve_time_s": solve_time, "checker_errors": problem.counters.errors,
        "motion_checks": problem.counters.motions, "invalid_motions": problem.counters.invalid_motions,
        "stopped_by_max_samples": stopped_by_samples,
    })
    stats["approximate"] = bool(status is not None and not exact and problem.pdef.hasApproximateSolution())
    try:
        stats["graph_vertices"], stats["graph_edges"] = problem.graph_size(planner)
    except Exception as exc:  # noqa: BLE001
        stats["graph_error"] = str(exc)
    if hasattr(planner, "milestoneCount"):
        stats["milestones"] = int(planner.milestoneCount())
    if hasattr(planner, "numIterations"):
        stats["iterations"] = int(planner.numIterations())

    if not exact:
        reason = "approximate solution only" if stats["approximate"] else f"no exact solution ({status_name})"
        if stopped_by_samples:
            reason += f"; stopped at {stats.get('milestones')} milestones (max_samples={opts.max_samples})"
        if stats["checker_errors"]:
            reason += f"; {stats['checker_errors']} checker errors"
        return finalize(scenario, False, None, time_s, cpu_s, checks, stats, reason=reason,
                        progress=recorder.snapshots)

    path = problem.pdef.getSolutionPath()
    raw = problem.path_to_waypoints(path)
    checks_at_first = checks
    if not spec.optimizing or name in _SHORTCUTTING:  # the raw first path: the first point of its progress
        recorder.take(path)
    if name in _SHORTCUTTING:  # the shortcutting is its improvement after the first solution, like solve()'s
        stats["shortcut_start_s"] = time.perf_counter() - t_start
        best, stats["shortcut_rounds"] = _shortcut_rounds(problem, obj, path, deadline, opts, recorder)
        stats["solve_time_s"] = time.perf_counter() - t_start
        time_s, cpu_s, checks = time.perf_counter() - wall0, time.process_time() - cpu0, world.checks
        stats.update(simplified_cost=problem.path_cost(best), simplified=True, simplify_time_s=0.0, simplify_checks=0,
                     checker_errors=problem.counters.errors, raw_cost=problem.path_cost(path),
                     raw_waypoints=int(len(raw)),
                     raw_path=raw.tolist(), first_solution_time_s=solve_time, first_solution_checks=checks_at_first,
                     first_solution_cost=problem.path_cost(path), progress_snapshots=len(recorder.snapshots))
        if recorder.error:
            stats["progress_error"] = recorder.error
        return finalize(scenario, True, problem.path_to_waypoints(best), time_s, cpu_s, checks, stats,
                        progress=recorder.snapshots)
    stats["first_solution_time_s"] = first.get("time", solve_time)
    stats["first_solution_cost"] = first.get("cost", problem.path_cost(path))
    stats["first_solution_checks"] = first.get("checks", checks)  # hardware-neutral effort to the first solution
    if recorder.snapshots and spec.optimizing:  # judged by the benchmark for the first-solution quality
        stats["first_solution_waypoints"] = recorder.snapshots[0][1].tolist()
    stats["progress_snapshots"] = len(recorder.snapshots)
    if recorder.error:
        stats["progress_error"] = recorder.error
    stats["raw_cost"] = problem.path_cost(path)
    stats["raw_waypoints"] = int(len(raw))
    stats["raw_path"] = raw.tolist()  # judged by the benchmark (bench.metrics), outside this timed call

    waypoints = raw
    simplify_cap = float(opts.simplify_max_s) if opts.simplify_max_s is not None else float(budget_s)
    checks_before = world.checks
    t0 = time.perf_counter()
    try:
        simplifier = og.PathSimplifier(problem.si, problem.pdef.getGoal(), obj)
        simplifier.simplify(path, simplify_cap)
        simplified = problem.path_to_waypoints(path)
        stats["simplified_cost"] = problem.path_cost(path)
        stats["simplified_waypoints"] = int(len(simplified))
        if opts.simplify:
            waypoints = simplified
    except Exception as exc:  # noqa: BLE001 -- keep the raw path when the simplifier fails
        stats["simplify_error"] = f"{type(exc).__name__}: {exc}"
    stats["simplify_time_s"] = time.perf_counter() - t0
    stats["simplify_checks"] = world.checks - checks_before
    stats["simplified"] = bool(opts.simplify and "simplify_error" not in stats)
    stats["checker_errors"] = problem.counters.errors
    return finalize(scenario, True, waypoints, time_s, cpu_s, checks, stats, progress=recorder.snapshots)


def _entry(name: str):
    spec = SPECS[name]

    def plan(scenario: Scenario, budget_s: float, seed: int, **options: Any) -> PlanResult:
        return plan_with(name, scenario, budget_s, seed, **options)

    plan.__name__ = plan.__qualname__ = f"plan_{name}"
    plan.__doc__ = (f"OMPL {name} on a scenario (see :mod:`baselines.ompl_planners`; "
                    f"options: :class:`{spec.options.__name__}`).")
    declare(plan, name, spec.options, optimizing=spec.optimizing, deterministic=spec.deterministic)
    return plan


plan_prm = _entry("prm")
plan_prmstar = _entry("prmstar")
plan_rrt = _entry("rrt")
plan_rrtconnect = _entry("rrtconnect")
plan_rrtstar = _entry("rrtstar")
plan_informedrrtstar = _entry("informedrrtstar")
plan_bitstar = _entry("bitstar")
plan_kpiece1 = _entry("kpiece1")
plan_fmt = _entry("fmt")
plan_sorrtstar = _entry("sorrtstar")
plan_aorrtc = _entry("aorrtc")
plan_bkpiece1 = _entry("bkpiece1")
plan_lbkpiece1 = _entry("lbkpiece1")
plan_bfmt = _entry("bfmt")
plan_rrtconnect_shortcut = _entry("rrtconnect_shortcut")


def plot_extras(ax, scenario: Scenario, result: PlanResult) -> None:
    """``wsplan plan --plot`` layer: the raw (unsimplified) OMPL path of key point 0 and of the tip, dashed."""
    raw = result.stats.get("raw_path")
    if not raw or not result.stats.get("simplified"):
        return
    from scenarios import PlanarChain

    chain = PlanarChain(scenario.robot)
    P = chain.keypoints(chain.densify(np.asarray(raw, dtype=float)))
    for k, label in ((0, "raw path (base)"), (-1, "raw path (tip)")):
        ax.plot(P[:, k, 0], P[:, k, 1], "--", color="0.4", lw=0.8, alpha=0.8, label=label if k == 0 else None)
