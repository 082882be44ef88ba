"""Collision checks per second through OMPL (the Python-checker cost every OMPL baseline pays).

For each scenario it measures, single process:

* ``direct``: ``World.is_valid`` on random configurations from a Python loop (no OMPL);
* ``ompl_states``: ``SpaceInformation.probabilityOfValidState(N)`` -- OMPL samples in C++ and
  calls the Python validity callback N times (state conversion + World, per state);
* ``ompl_motions``: ``SpaceInformation.checkMotion`` on random pairs from C++-allocated states
  through the Python ``WorldMotionValidator`` (dense δ batches), reported in states per second;
* ``rrtconnect``: the checks per second of planning time of one RRTConnect run.

Usage: ``python -m bench.ompl_checks_rate [SCENARIO.json|SUITE ...] [--seconds S]``
(default: the ``smoke`` suite, 2 s per measurement).  Prints one table row per scenario.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import scenarios


def _paths(items: list[str]) -> list[Path]:
    from scenarios.suites import suite_paths

    out: list[Path] = []
    for item in items or ["smoke"]:
        out.extend([Path(item)] if item.endswith(".json") else suite_paths(item))
    return out


def _timed(fn, seconds: float) -> tuple[int, float]:
    """Call ``fn()`` (returns a count) until ``seconds`` have passed; (total count, elapsed)."""
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        n += fn()
    return n, time.perf_counter() - t0


def measure(path: Path, seconds: float) -> dict[str, float]:
    from baselines.ompl_planners import _seed, plan_rrtconnect
    from baselines.ompl_problem import OmplProblem

    _seed(1)
    sc = scenarios.load(path)
    prob = OmplProblem(sc)
    world = prob.world
    rng = np.random.default_rng(0)
    sampler = prob.si.allocStateSampler()
    pool = [prob.space.allocState() for _ in range(256)]
    for s in pool:
        sampler.sampleUniform(s)
    Q = np.array([prob.layout.to_q(s) for s in pool])
    it = iter(range(10**12))

    def direct() -> int:
        world.is_valid(Q[next(it) % len(Q)])
        return 1

    row: dict[str, float] = {}
    n, dt = _timed(direct, seconds)
    row["direct"] = n / dt

    c0 = world.checks
    n, dt = _timed(lambda: (prob.si.probabilityOfValidState(500), 500)[1], seconds)
    row["ompl_states"] = (world.checks - c0) / dt

    c0 = world.checks

    def motions() -> int:
        i, j = rng.integers(len(pool), size=2)
        prob.si.checkMotion(pool[i], pool[j])
        return 1

    n, dt = _timed(motions, seconds)
    row["ompl_motions"] = (world.checks - c0) / dt
    row["states_per_motion"] = (world.checks - c0) / max(n, 1)

    r = plan_rrtconnect(sc, seconds * 5, 1)
    row["rrtconnect"] = r.collision_checks / max(r.stats.get("solve_time_s", r.time_s), 1e-9)
    row["rrtconnect_solved"] = float(r.solved)
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("items", nargs="*", help="scenario files or suite names (default: smoke)")
    ap.add_argument("--seconds", type=float, default=2.0, help="time per measurement (default 2)")
    args = ap.parse_args(argv)
    cols = ["direct", "ompl_states", "ompl_motions", "states_per_motion", "rrtconnect"]
    print(f"{'scenario':24s} " + " ".join(f"{c:>17s}" for c in cols))
    for path in _paths(args.items):
        row = measure(path, args.seconds)
        print(f"{path.stem:24s} " + " ".join(f"{row[c]:17.0f}" for c in cols))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
