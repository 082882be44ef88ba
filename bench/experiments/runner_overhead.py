"""What the benchmark runner costs per run: ``--isolation fork`` against ``--isolation spawn``, interleaved.

Runs the same jobs (a suite's scenarios x planners x seeds 1..N) with :func:`bench.runner.run_benchmark`
once per isolation in each of ``--rounds`` rounds, the order of the two alternating from round to
round so that drift of the machine's load hits both alike.  Per run, the *overhead* is the
runner's wall time for the run (``worker_wall_s``: from starting its process, or sending it to a
warm worker, to having its row) less the planning call (``stat_call_time_s``): process start and
imports (spawn) or the fork (fork), loading the scenario, the judge after the call, handing the
row back.  Prints, per isolation, the median and interquartile range of the overhead over every
run of every round, and the wall time of each round's whole benchmark (warm workers' start
included), and checks that both gave the same outcome, collision checks and quality run for run.

    python -m bench.experiments.runner_overhead --suite smoke --planners wsplan,rrtconnect --seeds 5

Nothing is written outside a temporary folder.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from bench.runner import RUNS_FILE, Job, RunnerOptions, load_runs, row_key, run_benchmark

ISOLATIONS = ("fork", "spawn")
SAME = ("status", "collision_checks", "quality")  # what must not depend on the isolation (deterministic planners)


def make_jobs(suite: str, planners: list[str], seeds: int, budget_s: float) -> list[Job]:
    from scenarios.suites import expand_suite

    entries = expand_suite(suite).entries
    out = Path(tempfile.mkdtemp(prefix="wsplan-overhead-scenarios-"))
    jobs = []
    for e in entries:  # family instances have no file of their own: write each scenario once
        path = out / f"{e.scenario.name}.json"
        path.write_bytes(e.data)
        jobs += [Job(e.scenario.name, str(path), p, seed, budget_s) for p in planners for seed in range(1, seeds + 1)]
    return jobs


def overhead_s(row: dict) -> float | None:
    """The runner's wall time for the run less its planning call (None for a run without a call time)."""
    call = row.get("stat_call_time_s", row.get("time_s"))
    return None if call is None or row.get("worker_wall_s") is None else row["worker_wall_s"] - call


def quartiles(values: list[float]) -> tuple[float, float, float]:
    q1, q2, q3 = statistics.quantiles(values, n=4, method="inclusive")
    return q1, q2, q3


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.experiments.runner_overhead",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("--suite", default="smoke", help="bundled suite name or folder (default smoke)")
    ap.add_argument("--planners", default="wsplan,rrtconnect", help="comma-separated (default wsplan,rrtconnect)")
    ap.add_argument("--seeds", type=int, default=5, help="seeds 1..N per scenario and planner (default 5)")
    ap.add_argument("--rounds", type=int, default=2, help="rounds, each running both isolations (default 2)")
    ap.add_argument("--budget", type=float, default=10.0, help="budget per run in seconds (default 10)")
    ap.add_argument("--jobs", type=int, default=2, help="runs at once (default 2)")
    args = ap.parse_args(argv)
    if min(args.seeds, args.rounds, args.jobs) < 1 or not args.budget > 0:
        print("runner_overhead: --seeds, --rounds, --jobs must be >= 1 and --budget > 0", file=sys.stderr)
        return 2
    jobs = make_jobs(args.suite, [p.strip() for p in args.planners.split(",") if p.strip()], args.seeds, args.budget)
    rows: dict[str, list[dict]] = {iso: [] for iso in ISOLATIONS}
    walls: dict[str, list[float]] = {iso: [] for iso in ISOLATIONS}
    with tempfile.TemporaryDirectory(prefix="wsplan-overhead-") as tmp:
        for rnd in range(args.rounds):
            for iso in ISOLATIONS if rnd % 2 == 0 else ISOLATIONS[::-1]:
                out = Path(tmp) / f"{iso}-{rnd}"
                opts = RunnerOptions(jobs=args.jobs, isolation=iso, progress=False, save_paths=False)
                t0 = time.perf_counter()
                run_benchmark(jobs, out, opts)
                walls[iso].append(time.perf_counter() - t0)
                rows[iso] += load_runs(out / RUNS_FILE)
                print(f"round {rnd + 1} {iso}: {len(jobs)} runs in {walls[iso][-1]:.1f} s", file=sys.stderr)
    print(f"{len(jobs)} runs per round ({args.suite}: {args.planners}, seeds 1..{args.seeds}, "
          f"budget {args.budget:g} s, --jobs {args.jobs}), {args.rounds} rounds, isolations interleaved")
    for iso in ISOLATIONS:
        q1, med, q3 = quartiles([o for r in rows[iso] if (o := overhead_s(r)) is not None])
        print(f"  {iso:5s}  overhead per run: median {1000 * med:.1f} ms, IQR {1000 * q1:.1f}-{1000 * q3:.1f} ms"
              f" ({1000 * (q3 - q1):.1f});  benchmark wall time per round: "
              + ", ".join(f"{w:.1f} s" for w in walls[iso]))
    first = {}
    for r in rows["spawn"]:
        first.setdefault(row_key(r), r)
    differ = [row_key(r) for r in rows["fork"] if any(r.get(c) != first[row_key(r)].get(c) for c in SAME)]
    print(f"  runs whose {', '.join(SAME)} differ between fork and spawn: {len(differ)}"
          + (f" (e.g. {differ[0]})" if differ else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
