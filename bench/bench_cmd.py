"""``wsplan bench``, ``wsplan report`` and ``wsplan compare``.

A suite is a bundled suite name (``scenarios/suites/<name>/``) or any folder of scenario files
and ``*.family.json`` family files; families are expanded to one instance per seed, and the
seeds no instance could be built for are listed in ``DIR/families.json`` and the report.
The scenario files (and instances) are copied into ``DIR/scenarios/`` so a results folder is self-contained;
a resumed benchmark refuses a scenario whose file changed since.  ``--family-count N`` runs only the
first N seeds of each family, so that costly planners can run on fewer instances of the same folder
than the others (their rows pair up by instance).  Without ``--resume`` an
existing ``runs.jsonl`` is moved aside to ``runs.jsonl.old`` (its archive ``runs.jsonl.gz``, written by
``wsplan report --archive-runs``, to ``runs.jsonl.old.gz``) and the benchmark starts afresh.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
from pathlib import Path

from .cli import UsageError
from .worker import DEFAULT_ISOLATION, ISOLATIONS  # standard library only, unlike bench.runner

# bench.runner is imported by the commands, not here: it costs half of `wsplan --help`'s start-up

NARROW_TAG = "narrow_passage"
DERIVED_DIRS = ("paths", "gallery", "ompl", "scenarios", "families")


def expand_suite(name_or_dir: str):
    """A bundled suite name or any folder: its scenario files, and its family files expanded."""
    from scenarios import ScenarioError
    from scenarios.suites import expand_suite as shared

    try:
        return shared(name_or_dir)
    except ScenarioError as exc:
        if exc.field:  # a bad scenario or family file: its own one-line message
            raise
        raise UsageError(f"--suite: {exc}") from None


def select(suite, patterns: str | None):
    """The suite's plain scenarios and families whose name matches one of the comma-separated shell
    patterns (``fnmatch``; a family instance goes with its family), or the whole suite for None.

    A pattern that matches nothing is a usage error: a typo must not silently run less."""
    import fnmatch

    from scenarios.suites import Suite

    if patterns is None:
        return suite
    wanted = [p.strip() for p in patterns.split(",") if p.strip()]
    if not wanted:
        raise UsageError("--only: empty list")
    names = {e.family or e.scenario.name for e in suite.entries} | {f.name for f in suite.families}
    for pattern in wanted:
        if not fnmatch.filter(sorted(names), pattern):
            raise UsageError(f"--only: {pattern!r} matches no scenario or family of the suite")

    def kept(name: str) -> bool:
        return any(fnmatch.fnmatchcase(name, p) for p in wanted)

    return Suite(entries=[e for e in suite.entries if kept(e.family or e.scenario.name)],
                 families=[f for f in suite.families if kept(f.name)],
                 skipped=[sk for sk in suite.skipped if kept(sk.family)])


def split_planners(spec: str) -> list[str]:
    """``--planners`` split at its commas, but not at those inside a variant's JSON value.

    >>> split_planners('wsplan,rrt+weights=[1, 2],prm+max_samples=4000')
    ['wsplan', 'rrt+weights=[1, 2]', 'prm+max_samples=4000']
    """
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(spec):
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == "," and depth <= 0:
            parts.append(spec[start:i])
            start = i + 1
    return parts + [spec[start:]]


def resolve_planners(spec: str) -> tuple[list[str], dict[str, str]]:
    """Planner names to run, and those of ``all`` that failed to load (name -> reason)."""
    from scenarios import get_planner, planner_names

    from .plan_cmd import load_planner
    from .runner import ROOT

    if str(ROOT) not in sys.path:  # the workers run with the repository root on PYTHONPATH: look names up alike
        sys.path.append(str(ROOT))
    if spec.strip() == "all":
        names, failed = [], {}
        for name in planner_names():
            try:
                get_planner(name)
                names.append(name)
            except Exception as exc:  # noqa: BLE001 - a planner that cannot load is reported, not fatal
                failed[name] = f"{type(exc).__name__}: {exc}"
        if not names:
            reasons = "; ".join(f"{k}: {v}" for k, v in failed.items())
            raise UsageError(f"--planners all: no planner could be loaded ({reasons})")
        return names, failed
    names = [n.strip() for n in split_planners(spec) if n.strip()]
    if not names:
        raise UsageError("--planners: empty list")
    for name in names:  # a variant's options are checked against the planner's declaration here
        try:
            load_planner(name)
        except UsageError as exc:
            raise UsageError(f"--planners: {exc}") from None
        except Exception as exc:  # noqa: BLE001 - e.g. a planner module that fails on import
            raise UsageError(f"--planners: cannot load planner {name!r}: {exc}") from None
    return list(dict.fromkeys(names)), {}


def _positive(kind, what: str, zero: bool = False):
    """An argparse type: a finite number of ``kind`` > 0 (>= 0 with ``zero``); nan and inf are refused."""
    def parse(text: str):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what} must be a {kind.__name__}, got {text!r}") from None
        if not (math.isfinite(v) and (v >= 0 if zero else v > 0)):
            raise argparse.ArgumentTypeError(f"{what} must be a finite number {'>= 0' if zero else '> 0'}, got {text}")
        return v

    return parse


def _load_scenarios(suite, out: Path, resume: bool) -> list[tuple]:
    """Check every scenario of the (expanded) suite before anything in ``out`` is touched.

    Returns ``(scenario, file bytes, copy path)`` triples; the copies are written by
    :func:`_write_copies` once every input has been found good.
    """
    loaded, seen = [], {}
    for entry in suite.entries:
        s = entry.scenario
        if s.name in seen:
            raise UsageError(f"{entry.source}: name: scenario name {s.name!r} is also used by {seen[s.name]}")
        seen[s.name] = entry.source
        copy = out / "scenarios" / f"{s.name}.json"
        if resume and copy.exists() and copy.read_bytes() != entry.data:
            raise UsageError(f"{entry.source}: scenario {s.name!r} differs from the one the runs in {out} used; "
                             "use another --out or drop --resume")
        loaded.append((s, entry.data, copy))
    return loaded


def _write_families(suite, out: Path) -> None:
    """DIR/families.json: each family's definition, its instances and its skipped seeds (with reasons),
    read by the report to group runs by family and to list what could not be generated."""
    import json

    from scenarios import atomic_write_text

    from .report import FAMILIES_FILE

    index = {}
    for fam in suite.families:
        index[fam.name] = {
            "generator": fam.generator, "params": fam.params, "seeds": {"first": fam.first_seed, "count": fam.count},
            "tags": list(fam.tags), "description": fam.description, "file": fam.source,
            "instances": {e.scenario.name: e.seed for e in suite.entries if e.family == fam.name},
            "skipped": [sk.to_json() for sk in suite.skipped if sk.family == fam.name],
        }
    if index or (out / FAMILIES_FILE).exists():
        atomic_write_text(out / FAMILIES_FILE, json.dumps(index, indent=1) + "\n")


def _write_copies(loaded: list[tuple]) -> list[tuple]:
    """Copy every scenario into DIR/scenarios/<name>.json; returns (scenario, copy) pairs."""
    import scenarios

    for _, data, copy in loaded:
        scenarios.atomic_write_bytes(copy, data)
    return [(s, copy.resolve()) for s, _, copy in loaded]


def _to_run(suite, loaded: list[tuple], family_count: int | None) -> list[tuple]:
    """The (scenario, copy) pairs to run: all of them, or with ``--family-count N`` the plain scenarios
    and each family's instances of its first N seeds (a skipped seed counts: the seeds are the same for
    every call, so runs of two calls pair up by instance)."""
    if family_count is None:
        return loaded
    first_seed = {f.name: f.first_seed for f in suite.families}
    keep = {e.scenario.name for e in suite.entries if not e.family or e.seed < first_seed[e.family] + family_count}
    return [(s, copy) for s, copy in loaded if s.name in keep]


def _budget_for(args, scenario) -> float:
    return args.narrow_budget if args.narrow_budget and NARROW_TAG in scenario.tags else args.budget


def _check_resumed_budgets(args, out: Path, scenarios: list) -> None:
    """A resumed benchmark must give each scenario the budget its recorded runs had: the report pools
    a scenario's runs, and runs at two budgets do not pool."""
    from .runner import RUNS_FILE, load_runs

    recorded: dict[str, set[float]] = {}
    for row in load_runs(out / RUNS_FILE):
        recorded.setdefault(row["scenario"], set()).add(round(float(row["budget_s"]), 6))
    for s in scenarios:
        budget = round(float(_budget_for(args, s)), 6)
        if recorded.get(s.name, {budget}) != {budget}:
            had = ", ".join(f"{b:g}" for b in sorted(recorded[s.name]))
            raise UsageError(f"--resume: {out / RUNS_FILE} has runs of {s.name} at a budget of {had} s, this call "
                             f"gives it {budget:g} s; use the same --budget/--narrow-budget, or another --out")


def cmd_bench(args) -> int:
    from scenarios import check_output_folder

    from .report import DEFAULT_REFERENCE

    suite = select(expand_suite(args.suite), args.only)
    suite_name = Path(args.suite).name if Path(args.suite).is_dir() else args.suite
    out = Path(args.out or Path("results") / suite_name)
    planners, unavailable = resolve_planners(args.planners)
    if args.reference is not None and args.reference not in planners:
        raise UsageError(f"--reference {args.reference!r} is not among the planners run ({', '.join(planners)})")
    args.reference = args.reference or DEFAULT_REFERENCE
    check_output_folder(out, "--out", create=False)
    checked = _load_scenarios(suite, out, args.resume)  # bad input stops here, before out is touched
    if args.resume:
        _check_resumed_budgets(args, out, [s for s, _, _ in checked])
    if not args.cluster:
        return _bench(args, suite, suite_name, out, planners, unavailable, checked, None)
    from .cluster import Cluster

    cluster = Cluster(args.cluster)  # a scheduler that does not answer stops here too
    try:
        return _bench(args, suite, suite_name, out, planners, unavailable, checked, cluster)
    finally:
        cluster.close()


def _bench(args, suite, suite_name, out, planners, unavailable, checked, cluster) -> int:
    from scenarios import check_output_folder

    from .report import write_environment, write_report
    from .runner import RUNS_FILE, Job, RunnerOptions, WorkerStartError, archive_path, available_cores, run_benchmark

    for name, why in unavailable.items():
        print(f"wsplan bench: planner {name} not run: {why}", file=sys.stderr)
    if not args.resume:
        runs_file = out / RUNS_FILE
        for runs, old in ((runs_file, RUNS_FILE + ".old"), (archive_path(runs_file), RUNS_FILE + ".old.gz")):
            if runs.exists():
                runs.replace(out / old)
                print(f"wsplan bench: previous {runs} moved to {old} (use --resume to continue it)", file=sys.stderr)
        for d in DERIVED_DIRS:
            shutil.rmtree(out / d, ignore_errors=True)
    check_output_folder(out, "--out")
    loaded = _write_copies(checked)
    _write_families(suite, out)
    for skip in suite.skipped:
        print(f"wsplan bench: family {skip.family} seed {skip.seed} skipped: {skip.reason}", file=sys.stderr)
    seeds = list(range(1, args.seeds + 1))
    jobs = [Job(s.name, str(copy), p, seed, _budget_for(args, s))
            for s, copy in _to_run(suite, loaded, args.family_count) for p in planners for seed in seeds]
    grace = RunnerOptions.grace_s if args.grace is None else args.grace
    opts = RunnerOptions(jobs=args.jobs, grace_s=grace, shuffle_seed=args.shuffle_seed,
                         progress=False if args.quiet else None, isolation=args.isolation,
                         memory_limit_mb=args.memory_limit)
    suite_files = [e.source for e in suite.entries if not e.family] + [f.source for f in suite.families]
    own_core = len(available_cores()) >= args.jobs  # more jobs than cores: runs share cores
    if not own_core and not cluster:
        print(f"wsplan bench: --jobs {args.jobs} > {len(available_cores())} cores: runs share cores, so their times "
              "are not those of a run alone", file=sys.stderr)
    write_environment(out, {"suite": suite_name, "suite_files": suite_files, "planners": planners,
                            "unavailable_planners": unavailable, "seeds": seeds, "budget_s": args.budget,
                            "narrow_budget_s": args.narrow_budget, "jobs": args.jobs, "grace_s": grace,
                            "shuffle_seed": args.shuffle_seed, "resume": args.resume,
                            "family_count": args.family_count, "isolation": args.isolation,
                            "memory_limit_mb": args.memory_limit,
                            "pinned": opts.pin and hasattr(os, "sched_setaffinity") and (own_core or bool(cluster)),
                            **(cluster.describe() if cluster else {})})
    try:
        stats = cluster.run(jobs, out, opts) if cluster else run_benchmark(jobs, out, opts)
    except WorkerStartError as exc:  # the finished runs are kept: --resume (or --isolation spawn) continues
        print(f"wsplan bench: {exc}", file=sys.stderr)
        return 1
    write_report(out, reference=args.reference, plots=not args.no_plots)
    msg = (f"wsplan bench: {stats.finished} runs done ({stats.failed} failed), {stats.skipped} already in "
           f"{out / RUNS_FILE}; report: {out / 'report.md'}")
    print(msg, file=sys.stderr)
    for lost in stats.lost:
        print(f"wsplan bench: lost (its workers kept dying; not recorded, run again with --resume): {lost}",
              file=sys.stderr)
    if stats.interrupted:
        left = stats.total - stats.skipped - stats.finished
        print(f"wsplan bench: interrupted with {left} runs left; finished runs are kept, continue with --resume",
              file=sys.stderr)
        return 130
    return 1 if stats.lost else 0


def cmd_report(args) -> int:
    from .progress import DEFAULT_THRESHOLDS, parse_thresholds
    from .report import DEFAULT_REFERENCE, write_report
    from .runner import RUNS_FILE, archive_runs, has_runs, load_runs

    out = Path(args.dir)
    try:
        thresholds = parse_thresholds(args.quality) if args.quality is not None else DEFAULT_THRESHOLDS
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if not has_runs(out / RUNS_FILE):
        raise UsageError(f"{out}: no {RUNS_FILE} here (is it a `wsplan bench` output folder?)")
    if args.reference is not None:
        planners = sorted({row.get("planner", "") for row in load_runs(out / RUNS_FILE)})
        if args.reference not in planners:
            raise UsageError(f"{out}: --reference {args.reference!r} has no runs here "
                             f"(planners: {', '.join(planners)})")
    res = write_report(out, reference=args.reference or DEFAULT_REFERENCE, plots=not args.no_plots,
                       thresholds=thresholds)
    print(f"wsplan report: {res['runs']} runs -> {out / 'report.md'}", file=sys.stderr)
    if args.archive_runs:
        print(f"wsplan report: {archive_runs(out / RUNS_FILE)} runs -> {out / (RUNS_FILE + '.gz')}", file=sys.stderr)
    return 0


def cmd_compare(args) -> int:
    from .compare import Thresholds, compare_dirs
    from .runner import RUNS_FILE, has_runs

    for d in (args.old, args.new):
        if not has_runs(Path(d) / RUNS_FILE):
            raise UsageError(f"{d}: no {RUNS_FILE} here (is it a `wsplan bench` output folder?)")
    th = Thresholds(max_success_drop=args.max_success_drop, max_quality_increase=args.max_quality_increase,
                    max_checks_increase=args.max_checks_increase, time_gates=args.time_gates,
                    max_time_increase=args.max_time_increase, max_time_ratio_increase=args.max_time_ratio_increase,
                    check_all=args.check_all)
    res = compare_dirs(args.old, args.new, args.reference, th)  # UsageError: no runs, or no such reference
    sys.stdout.write(res.markdown)
    return 1 if res.regressions else 0


def add_commands(sub) -> None:
    b = sub.add_parser("bench", help="run planners on a suite of scenarios and write tables, plots and logs",
                       description="Run every planner on every scenario of a suite, each run in a pinned process of "
                                   "its own (a fork of a warm worker, or a fresh interpreter).")
    b.add_argument("--suite", required=True,
                   help="bundled suite name (smoke, quick, paper, families) or a folder of scenario and family files")
    b.add_argument("--planners", default="all", help="comma-separated planner names, or 'all' (default)")
    b.add_argument("--only", default=None, metavar="PATTERNS",
                   help="run only the suite's scenarios and families whose name matches one of these "
                        "comma-separated shell patterns (e.g. 'rp_*,paper_rp_*')")
    b.add_argument("--seeds", type=_positive(int, "--seeds"), default=10,
                   help="runs per planner and scenario, seeds 1..K (default 10)")
    b.add_argument("--budget", type=_positive(float, "--budget"), default=10.0,
                   help="time budget per run in seconds (default 10)")
    b.add_argument("--family-count", type=_positive(int, "--family-count"), default=None, metavar="N",
                   help="run only the first N seeds of each family (default: all its seeds.count); every "
                        "instance is still copied and listed, and the report says how many runs a planner has")
    b.add_argument("--narrow-budget", type=_positive(float, "--narrow-budget"), default=None,
                   help=f"budget for scenarios tagged {NARROW_TAG} (default: --budget)")
    b.add_argument("--jobs", type=_positive(int, "--jobs"), default=2,
                   help="runs at once, each pinned to its own core (default 2)")
    b.add_argument("--cluster", default=None, metavar="ADDRESS",
                   help="run on a Dask cluster: tcp://HOST:PORT of a running scheduler, or local:N for N local "
                        "single-threaded workers (needs the dask extra; --jobs is then ignored)")
    b.add_argument("--out", default=None, help="output folder (default results/<suite>)")
    b.add_argument("--resume", action="store_true", help="keep the runs already in DIR/runs.jsonl and do only the rest")
    b.add_argument("--grace", type=_positive(float, "--grace"), default=None,
                   help="seconds beyond 1.2 x budget before a run is killed as a timeout "
                        "(default: bench.runner.RunnerOptions.grace_s)")
    b.add_argument("--isolation", choices=ISOLATIONS, default=DEFAULT_ISOLATION,
                   help="fork: each run a fork of a warm worker that has imported every planner (the default on "
                        "Linux); spawn: each run a fresh interpreter, which pays the imports every time "
                        f"(default {DEFAULT_ISOLATION})")
    b.add_argument("--memory-limit", type=_positive(float, "--memory-limit"), default=4096.0, metavar="MB",
                   help="a run whose resident memory exceeds MB megabytes is killed and recorded as out_of_memory "
                        "(default 4096)")
    b.add_argument("--shuffle-seed", type=int, default=0, help="seed of the shuffled run order (default 0)")
    b.add_argument("--reference", default=None,
                   help="planner the time ratios are relative to (default wsplan; one of the planners run)")
    b.add_argument("--no-plots", action="store_true", help="tables and logs only")
    b.add_argument("--quiet", action="store_true",
                   help="no progress bar (it is off anyway when stderr is not a terminal)")
    b.set_defaults(func=cmd_bench)

    r = sub.add_parser("report", help="regenerate tables, plots and logs of a benchmark folder from its runs.jsonl")
    r.add_argument("dir")
    r.add_argument("--reference", default=None,
                   help="planner the time ratios are relative to (default wsplan; one of the planners run)")
    r.add_argument("--no-plots", action="store_true")
    r.add_argument("--quality", default=None, metavar="Q1,Q2,...",
                   help="quality thresholds (numbers > 1) whose time to reach is reported, besides the reference's "
                        "median quality (default 1.5,1.25,1.15)")
    r.add_argument("--archive-runs", action="store_true",
                   help="then move runs.jsonl into the compressed runs.jsonl.gz, which every command reads as well "
                        "(a results folder kept in git stays small; --resume appends to a new runs.jsonl)")
    r.set_defaults(func=cmd_report)

    c = sub.add_parser("compare", help="what changed between two benchmark folders; exit 1 on a regression",
                       description="Compare two benchmark folders. The default gates are hardware-neutral (success, "
                                   "quality, collision checks to a solution), so OLD and NEW may come from different "
                                   "machines; --time-gates adds time gates for one fixed machine.")
    c.add_argument("old")
    c.add_argument("new")
    c.add_argument("--reference", default="wsplan", help="planner whose regressions are checked (default wsplan)")
    c.add_argument("--max-success-drop", type=_positive(float, "--max-success-drop", zero=True), default=0.2,
                   help="allowed absolute drop of success rate (default 0.2)")
    c.add_argument("--max-quality-increase", type=_positive(float, "--max-quality-increase", zero=True), default=0.10,
                   help="allowed relative increase of median quality (default 0.10)")
    c.add_argument("--max-checks-increase", type=_positive(float, "--max-checks-increase", zero=True), default=0.25,
                   help="allowed relative increase of the median collision checks to a solution (default 0.25)")
    c.add_argument("--time-gates", action="store_true",
                   help="also gate on times (only when OLD and NEW ran on the same machine)")
    c.add_argument("--max-time-increase", type=_positive(float, "--max-time-increase"), default=1.5,
                   help="with --time-gates: allowed growth factor of median time (default 1.5)")
    c.add_argument("--max-time-ratio-increase", type=_positive(float, "--max-time-ratio-increase"), default=2.0,
                   help="with --time-gates: allowed growth factor of the reference/planner median-time ratio "
                        "(default 2)")
    c.add_argument("--check-all", action="store_true", help="flag regressions of every planner, not only the reference")
    c.set_defaults(func=cmd_compare)
