"""A/B of two code trees of the project on the same scenarios, interleaved (the machine is shared
and noisy: only ratios measured in the same run mean anything).

    .venv/bin/python -m bench.experiments.ab_trees OLD_TREE NEW_TREE                 # quick + paper, warm
    .venv/bin/python -m bench.experiments.ab_trees OLD_TREE NEW_TREE --fresh --suites paper

OLD_TREE / NEW_TREE are checkouts (e.g. ``git worktree add /tmp/old HEAD~1``); each tree runs in
its own child processes with ``PYTHONPATH`` and the working directory set to it, the two trees
alternating round by round.  Warm (default): per tree and round one child plans every scenario
once untimed, then ``--reps`` times timed.  ``--fresh``: one child per scenario and
round, timing the first ``plan()`` of the process, as a benchmark run does (per-process caches
cold).  The time is the CPU time of ``plan()``, the steadier number on a shared machine; per
scenario the best round's median is kept.  Quality (sweep / lower bound) is printed for both, so a
change that should not alter paths can be seen not to.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from pathlib import Path

from scenarios.suites import suite_paths

_CHILD = r"""
import json, statistics, sys, time
import scenarios as sc
from wsplan.pipelines.default import plan
reps, out = int(sys.argv[1]), {}
for path in sys.argv[2:]:
    s = sc.load(path)
    if reps > 1:
        plan(s, 30.0, 0)
    times = []
    for _ in range(reps):
        t = time.process_time()
        r = plan(s, 30.0, 0)
        times.append(time.process_time() - t)
    q = sc.sweep_length(s, r.waypoints) / sc.lower_bound(s) if r.solved else None
    out[s.name] = [statistics.median(times), q]
print(json.dumps(out))
"""


def _run_tree(tree: Path, reps: int, paths: list[str]) -> dict[str, list]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    done = subprocess.run([sys.executable, "-c", _CHILD, str(reps), *paths], cwd=tree, env=env,
                          capture_output=True, text=True)
    if done.returncode:
        raise RuntimeError(f"{tree}: {done.stderr.strip().splitlines()[-1] if done.stderr.strip() else 'failed'}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.experiments.ab_trees", description=__doc__.split("\n\n")[0])
    ap.add_argument("old", type=Path)
    ap.add_argument("new", type=Path)
    ap.add_argument("--suites", default="quick,paper", help="comma-separated bundled suites or folders")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--reps", type=int, default=3, help="timed plans per scenario and round (warm mode)")
    ap.add_argument("--fresh", action="store_true", help="time the first plan() of a fresh process")
    args = ap.parse_args(argv)
    for tree in (args.old, args.new):
        if not (tree / "wsplan" / "pipelines" / "default.py").is_file():
            print(f"ab_trees: {tree}: not a checkout of this project (no wsplan/pipelines/default.py)", file=sys.stderr)
            return 2
    paths = [str(p.resolve()) for s in args.suites.split(",") for p in suite_paths(s)]
    runs: dict[str, list[dict]] = {"old": [], "new": []}
    try:
        for rnd in range(args.rounds):
            order = [("old", args.old), ("new", args.new)][:: 1 if rnd % 2 == 0 else -1]
            for tag, tree in order:
                if args.fresh:
                    merged: dict[str, list] = {}
                    for p in paths:
                        merged.update(_run_tree(tree.resolve(), 1, [p]))
                    runs[tag].append(merged)
                else:
                    runs[tag].append(_run_tree(tree.resolve(), args.reps, paths))
    except RuntimeError as exc:
        print(f"ab_trees: {exc}", file=sys.stderr)
        return 2
    logs = []
    print(f"{'scenario':24s} {'old s':>7s} {'q':>6s} | {'new s':>7s} {'q':>6s} | new/old")
    for name in runs["old"][0]:
        t_old = min(r[name][0] for r in runs["old"])
        t_new = min(r[name][0] for r in runs["new"])
        q_old, q_new = runs["old"][0][name][1], runs["new"][0][name][1]
        logs.append(math.log(t_new / t_old))
        fq = lambda q: "  fail" if q is None else f"{q:6.3f}"  # noqa: E731
        print(f"{name[:24]:24s} {t_old:7.3f} {fq(q_old)} | {t_new:7.3f} {fq(q_new)} | {t_new / t_old:.2f}")
    print(f"geometric mean new/old: {math.exp(sum(logs) / len(logs)):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
