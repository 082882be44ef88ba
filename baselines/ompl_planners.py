"""OMPL's geometric planners behind the project's one interface ``plan(scenario, budget_s, seed, **options)``.

Run the way OMPL's own benchmark runs them:

* **Seeding.** ``ompl.util.RNG.setSeed`` is process-global and takes effect only once, before
  any RNG exists; so a reproducible run is one ``plan()`` call in a fresh process (the bench
  runner and ``wsplan plan`` do that).  A second call in the same process still plans, with
  ``stats["seed_applied"] = False``.  OMPL rejects seed 0, so OMPL gets ``seed + 1``.
  PRM and PRM* build their roadmap while a second thread searches it, so only the
  single-threaded planners (RRT, RRTConnect, RRT*, ...) are bit-for-bit reproducible.
* **Termination.** Non-optimizing planners (PRM, RRT, RRTConnect, KPIECE1, FMT) stop at
  their first exact solution (PRM via an objective whose cost threshold any path meets);
  optimizing ones (PRM*, RRT*, Informed RRT*, BIT*) use the whole budget and the time and cost
  of their first solution are recorded (polling ``bestCost()``; PRM* has no such binding and
  runs in two phases: until its first solution, then on with the same roadmap).
  Approximate solutions never count.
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
    "kpiece1": PlannerSpec("kpiece1", og.KPIECE1, TreeOptions, False, True),
    "fmt": PlannerSpec("fmt", og.FMT, FMTOptions, False, True),
}

_NEEDS_REJECTION_SAMPLING = ("bitstar", "informedrrtstar")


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
    if spec.name == "kpiece1":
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
    # Non-optimizing: any path satisfies the objective, so PRM stops at its first solution.
    # Optimizing: nothing beats cost 0, so they run to the budget.
    obj.setCostThreshold(obj.infiniteCost() if not spec.optimizing else ob.Cost(0.0))
    return obj


# PRM and PRM* search their roadmap in a second thread that also evaluates the termination
# condition.  solve() does not release the GIL, so a Python condition deadlocks at the final
# join (measured: 5 of 6 runs hung).  They get OMPL's C++ timed condition instead, in slices
# when a sample budget has to be watched between slices.
_ROADMAP_PLANNERS = ("prm", "prmstar")
_SLICE_S = 0.02


def _solve_roadmap(planner, problem: OmplProblem, obj, spec: PlannerSpec, deadline: float, max_samples: int | None,
                   first: dict[str, float], t_start: float):
    """Run PRM/PRM* to the deadline (roadmap kept across solve calls); returns (status, stopped_by_samples)."""
    status = None
    if spec.optimizing:  # phase 1 runs to the first solution: any path satisfies the threshold
        obj.setCostThreshold(obj.infiniteCost())
    while True:
        remaining = deadline - time.perf_counter()
        if remaining <= 0:
            break
        if max_samples is not None and planner.milestoneCount() >= max_samples:
            return status, True
        step = min(remaining, _SLICE_S) if max_samples is not None else remaining
        status = planner.solve(ob.timedPlannerTerminationCondition(step))
        if problem.pdef.hasExactSolution():
            if "time" not in first:
                first["time"] = time.perf_counter() - t_start
                first["checks"] = problem.world.checks
                first_path = problem.pdef.getSolutionPath()
                first["cost"] = problem.path_cost(first_path)
                if spec.optimizing:  # the runner judges it for the first-solution quality
                    first["waypoints"] = problem.path_to_waypoints(first_path).tolist()
            if not spec.optimizing:
                break
            obj.setCostThreshold(ob.Cost(0.0))  # phase 2: improve until the deadline
    return status, False


def _python_ptc(planner, problem: OmplProblem, spec: PlannerSpec, deadline: float, first: dict[str, float],
                t_start: float) -> ob.PlannerTerminationCondition:
    """Termination at the deadline; optimizing planners' first solution is noted by polling bestCost().

    A planner that needs no polling gets OMPL's C++ timed condition: a Python condition is a
    callback into the interpreter on every iteration, a cost the planner would not pay natively.
    """
    polls_best_cost = spec.optimizing and hasattr(planner, "bestCost")
    if not polls_best_cost:
        return ob.timedPlannerTerminationCondition(max(0.0, deadline - time.perf_counter()))

    def should_stop() -> bool:
        try:
            now = time.perf_counter()
            if polls_best_cost and "time" not in first:
                c = planner.bestCost().value()
                if math.isfinite(c):
                    first["time"], first["cost"], first["checks"] = now - t_start, c, problem.world.checks
            return now >= deadline
        except Exception:  # noqa: BLE001 -- an exception escaping into C++ can kill the process
            problem.counters.errors += 1
            return True

    return ob.PlannerTerminationCondition(should_stop)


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
    t_start = time.perf_counter()
    deadline = t_start + float(budget_s)
    status = None
    stopped_by_samples = False
    try:
        if name in _ROADMAP_PLANNERS:
            status, stopped_by_samples = _solve_roadmap(planner, problem, obj, spec, deadline, opts.max_samples, first,
                                                        t_start)
        else:
            status = planner.solve(_python_ptc(planner, problem, spec, deadline, first, t_start))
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
        return finalize(scenario, False, None, time_s, cpu_s, checks, stats, reason=reason)

    path = problem.pdef.getSolutionPath()
    raw = problem.path_to_waypoints(path)
    stats["first_solution_time_s"] = first.get("time", solve_time)
    stats["first_solution_cost"] = first.get("cost", problem.path_cost(path))
    stats["first_solution_checks"] = first.get("checks", checks)  # hardware-neutral effort to the first solution
    if "waypoints" in first:  # PRM* only: RRT*/BIT* hand their paths to OMPL only when solve() returns
        stats["first_solution_waypoints"] = first["waypoints"]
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
    return finalize(scenario, True, waypoints, time_s, cpu_s, checks, stats)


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
