"""Micro-benchmark of the collision world: the cost per state of the checks every planner makes.

Measures, for a door scenario and a 20-obstacle random polygon world, with a 4R and a 6R arm,
on valid and on invalid states separately, for the compiled kernel (the default backend) and
the shapely backend (the checker before the kernel) in the same run:

* ``is_valid``        — one state per call, as OMPL's state validity checker calls it;
* ``batch``           — ``is_valid_batch`` per state, in batches of 1000 (the judge, wsplan);
* ``fcl``             — ``is_valid`` of the fcl backend, one state per call (kernel rows only);
* ``motion``          — ``check_motion`` per checked (interpolated) state, short motions
                        (about 10 states) between valid states (valid column) or into invalid
                        ones (which stop at the first invalid state checked);
* ``motion/call``     — the same motions, microseconds per ``check_motion`` call;
* ``certified/call``  — the same motions certified (:meth:`World.certify_motion`, kernel rows);
* ``states/motion``   — on the collision-free motions, states the certificate evaluates / states
                        the δ rule checks (kernel rows).

Timings are process CPU time (steadier than wall time on a shared machine).

Each figure is the median over ``--repeats`` timed passes of microseconds per state.
``python -m bench.experiments.micro`` runs in well under a minute; ``... micro quick`` measures
the scenes of a suite (or scenario files) instead.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from dataclasses import dataclass

import numpy as np

from scenarios import World, from_json


@dataclass
class MicroOptions:
    states: int = 300  # valid (and invalid) states per cell
    repeats: int = 7  # timed passes; the median is reported
    batch: int = 1000  # batch size of the batch column
    seed: int = 0


def _robot(n: int) -> dict:
    return {"kind": "planar_chain", "links": [3.6 / n] * n, "width": 0.2, "base": "mobile",
            "joint_limits": None, "self_collision": True}


def door_scenario(n: int):
    wall = [[[5.8, 0], [6.2, 0], [6.2, 3.78], [5.8, 3.78]], [[5.8, 4.22], [6.2, 4.22], [6.2, 8], [5.8, 8]]]
    zero = [0.0] * n
    return from_json({"format": "wsplan-scenario/1", "name": f"door_{n}r", "bounds": [0, 0, 12, 8],
                      "obstacles": [{"polygon": p} for p in wall], "robot": _robot(n),
                      "start": {"base": [1.0, 4.0], "angles": zero}, "goal": {"base": [7.0, 4.0], "angles": zero}})


def random_world(n: int, count: int = 20, seed: int = 1):
    """``count`` random star-shaped (mostly non-convex) polygons, kept apart, in a 12 x 8 box."""
    rng = np.random.default_rng(seed)
    centres: list[np.ndarray] = []
    polys = []
    while len(polys) < count:
        c = rng.uniform([1.0, 1.0], [11.0, 7.0])
        if any(np.linalg.norm(c - o) < 1.6 for o in centres):
            continue
        k = int(rng.integers(5, 9))
        ang = (np.arange(k) + rng.uniform(-0.3, 0.3, k)) * (2 * math.pi / k)  # star-shaped: simple
        rad = rng.uniform(0.25, 0.7, k)
        centres.append(c)
        polys.append((c + np.c_[rad * np.cos(ang), rad * np.sin(ang)]).tolist())
    # start/goal are not part of the benchmark; pick any valid pair without validating here
    zero = [0.0] * n
    return from_json({"format": "wsplan-scenario/1", "name": f"random20_{n}r", "bounds": [0, 0, 12, 8],
                      "obstacles": [{"polygon": p} for p in polys], "robot": _robot(n),
                      "start": {"base": [0.5, 0.5], "angles": zero}, "goal": {"base": [0.5, 0.5], "angles": zero}},
                     check_states=False)


def sample_states(world: World, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``count`` valid and ``count`` invalid uniformly drawn states."""
    xmin, ymin, xmax, ymax = world.bounds
    n = world.chain.n
    valid, invalid = [], []
    while sum(map(len, valid)) < count or sum(map(len, invalid)) < count:
        Q = np.c_[rng.uniform(xmin, xmax, 4000), rng.uniform(ymin, ymax, 4000),
                  rng.uniform(-math.pi, math.pi, (4000, 1)), rng.uniform(-1.2, 1.2, (4000, n - 1))]
        ok = world.is_valid_batch(Q)
        valid.append(Q[ok])
        invalid.append(Q[~ok])
    return np.vstack(valid)[:count], np.vstack(invalid)[:count]


def _median_us(fn, states_per_pass: int, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return 1e6 * statistics.median(times) / states_per_pass


def measure(scenario, opts: MicroOptions, backend: str = "kernel") -> dict[str, tuple[float, float]]:
    """``{column: (us per valid state, us per invalid state)}`` for one scenario and backend."""
    rng = np.random.default_rng(opts.seed)
    world = World(scenario, backend=backend, motions="sampled")
    valid, invalid = sample_states(world, opts.states, rng)
    out: dict[str, tuple[float, float]] = {}

    def single(w, S):
        return lambda: [w.is_valid(q) for q in S]

    out["is_valid"] = tuple(_median_us(single(world, S), len(S), opts.repeats) for S in (valid, invalid))
    reps = max(1, opts.batch // len(valid) + 1)
    out["batch"] = tuple(_median_us(lambda B=np.tile(S, (reps, 1))[: opts.batch]: world.is_valid_batch(B),
                                    opts.batch, opts.repeats) for S in (valid, invalid))
    if backend == "kernel":
        fworld = World(scenario, backend="fcl")
        fworld.is_valid(scenario.start)  # build the fcl objects outside the timing
        out["fcl"] = tuple(_median_us(single(fworld, S), len(S), opts.repeats) for S in (valid, invalid))
    else:
        out["fcl"] = (math.nan, math.nan)

    # motions: from a valid state a short random step away (about 10 checked states each); the
    # valid column keeps only collision-free motions, the invalid column only colliding ones
    n = world.chain.n
    qa = np.repeat(valid, 4, axis=0)
    qb = qa + rng.normal(0, 1, qa.shape) * np.r_[0.15, 0.15, np.full(n, 0.08)]
    free = np.array([world.check_motion(a, b) for a, b in zip(qa, qb)])
    per_state, per_call = [], []
    for sel in (free, ~free):
        A, B = qa[sel][:200], qb[sel][:200]
        if len(A) == 0:
            per_state.append(math.nan)
            per_call.append(math.nan)
            continue
        # a colliding motion stops at its first invalid state (or batch); count the states checked
        before = world.checks
        for a, b in zip(A, B):
            world.check_motion(a, b)
        checked = world.checks - before

        def run(A=A, B=B):
            return [world.check_motion(a, b) for a, b in zip(A, B)]

        per_state.append(_median_us(run, checked, opts.repeats))
        per_call.append(_median_us(run, len(A), opts.repeats))
    out["motion"] = tuple(per_state)
    out["motion/call"] = tuple(per_call)
    out["certified/call"] = (math.nan, math.nan)
    if backend == "kernel":  # the same motions, certified instead of sampled (same verdict or stricter)
        cworld = World(scenario)
        calls = []
        for sel in (free, ~free):
            A, B = qa[sel][:200], qb[sel][:200]

            def run(A=A, B=B):
                return [cworld.certify_motion(a, b) for a, b in zip(A, B)]

            calls.append(_median_us(run, len(A), opts.repeats) if len(A) else math.nan)
        before = cworld.checks
        for a, b in zip(qa[free][:200], qb[free][:200]):
            cworld.check_motion(a, b)
        out["certified/call"] = tuple(calls)
        out["states/motion"] = ((cworld.checks - before) / max(1, min(200, int(free.sum()))),
                                float(np.mean(world.chain.steps_for(qa[free][:200], qb[free][:200]) + 1)))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--states", type=int, default=MicroOptions.states)
    ap.add_argument("--repeats", type=int, default=MicroOptions.repeats)
    ap.add_argument("--seed", type=int, default=MicroOptions.seed)
    ap.add_argument("items", nargs="*",
                    help="scenario files or suite names (default: the door and random-polygon worlds, 4R and 6R)")
    args = ap.parse_args(argv)
    opts = MicroOptions(states=args.states, repeats=args.repeats, seed=args.seed)
    if args.items:
        from bench.experiments import scenario_paths
        from scenarios import load

        worlds = [load(p) for p in scenario_paths(args.items)]
    else:
        worlds = [build(n) for build in (door_scenario, random_world) for n in (4, 6)]
    cols = ["is_valid", "batch", "fcl", "motion", "motion/call", "certified/call"]
    print(f"us per state (motion/call: per check_motion call; median of {opts.repeats}); each cell valid / invalid")
    print(f"{'scenario':<14}{'backend':>9}" + "".join(f"{c:>18}" for c in cols))
    ratios: dict[str, list[float]] = {c: [] for c in cols if c not in ("fcl", "certified/call")}
    kernel_rows: list[dict[str, tuple[float, float]]] = []
    for scenario in worlds:
        res = {b: measure(scenario, opts, b) for b in ("kernel", "shapely")}
        kernel_rows.append(res["kernel"])
        for b, row in res.items():
            print(f"{scenario.name:<14}{b:>9}" + "".join(f"{row[c][0]:>8.2f} /{row[c][1]:>7.2f} " for c in cols)
                  + (f"   states/motion certified {row['states/motion'][0]:.1f} "
                     f"vs sampled {row['states/motion'][1]:.1f}" if "states/motion" in row else ""))
        for c in ratios:
            ratios[c] += [res["shapely"][c][k] / res["kernel"][c][k] for k in (0, 1)
                          if math.isfinite(res["shapely"][c][k] / res["kernel"][c][k])]
        sys.stdout.flush()
    print("kernel, median over scenarios (valid / invalid): " + ", ".join(
        f"{c} {statistics.median(r[c][0] for r in kernel_rows):.2f} / "
        f"{statistics.median(r[c][1] for r in kernel_rows):.2f} us" for c in ("is_valid", "batch")))
    print("speed-up of the kernel over shapely (median over scenarios and valid/invalid): "
          + ", ".join(f"{c} {statistics.median(v):.1f}x" for c, v in ratios.items() if v))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
