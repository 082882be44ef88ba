"""Corridor disc paths: the compiled search (``DiscPathOptions(kernel=True)``, the default) against
the shapely reference (``kernel=False``), in one process, interleaved.

    .venv/bin/python -m bench.experiments.disc_path_speed [SCENARIO.json ...] [--rounds 3] [--budget 5]

Two measurements:

* planner: ``wsplan.pipelines.default.plan(scenario, budget_s)`` on each scenario, old and new alternately
  (the order swapped every round), with every ``DiscPathFinder.path`` call timed; per scenario the
  median over rounds of the plan's wall time and of the time its disc-path queries took, and
  whether old and new found the same path;
* queries: the disc-path queries the new planner made in its first round, replayed on fresh
  finders (one old and one new per scenario and radius, the planner's options), each query on
  both one after the other (the order swapped every round).  Round 1 builds the corridors (cold);
  the later rounds find them cached (warm).  Median and total per query, old and new, and the
  number of lengths that differ by more than 1e-7 relative.

Default scenarios: ``/tmp/devx/{rooms,zigzag,bugtrap,door}_4r_*.json`` if present, else the
first four seeds of those families.  Times are wall-clock; the machine is shared, hence the
interleaving and the medians.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import glob
import json
import statistics
import time
from pathlib import Path

import numpy as np

from scenarios import from_json
from scenarios.family import expand, load_family
from wsplan.pipelines import default as planner
from wsplan.workspace import disc_paths
from wsplan.workspace.decomposition import decompose
from wsplan.workspace.regions import build_region_graph

FAMILIES = ("rooms_4r", "zigzag_4r", "bugtrap_4r", "door_4r")
DEVX = "/tmp/devx"


def default_scenarios() -> list:
    files = sorted(f for name in FAMILIES for f in glob.glob(f"{DEVX}/{name}_*.json"))
    if files:
        return [(Path(f).stem, from_json(json.loads(Path(f).read_text()))) for f in files]
    out = []
    root = Path(__file__).resolve().parents[2] / "scenarios" / "suites" / "families"
    for name in FAMILIES:
        fam = load_family(root / f"{name}.family.json")
        out += [(i.scenario.name, i.scenario) for i in expand(fam, range(fam.first_seed, fam.first_seed + 4)).instances]
    return out


class Recorder:
    """Times every ``DiscPathFinder.path`` call; records the queries when ``keep`` is set."""

    def __init__(self):
        self.orig = disc_paths.DiscPathFinder.path
        self.seconds = 0.0
        self.queries: list | None = None

    def __enter__(self):
        rec = self

        def path(finder, a, b, corridor=None):
            t = time.perf_counter()
            out = rec.orig(finder, a, b, corridor)
            rec.seconds += time.perf_counter() - t
            if rec.queries is not None:
                rec.queries.append((finder.r, finder.options, np.array(a, dtype=float), np.array(b, dtype=float),
                                    None if corridor is None else list(corridor)))
            return out

        disc_paths.DiscPathFinder.path = path
        return self

    def __exit__(self, *exc):
        disc_paths.DiscPathFinder.path = self.orig


def run_plan(scenario, kernel: bool, budget: float, keep: list | None):
    """One plan with the disc-path kernel on or off: (wall s, disc-path s, result)."""
    orig = disc_paths.DiscPathOptions
    # the planner's PathSource makes its DiscPathOptions itself: switch the default for this run
    disc_paths.DiscPathOptions = functools.partial(orig, kernel=kernel)
    try:
        with Recorder() as rec:
            rec.queries = keep
            t = time.perf_counter()
            result = planner.plan(scenario, budget_s=budget)
            wall = time.perf_counter() - t
    finally:
        disc_paths.DiscPathOptions = orig
    return wall, rec.seconds, result


def same_path(r0, r1) -> bool:
    p0, p1 = getattr(r0, "path", None), getattr(r1, "path", None)
    if p0 is None or p1 is None:
        return p0 is None and p1 is None
    return np.shape(p0) == np.shape(p1) and bool(np.allclose(p0, p1, rtol=0, atol=1e-9))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", help="scenario files (default: see the module docstring)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--budget", type=float, default=5.0)
    args = ap.parse_args(argv)
    cases = ([(Path(f).stem, from_json(json.loads(Path(f).read_text()))) for f in args.scenarios]
             if args.scenarios else default_scenarios())

    # ---------------------------------------------------------------- planner
    print(f"planner, budget {args.budget} s, medians over {args.rounds} rounds (old = kernel=False, new = kernel=True)")
    print(f"{'scenario':<16} {'plan old':>8} {'plan new':>8} {'disc old':>8} {'disc new':>8} {'queries':>7} "
          f"{'status':>7} {'same path':>9}")
    recorded: dict[str, list] = {}
    tot = {"plan_old": 0.0, "plan_new": 0.0, "disc_old": 0.0, "disc_new": 0.0}
    for name, s in cases:
        runs = {False: [], True: []}
        for k in range(args.rounds):
            for kernel in ((False, True) if k % 2 == 0 else (True, False)):
                keep = recorded.setdefault(name, []) if kernel and k == 0 else None
                runs[kernel].append(run_plan(s, kernel, args.budget, keep))
        med = {kern: (statistics.median(r[0] for r in rs), statistics.median(r[1] for r in rs))
               for kern, rs in runs.items()}
        same = all(same_path(r0[2], r1[2]) for r0, r1 in zip(runs[False], runs[True]))
        status = f"{runs[False][0][2].status}/{runs[True][0][2].status}"
        print(f"{name:<16} {med[False][0]:8.3f} {med[True][0]:8.3f} {med[False][1]:8.3f} {med[True][1]:8.3f} "
              f"{len(recorded[name]):7d} {status:>7} {str(same):>9}")
        tot["plan_old"] += med[False][0]
        tot["plan_new"] += med[True][0]
        tot["disc_old"] += med[False][1]
        tot["disc_new"] += med[True][1]
    print(f"{'total':<16} {tot['plan_old']:8.3f} {tot['plan_new']:8.3f} {tot['disc_old']:8.3f} {tot['disc_new']:8.3f}")

    # ---------------------------------------------------------------- queries
    finders: dict = {}
    for name, s in cases:
        graph = build_region_graph(decompose(s))
        for r, opts, *_ in recorded[name]:
            if (name, r, opts) not in finders:
                finders[(name, r, opts)] = {kern: disc_paths.DiscPathFinder(
                    s, r=r, graph=graph, options=dataclasses.replace(opts, kernel=kern)) for kern in (False, True)}
    queries = [(name, q) for name, _ in cases for q in recorded[name]]
    times: dict[tuple[str, bool], list[float]] = {}
    differ = 0
    for k in range(args.rounds):
        phase = "cold" if k == 0 else "warm"
        for name, (r, opts, a, b, corridor) in queries:
            lengths = {}
            for kern in ((False, True) if k % 2 == 0 else (True, False)):
                t = time.perf_counter()
                lengths[kern] = finders[(name, r, opts)][kern].path(a, b, corridor)[0]
                times.setdefault((phase, kern), []).append(time.perf_counter() - t)
            if k == 0:
                x, y = lengths[False], lengths[True]
                differ += not (x == y or abs(x - y) <= 1e-7 * abs(x))
    print(f"\nqueries: {len(queries)} recorded; lengths differing (> 1e-7 relative): {differ}")
    print(f"{'phase':<6} {'median old':>10} {'median new':>10} {'ratio':>6} {'total old':>9} {'total new':>9} "
          f"{'ratio':>6}")
    for phase, passes in (("cold", 1), ("warm", max(1, args.rounds - 1))):
        if (phase, False) not in times:
            continue
        old, new = times[(phase, False)], times[(phase, True)]
        mo, mn = statistics.median(old) * 1e3, statistics.median(new) * 1e3
        to, tn = sum(old) / passes, sum(new) / passes
        print(f"{phase:<6} {mo:8.3f}ms {mn:8.3f}ms {mo / mn:6.1f} {to:8.3f}s {tn:8.3f}s {to / tn:6.1f}")


if __name__ == "__main__":
    main()
