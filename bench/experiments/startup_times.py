"""Start-up time of the ``wsplan`` command: median wall time of fresh processes, per code tree.

Measures, for each tree given, ``python -m bench --help`` and ``python -m bench scenario check
FILE`` (the tree's own ``scenarios/suites/quick/quick_door_4r.json``) as whole processes: from
spawn to exit, interpreter start and imports included, output discarded.  The trees' runs are
interleaved (A B A B ...) so machine load drifts onto all of them alike; the median of
``--runs`` runs is reported, with the fastest and slowest run, and the median CPU time (user +
system) of the process, which a loaded machine inflates less than the wall time.

    python -m bench.experiments.startup_times /tmp/old /work/wt19 --runs 15

Each tree is put first on PYTHONPATH; nothing else of the environment changes.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

SCENARIO = Path("scenarios") / "suites" / "quick" / "quick_door_4r.json"
COMMANDS = {"--help": ["--help"], "scenario check": ["scenario", "check", str(SCENARIO)]}


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_once(python: str, tree: Path, args: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds of one ``python -m bench ARGS`` process run in ``tree`` (its cwd: sys.path[0])."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    cpu0, t0 = _children_cpu(), time.perf_counter()
    r = subprocess.run([python, "-m", "bench", *args], cwd=tree, env=env, stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, text=True)
    elapsed, cpu = time.perf_counter() - t0, _children_cpu() - cpu0
    if r.returncode != 0:
        raise SystemExit(f"startup_times: {tree}: `wsplan {' '.join(args)}` failed ({r.returncode}): "
                         f"{r.stderr.strip()}")
    return elapsed, cpu


def measure(python: str, trees: list[Path], runs: int) -> dict[tuple[str, Path], list[tuple[float, float]]]:
    """(wall, cpu) seconds of each run, by (command, tree)."""
    times: dict[tuple[str, Path], list[tuple[float, float]]] = {(c, t): [] for c in COMMANDS for t in trees}
    for command, args in COMMANDS.items():
        for tree in trees:  # one warm-up run each: bytecode caches and the page cache
            run_once(python, tree, args)
        for _ in range(runs):
            for tree in trees:
                times[command, tree].append(run_once(python, tree, args))
    return times


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.experiments.startup_times", description=__doc__.split("\n\n")[0])
    ap.add_argument("trees", nargs="+", type=Path, help="source trees (checkouts) to compare")
    ap.add_argument("--runs", type=int, default=15, help="runs per command and tree (default 15)")
    ap.add_argument("--python", default=sys.executable, help="interpreter (default: this one)")
    args = ap.parse_args(argv)
    trees = [t.resolve() for t in args.trees]
    for t in trees:
        if not (t / "bench" / "cli.py").is_file():
            print(f"startup_times: {t}: not a wsplan source tree (no bench/cli.py)", file=sys.stderr)
            return 2
    times = measure(args.python, trees, args.runs)
    print(f"{args.runs} fresh processes each, {args.python}: median wall time (min-max), median CPU time")
    for command in COMMANDS:
        for tree in trees:
            wall = [w for w, _ in times[command, tree]]
            cpu = statistics.median(c for _, c in times[command, tree])
            print(f"  wsplan {command:15s} {str(tree):28s} wall {statistics.median(wall):.3f} s "
                  f"({min(wall):.3f}-{max(wall):.3f})  cpu {cpu:.3f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
