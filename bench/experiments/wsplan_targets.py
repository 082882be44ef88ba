"""wsplan against its targets: per scenario success, median time, median quality and the
stage that dominates the time.

    .venv/bin/python -m bench.experiments.wsplan_targets quick            # a bundled suite, or a folder
    .venv/bin/python -m bench.experiments.wsplan_targets quick --seeds 3 --option primary=middle

Runs in this process, one scenario after the other (one core; the timings are wall time and
process CPU time of the ``plan()`` call, judge included as ``plan`` returns through it; on a
shared machine the CPU time is the steadier number).  Anything a planner caches per process
is warm after the first run of a scenario, which a fresh process per run (``wsplan bench``)
does not have: the benchmark's times are the reference (wsplan's global disc roadmap, now
replaced by the lazy search, made the first run of paper_rp_4r_1 0.31 s and the others 0.18 s).
wsplan is deterministic, so extra seeds only measure timing noise.  Success counts only
judge-accepted paths; quality = sweep_length / lower_bound.
Targets: narrow-passage success >= 95 %, median time <= 0.25 s, median quality <= 1.15.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import numpy as np

import scenarios as sc
from scenarios.suites import suite_paths

from ..cli import UsageError


def _parse_option(text: str) -> tuple[str, object]:
    if "=" not in text:
        raise UsageError(f"--option {text!r}: expected NAME=VALUE (VALUE as JSON, or a plain string)")
    k, v = text.split("=", 1)
    try:
        return k, json.loads(v)
    except json.JSONDecodeError:
        return k, v


def run(paths: list[Path], seeds: int, budget: float, options: dict) -> list[dict]:
    from wsplan.pipelines.default import plan

    rows = []
    for path in paths:
        scenario = sc.load(path)
        lb = sc.lower_bound(scenario)
        runs = []
        for seed in range(seeds):
            res = plan(scenario, budget, seed, **options)
            q = sc.sweep_length(scenario, res.waypoints) / lb if res.solved else float("nan")
            runs.append((res, q))
        ok = [r for r, _ in runs if r.solved]
        stage = {}
        for r, _ in runs:
            for k, v in r.stats.get("stage_s", {}).items():
                stage[k] = stage.get(k, 0.0) + v
        its = [i for r, _ in runs for i in r.stats.get("optimizer_iterations", [])]
        rows.append({
            "scenario": scenario.name, "tags": scenario.tags, "links": scenario.robot.n_links,
            "success": len(ok) / len(runs),
            "median_time_s": statistics.median(r.time_s for r, _ in runs),
            "median_cpu_s": statistics.median(r.cpu_s for r, _ in runs),
            "median_quality": statistics.median(q for _, q in runs) if ok else float("nan"),
            "dominant_stage": max(stage, key=stage.get) if stage else "",
            "subdivisions": statistics.median(r.stats.get("subdivisions", 0) for r, _ in runs),
            "iters_max": max(its) if its else 0,
            "status": ",".join(sorted({r.status for r, _ in runs})),
            "reason": next((r.reason for r, _ in runs if not r.solved), ""),
        })
    return rows


def print_table(rows: list[dict], out=sys.stdout) -> None:
    print(f"{'scenario':34s} {'n':>2s} {'succ':>5s} {'t_med':>7s} {'cpu_med':>7s} {'qual':>6s} {'subd':>4s} {'it':>3s}"
          "  dominant", file=out)
    for r in rows:
        print(f"{r['scenario'][:34]:34s} {r['links']:2d} {r['success']:5.0%} {r['median_time_s']:7.3f} "
              f"{r['median_cpu_s']:7.3f} "
              f"{r['median_quality']:6.3f} {r['subdivisions']:4.0f} {r['iters_max']:3d}  {r['dominant_stage']}"
              + (f"  [{r['status']}: {r['reason'][:70]}]" if r["success"] < 1 else ""), file=out)
    groups = {"narrow_passage": [r for r in rows if "narrow_passage" in r["tags"]],
              "random_polygons": [r for r in rows if "random_polygons" in r["tags"]], "all": rows}
    for name, g in groups.items():
        if not g:
            continue
        q = [r["median_quality"] for r in g if r["success"] > 0]
        print(f"-- {name}: {len(g)} scenarios, success {np.mean([r['success'] for r in g]):.1%}, "
              f"median time {statistics.median(r['median_time_s'] for r in g):.3f} s "
              f"(cpu {statistics.median(r['median_cpu_s'] for r in g):.3f} s), "
              f"median quality {statistics.median(q) if q else float('nan'):.3f}", file=out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.experiments.wsplan_targets",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("suite", help="bundled suite name or folder of scenario files")
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--budget", type=float, default=10.0)
    ap.add_argument("--option", action="append", default=[], help="wsplan option NAME=VALUE (repeatable)")
    ap.add_argument("--json", help="also write the rows to this JSON file")
    args = ap.parse_args(argv)
    try:
        options = dict(_parse_option(o) for o in args.option)
        rows = run(suite_paths(args.suite), args.seeds, args.budget, options)
    except (UsageError, sc.ScenarioError) as exc:
        print(f"wsplan_targets: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:  # unknown wsplan option
        print(f"wsplan_targets: {exc}", file=sys.stderr)
        return 2
    print_table(rows)
    if args.json:
        sc.atomic_write_text(args.json, json.dumps(rows, indent=1, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
