"""Collision checks per second through OMPL (the Python-checker cost every OMPL baseline pays).

For each scenario and collision backend (``kernel``, the compiled default, and ``shapely``, the
Python checker the baselines used before it), in one process, it measures:

* ``direct``: ``World.is_valid`` on random configurations from a Python loop (no OMPL);
* ``ompl_states``: ``SpaceInformation.probabilityOfValidState(N)`` -- OMPL samples in C++ and
  calls the Python validity callback N times (state conversion + World, per state);
* ``ompl_motions``: ``SpaceInformation.checkMotion`` on random pairs from C++-allocated states
  through the Python ``WorldMotionValidator`` (dense δ batches), reported in states per second;
* ``rrtconnect``, ``prm``: the checks per second of planning time of one run of each (budget
  5 x S; a run that solves early measures a shorter stretch);
* ``rrtc_cb``: the share of that RRTConnect run spent inside the Python callbacks (validity and
  motion, timed by wrappers, their overhead included), and ``rrtc_limit``: the rate the run
  would reach with a checker that costs nothing, ``checks / (time - callback time)`` -- the
  ceiling set by OMPL's own work (nearest neighbours, metric, allocation), which no checker
  can lift (``inf`` when the run is nearly all callbacks, e.g. solved within milliseconds).

Usage: ``python -m bench.experiments.ompl_checks_rate [SCENARIO.json|SUITE ...] [--seconds S]``
(default: the ``smoke`` suite, 2 s per measurement).  Prints one table row per scenario and
backend, then the kernel/shapely ratio of each column's median.
"""

from __future__ import annotations

import argparse
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np

import scenarios
from bench.experiments import scenario_paths


def _timed(fn, seconds: float) -> tuple[int, float]:
    """Call ``fn()`` (returns a count) until ``seconds`` have passed; (total count, elapsed)."""
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        n += fn()
    return n, time.perf_counter() - t0


def measure(path: Path, seconds: float, backend: str) -> dict[str, float]:
    from baselines.ompl_planners import _seed, plan_prm, plan_rrtconnect
    from baselines.ompl_problem import OmplProblem

    _seed(1)
    sc = scenarios.load(path)
    prob = OmplProblem(sc, scenarios.World(sc, backend=backend))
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

    for name, planner in (("rrtconnect", plan_rrtconnect), ("prm", plan_prm)):
        with _timed_callbacks() as spent:
            r = planner(sc, seconds * 5, 1, collision_backend=backend)
        solve = max(r.stats.get("solve_time_s", r.time_s), 1e-9)
        row[name] = r.collision_checks / solve
        if name == "rrtconnect":
            row["rrtc_cb"] = min(1.0, spent[0] / solve)
            own = solve - spent[0]  # OMPL's own work; under 2 % of a run is within the timers' noise
            row["rrtc_limit"] = r.collision_checks / own if own > 0.02 * solve else float("inf")
    return row


@contextmanager
def _timed_callbacks():
    """Time every validity and motion callback OMPL makes while the block runs (a one-element list
    of seconds); the OMPL problem module is patched for the block and restored after it."""
    from baselines import ompl_problem

    spent = [0.0]
    make_checker, check_motion = ompl_problem.state_validity_checker, ompl_problem.WorldMotionValidator.checkMotion

    def timed(fn):
        def wrapper(*args):
            t0 = time.perf_counter()
            try:
                return fn(*args)
            finally:
                spent[0] += time.perf_counter() - t0
        return wrapper

    ompl_problem.state_validity_checker = lambda *a, **k: timed(make_checker(*a, **k))
    ompl_problem.WorldMotionValidator.checkMotion = timed(check_motion)
    try:
        yield spent
    finally:
        ompl_problem.state_validity_checker, ompl_problem.WorldMotionValidator.checkMotion = make_checker, check_motion


def _cell(v: float) -> str:
    return f"{v:17.2f}" if v <= 1.0 else f"{v:17.0f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("items", nargs="*", help="scenario files or suite names (default: smoke)")
    ap.add_argument("--seconds", type=float, default=2.0, help="time per measurement (default 2)")
    args = ap.parse_args(argv)
    cols = ["direct", "ompl_states", "ompl_motions", "states_per_motion", "rrtconnect", "prm", "rrtc_cb",
            "rrtc_limit"]
    print("checks per second (states_per_motion: states checked per motion)")
    print(f"{'scenario':24s} {'backend':>8s} " + " ".join(f"{c:>17s}" for c in cols))
    rows: dict[str, list[dict[str, float]]] = {"kernel": [], "shapely": []}
    for path in scenario_paths(args.items):
        for backend in rows:
            row = measure(path, args.seconds, backend)
            rows[backend].append(row)
            print(f"{path.stem:24s} {backend:>8s} " + " ".join(_cell(row[c]) for c in cols), flush=True)
    med = {b: {c: float(np.median([r[c] for r in rs])) for c in cols} for b, rs in rows.items()}
    for b in rows:
        print(f"{'median':24s} {b:>8s} " + " ".join(_cell(med[b][c]) for c in cols))
    rated = [c for c in cols if c not in ("states_per_motion", "rrtc_cb", "rrtc_limit")]
    print("kernel / shapely (medians): " + ", ".join(f"{c} {med['kernel'][c] / med['shapely'][c]:.1f}x"
                                                      for c in rated))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
