"""Path equality of wsplan's pipelines before and after a refactoring.

Plans ``wsplan`` and ``wsplan_paper`` on the bundled smoke and quick suites and on development
instances of every bundled family (generator seeds below 1000, never the held-out seeds), with one
fixed seed and budget, and writes each run's waypoints to a JSON file; ``compare`` then says which
runs give the same path to a tolerance::

    .venv/bin/python -m bench.experiments.path_equality write /tmp/ref.json
    .venv/bin/python -m bench.experiments.path_equality write /tmp/new.json
    .venv/bin/python -m bench.experiments.path_equality compare /tmp/ref.json /tmp/new.json
    .venv/bin/python -m bench.experiments.path_equality write /tmp/again.json --only rooms_4r_3,quick_door_4r
    PYTHONPATH=/tmp/old_tree .venv/bin/python -m bench.experiments.path_equality write /tmp/old.json \
        --planners wsplan=wsplan.pipelines.default:plan,wsplan_paper=wsplan.pipelines.paper:plan   # an older tree

A run whose time-based fallback fires near a deadline can change its path under CPU load: re-run
the differing ones alone (``--only``) to tell timing from a change in behaviour.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

import scenarios as sc
from scenarios.family import SkippedSeed, build_instance, load_family
from scenarios.planning import get_planner
from scenarios.suites import family_paths, suite_paths

PLANNERS = {"wsplan": "wsplan", "wsplan_paper": "wsplan_paper"}  # label -> registered name or module:function
SUITES = ("smoke", "quick")
SEED = 0
BUDGET_S = 5.0
DEV_SEEDS_PER_FAMILY = 17  # seeds 0..16 of each of the 12 bundled families: about 200 instances


def scenarios_to_plan(per_family: int = DEV_SEEDS_PER_FAMILY):
    """The bundled suite scenarios, then ``per_family`` development instances of each family, by name."""
    for suite in SUITES:
        for path in suite_paths(suite):
            yield sc.load(path)
    for path in family_paths("families"):
        family = load_family(path)
        for seed in range(per_family):
            item = build_instance(family, seed)
            if not isinstance(item, SkippedSeed):
                yield item.scenario


def plan_all(only: set[str] | None, per_family: int, budget_s: float, planners: dict[str, str]) -> dict[str, dict]:
    """``{"label/scenario": {"solved", "status", "waypoints"}}`` for every planner and scenario."""
    planners = {label: get_planner(name) for label, name in planners.items()}
    out = {}
    for scenario in scenarios_to_plan(per_family):
        if only is not None and scenario.name not in only:
            continue
        for name, planner in planners.items():
            res = planner(scenario, budget_s, SEED)
            out[f"{name}/{scenario.name}"] = {"solved": bool(res.solved), "status": res.status,
                                              "waypoints": np.asarray(res.waypoints, dtype=float).tolist()}
            print(f"{name:13s} {scenario.name:28s} {res.status:10s} {len(res.waypoints):4d} wp  {res.time_s:6.3f} s",
                  flush=True)
    return out


def same_path(a: dict, b: dict, tol: float) -> bool:
    """Whether two runs have the same status and waypoints to ``tol`` (absolute, per coordinate)."""
    wa, wb = np.asarray(a["waypoints"], float), np.asarray(b["waypoints"], float)
    return a["status"] == b["status"] and wa.shape == wb.shape and (wa.size == 0 or np.abs(wa - wb).max() <= tol)


def compare(ref: dict[str, dict], new: dict[str, dict], tol: float) -> tuple[list[str], list[str], list[str]]:
    """Keys equal, keys differing, and keys present in only one of the two files."""
    equal, differ = [], []
    for key in sorted(set(ref) & set(new)):
        (equal if same_path(ref[key], new[key], tol) else differ).append(key)
    return equal, differ, sorted(set(ref) ^ set(new))


def _write_json(path: Path, data) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(data, f)
    os.replace(tmp, path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="path_equality", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    w = sub.add_parser("write", help="plan every scenario and write the waypoints")
    w.add_argument("out", type=Path)
    w.add_argument("--only", default="", help="comma-separated scenario names (default: all)")
    w.add_argument("--per-family", type=int, default=DEV_SEEDS_PER_FAMILY, help="development seeds per family")
    w.add_argument("--budget", type=float, default=BUDGET_S, help="planning budget in seconds")
    w.add_argument("--planners", default="", help="LABEL=NAME,... where NAME is a registered planner or "
                   "module:function (default: wsplan=wsplan,wsplan_paper=wsplan_paper)")
    c = sub.add_parser("compare", help="compare two files written by write")
    c.add_argument("ref", type=Path)
    c.add_argument("new", type=Path)
    c.add_argument("--tol", type=float, default=1e-9, help="absolute tolerance per waypoint coordinate")
    args = ap.parse_args(argv)
    if args.cmd == "write":
        if not args.out.parent.is_dir():
            print(f"{args.out}: folder {args.out.parent} does not exist", file=sys.stderr)
            return 2
        only = {s for s in args.only.split(",") if s} or None
        planners = dict(PLANNERS)
        if args.planners:
            pairs = [item.partition("=") for item in args.planners.split(",")]
            if any(not label or not name for label, _, name in pairs):
                print(f"--planners {args.planners!r}: expected LABEL=NAME,...", file=sys.stderr)
                return 2
            planners = {label: name for label, _, name in pairs}
        _write_json(args.out, plan_all(only, args.per_family, args.budget, planners))
        return 0
    data = []
    for path in (args.ref, args.new):
        try:
            data.append(json.loads(path.read_text()))
        except (OSError, json.JSONDecodeError) as exc:
            print(f"{path}: cannot read ({exc})", file=sys.stderr)
            return 2
    equal, differ, unmatched = compare(*data, args.tol)
    for key in differ:
        print(f"differ  {key}")
    for key in unmatched:
        print(f"only in one file  {key}")
    print(f"{len(equal)} equal, {len(differ)} differ, {len(unmatched)} in one file only")
    return 0 if not differ and not unmatched else 1


if __name__ == "__main__":
    sys.exit(main())
