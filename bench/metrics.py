"""One benchmark run -> one metrics row, computed by the shared judge for every planner alike.

The row holds exactly the DESIGN.md "Metrics" columns (:data:`METRIC_COLUMNS`) plus the
planner's scalar stats flattened as ``stat_<name>``.  A planner's claim of success is never
trusted: the returned waypoints are judged again with :func:`scenarios.validate_path`, and the
path metrics come from :func:`scenarios.path_metrics`.

Optimizing planners (PRM*, RRT*, BIT*, or any planner whose stats carry
``first_solution_time_s``) keep planning after their first solution, so their wall time is the
budget.  To compare like with like, ``time_s`` of a solved run of such a planner is the time to
its first solution *as seen from outside*: the measured wall time of the call minus the time the
planner says it spent in ``solve()`` after its first solution (``solve_time_s -
first_solution_time_s``), so setup costs count the same for every planner.  The judge's verdict
inside the call (``scenarios.finalize``, which every planner calls last; ``judge_s`` and
``judge_cpu_s`` in its stats) is the referee's work, not the planner's, and is taken off
``time_s`` and ``cpu_s`` of every run, by at most what the same judgement takes here.  The whole
call is kept as ``stat_call_time_s``.
``quality`` is the quality of the final path (end of the budget);
``stat_first_solution_quality`` is that of the first solution, computed by the judge from the
stats ``first_solution_waypoints`` (judged; empty when invalid or not reported — OMPL's RRT* and
BIT* hand their paths over only when ``solve()`` returns; the OMPL planners now take their first
snapshot for it).
``progress`` is the run's anytime record, ``[t_s, quality]`` points judged here from the
planner's path snapshots (:func:`judged_progress`), after the timed call; its
last point is the returned path at ``time of the call - judge's time``.
"""

from __future__ import annotations

import math
import re
import time
from typing import Any

import numpy as np

from scenarios import PlanResult, Scenario, World, lower_bound, path_metrics, sweep_length, validate_path
from scenarios.io import dumps_json, jsonable  # a non-finite number is None (null), as in every file
from scenarios.status import NO_RESULT_STATUSES

METRIC_COLUMNS: tuple[str, ...] = (
    "scenario", "planner", "seed", "budget_s", "solved", "valid", "certified", "status", "time_s", "cpu_s",
    "collision_checks", "waypoints", "sweep_length", "lower_bound", "quality", "cspace_length", "min_clearance",
    "peak_rss_mb", "rss_increase_mb",
)
PATH_COLUMNS = ("sweep_length", "cspace_length", "min_clearance")
MAX_STAT_STRING = 64  # longer strings are not "scalars" worth a column


def stat_name(name: str) -> str:
    """``stat_<name>`` with the name lower-cased to ``[a-z0-9_]`` (safe as a CSV and SQL column)."""
    return "stat_" + re.sub(r"[^a-z0-9_]+", "_", str(name).lower()).strip("_")


def flatten_stats(stats: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Scalars of a (nested) stats dict as ``{"stat_a_b": value}``; lists, arrays and long strings are dropped."""
    out: dict[str, Any] = {}
    for key, value in stats.items():
        name = f"{prefix}_{key}" if prefix else str(key)
        if isinstance(value, dict):
            out.update(flatten_stats(value, name))
            continue
        if isinstance(value, np.generic):
            value = value.item()
        if isinstance(value, bool) or isinstance(value, int):
            out[stat_name(name)] = value
        elif isinstance(value, float):
            out[stat_name(name)] = jsonable(value)
        elif isinstance(value, str) and len(value) <= MAX_STAT_STRING:
            out[stat_name(name)] = value
    return out


def base_row(scenario_name: str, planner: str, seed: int, budget_s: float) -> dict[str, Any]:
    """A row with every metric column present (NaN/None where nothing was measured)."""
    row: dict[str, Any] = {c: None for c in METRIC_COLUMNS}
    row.update(scenario=scenario_name, planner=planner, seed=int(seed), budget_s=float(budget_s), solved=False,
               valid=False, progress=[])
    return row


def failure_row(scenario_name: str, planner: str, seed: int, budget_s: float, status: str, reason: str,
                time_s: float | None = None) -> dict[str, Any]:
    """The row of a run that produced no result (timeout, crash, or an error before planning)."""
    assert status in NO_RESULT_STATUSES, status
    row = base_row(scenario_name, planner, seed, budget_s)
    row.update(status=status, time_s=time_s, reason=reason)
    return row


def _number(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.number)):
        return None
    f = float(v)
    return f if math.isfinite(f) else None


def judged_quality(scenario: Scenario, waypoints, lb: float, world: World, verdict=None) -> float | None:
    """Quality of a further path a planner reports (its first solution, its raw unsimplified path),
    judged like any path (``verdict``: its judgement, if already made): None if absent or invalid."""
    if waypoints is None or not (lb > 0 and math.isfinite(lb)):
        return None
    if not (verdict or validate_path(scenario, waypoints, world)).valid:
        return None
    return sweep_length(scenario, waypoints, world) / lb


def judged_progress(scenario: Scenario, snapshots, end_s: float, final_quality: float | None, lb: float,
                    world: World) -> tuple[list[list[float]], dict[str, Any]]:
    """The ``[t_s, quality]`` points of a run from its planner's snapshots, and what judging them found.

    ``end_s``: when the returned path was in the caller's hands (the call's time, less the
    judge's); ``final_quality``: the returned path's judged quality (None: unsolved, no points).
    A snapshot is judged only when its quality beats the best so far (certifying a path that
    would not count is wasted time); a rejected one is counted, not used.  A point better than
    the returned path is raised to the returned path's quality: a planner is credited with no
    quality it did not hand over (the planner's own metric can disagree with the judge's), and
    the points stay non-increasing.  The returned info: ``progress_rejected`` (snapshots the
    judge rejected), ``progress_raised`` (points raised so), ``progress_judge_s`` (time spent).

    Examples
    --------
    >>> import numpy as np
    >>> from scenarios import Robot, Scenario
    >>> s = Scenario("open", (0, 0, 4, 2), [], Robot((0.5, 0.5), 0.2), np.r_[0.5, 1, 0, 0], np.r_[2.5, 1, 0, 0])
    >>> detour = np.array([s.start, [1.5, 1.5, 0, 0], s.goal])
    >>> points, info = judged_progress(s, [(0.1, detour), (0.2, np.array([s.start, s.goal]))], 0.3, 1.0, 6.0,
    ...                                World(s))
    >>> [[t, round(q, 3)] for t, q in points], info["progress_rejected"]
    ([[0.1, 1.118], [0.2, 1.0], [0.3, 1.0]], 0)
    """
    t0 = time.perf_counter()
    info: dict[str, Any] = {"progress_rejected": 0, "progress_raised": 0}
    points: list[list[float]] = []
    if final_quality is None or not math.isfinite(final_quality) or not (lb > 0 and math.isfinite(lb)):
        info["progress_judge_s"] = 0.0
        return points, info
    best = math.inf
    for t, W in sorted(snapshots or [], key=lambda s: float(s[0])):
        try:
            W = np.asarray(W, dtype=float)
            if W.ndim != 2 or W.shape[1] != scenario.robot.dof or len(W) < 2:
                raise ValueError(f"not a path of {scenario.robot.dof}-dof waypoints")
            q = sweep_length(scenario, W, world) / lb
            if not q < best:
                continue
            valid = validate_path(scenario, W, world).valid
        except Exception:  # noqa: BLE001 -- a snapshot the judge cannot read is one it rejects
            valid = False
        if not valid:
            info["progress_rejected"] += 1
            continue
        best = q
        points.append([min(max(0.0, float(t)), end_s), q])
    raised = [[t, max(q, final_quality)] for t, q in points]
    info["progress_raised"] = sum(q < final_quality for _, q in points)
    kept: list[list[float]] = []
    for t, q in raised:  # one point per improvement: raising can make neighbours equal
        if not kept or q < kept[-1][1]:
            kept.append([t, q])
    kept.append([max(end_s, kept[-1][0] if kept else 0.0), float(final_quality)])
    info["progress_judge_s"] = time.perf_counter() - t0
    return kept, info


_LOWER_BOUNDS: dict[bytes, float] = {}  # by scenario content; a warm worker fills it before it forks a run


def scenario_lower_bound(scenario: Scenario) -> float:
    """:func:`scenarios.lower_bound`, remembered in this process per scenario (by its JSON's SHA-256):
    a warm worker computes it once per scenario before forking, and its runs inherit it."""
    import hashlib

    key = hashlib.sha256(dumps_json(scenario.to_json()).encode("utf-8")).digest()
    if key not in _LOWER_BOUNDS:
        _LOWER_BOUNDS[key] = lower_bound(scenario)
    return _LOWER_BOUNDS[key]


def measure(scenario: Scenario, planner: str, seed: int, budget_s: float, result: PlanResult, call_wall_s: float,
            call_cpu_s: float, peak_rss_mb: float, rss_increase_mb: float | None = None) -> dict[str, Any]:
    """The metrics row of a run whose planner returned ``result`` (judged here, not trusted).

    ``peak_rss_mb`` is the process's peak resident set, ``rss_increase_mb`` the call's own peak above
    the resident set at its start (None: not measured)."""
    row = base_row(scenario.name, planner, seed, budget_s)
    stats = dict(result.stats or {})
    W = np.asarray(result.waypoints, dtype=float) if result.waypoints is not None else np.zeros((0, scenario.robot.dof))
    # "invalid_path" from finalize is a claim too: the judge here decides (the same one, but re-run).
    claimed = bool(result.solved) or result.status in ("ok", "invalid_path")
    wall0, cpu0 = time.perf_counter(), time.process_time()
    world = World(scenario)  # built and used as finalize builds and uses its own
    verdict = validate_path(scenario, W, world) if claimed and W.size else None
    # finalize's verdict is taken off the call, but never more than this same judgement took here:
    # a planner's stats cannot buy it time
    judged = (time.perf_counter() - wall0, time.process_time() - cpu0) if verdict is not None else (0.0, 0.0)
    judge_s, judge_cpu_s = (min(_number(stats.get(key)) or 0.0, own)
                            for key, own in zip(("judge_s", "judge_cpu_s"), judged))
    lb = scenario_lower_bound(scenario)
    row.update(time_s=max(0.0, call_wall_s - judge_s), cpu_s=max(0.0, call_cpu_s - judge_cpu_s),
               collision_checks=int(result.collision_checks),
               waypoints=int(len(W)) if W.ndim == 2 else 0, lower_bound=jsonable(lb),
               peak_rss_mb=peak_rss_mb, rss_increase_mb=rss_increase_mb, reason=result.reason or "")
    if claimed:
        if verdict is not None and verdict.valid:
            m = path_metrics(scenario, W, world)
            row.update(solved=True, valid=True, certified=True, status="ok", reason="")
            row.update({k: jsonable(m[k]) for k in PATH_COLUMNS})
            row["quality"] = jsonable(m["quality"])
        else:
            row.update(status="invalid_path", certified=False, reason=verdict.reason if verdict else "no waypoints")
    else:
        row["status"] = result.status if result.status in ("no_solution",) + NO_RESULT_STATUSES else "no_solution"

    fst = _number(stats.get("first_solution_time_s"))
    row["stat_call_time_s"] = call_wall_s
    if fst is not None and row["solved"]:
        # first_solution_time_s counts from the start of solve(), like solve_time_s; subtracting
        # only the solve time after the first solution keeps setup in time_s, as for every planner
        solve_s = _number(stats.get("solve_time_s"))
        after_first = max(0.0, (solve_s if solve_s is not None else float(result.time_s)) - fst)
        row["time_s"] = max(0.0, call_wall_s - judge_s - after_first)
        row["stat_first_solution_quality"] = judged_quality(scenario, stats.get("first_solution_waypoints"), lb, world)
    if row["solved"] and stats.get("raw_path") is not None:  # OMPL: the path before simplification
        raw_verdict = validate_path(scenario, stats["raw_path"], world)
        row["stat_raw_valid"] = raw_verdict.valid
        if not raw_verdict.valid:
            row["stat_raw_reason"] = raw_verdict.reason
        row["stat_raw_quality"] = judged_quality(scenario, stats["raw_path"], lb, world, raw_verdict)
    stats.pop("first_solution_waypoints", None)
    end_s = max(0.0, call_wall_s - judge_s)  # when the returned path was in the caller's hands
    row["progress"], info = judged_progress(scenario, result.progress, end_s, row["quality"] if row["solved"] else None,
                                            lb, world)
    row.update({stat_name(k): v for k, v in info.items()})
    for k, v in flatten_stats(stats).items():
        row.setdefault(k, v)
    return row


# ----------------------------------------------------------------------------- intervals over instances


BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0  # every interval of a report is drawn with this seed: the same runs give the same report


def wilson_interval(successes: int, trials: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a success rate (95% by default; ``scipy.stats.binomtest``); ``(nan, nan)``
    for no trials.  Unlike the normal approximation it stays inside [0, 1] and is not empty at 0/n or n/n.
    """
    if trials <= 0:
        return math.nan, math.nan
    from scipy.stats import binomtest

    ci = binomtest(int(successes), int(trials)).proportion_ci(confidence_level=level, method="wilson")
    return float(ci.low), float(ci.high)


def _percentile_interval(samples: np.ndarray, level: float) -> tuple[float, float]:
    tail = 100 * (1 - level) / 2
    lo, hi = np.percentile(samples, [tail, 100 - tail], method="nearest")  # no interpolation: samples may be inf
    return float(lo), float(hi)


def bootstrap_median_interval(values, seed: int = BOOTSTRAP_SEED, resamples: int = BOOTSTRAP_RESAMPLES,
                              level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap interval of the median of the finite ``values`` (``scipy.stats.bootstrap``);
    the same seed gives the same interval; all values equal: that value at both ends."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if not len(x):
        return math.nan, math.nan
    if np.all(x == x[0]):  # scipy refuses a degenerate sample; every resample's median is that value
        return float(x[0]), float(x[0])
    from scipy.stats import bootstrap

    res = bootstrap((x,), np.median, n_resamples=resamples, confidence_level=level, method="percentile",
                    vectorized=True, axis=-1, rng=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def bootstrap_ratio_interval(numerator, denominator, seed: int = BOOTSTRAP_SEED,
                             resamples: int = BOOTSTRAP_RESAMPLES, level: float = 0.95) -> tuple[float, float, float]:
    """Ratio of medians ``median(numerator) / median(denominator)`` of paired values (one pair per
    instance) and its percentile bootstrap interval, resampling instances with their pairs.

    By hand, not ``scipy.stats.bootstrap``: a zero median denominator makes resampled ratios
    infinite, which scipy's interpolated percentiles turn into NaN."""
    a, b = np.asarray(numerator, dtype=float), np.asarray(denominator, dtype=float)
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep], b[keep]
    if not len(a):
        return math.nan, math.nan, math.nan
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(a), (resamples, len(a)))
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero median denominator: an unbounded ratio (inf)
        ratio = float(np.divide(np.median(a), np.median(b)))
        ratios = np.divide(np.median(a[idx], axis=1), np.median(b[idx], axis=1))
    ratios = np.where(np.isnan(ratios), np.inf, ratios)  # 0 / 0: no bound either
    lo, hi = _percentile_interval(ratios, level)
    return ratio, lo, hi


__all__ = ["wilson_interval", "bootstrap_median_interval", "bootstrap_ratio_interval", "METRIC_COLUMNS", "measure",
           "failure_row", "base_row", "judged_progress", "flatten_stats", "stat_name", "judged_quality"]
