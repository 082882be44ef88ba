"""Instance generation time of a suite's families (the issue's target: median <= 50 ms per instance).

    python -m bench.experiments.generation_time [--suite families] [--seeds K] [--family NAME ...] [--cpu]

Measures, for every seed of every ``*.family.json`` of the suite (or its first K seeds; or only the
families named), the wall time (with ``--cpu`` the CPU time of this process, which other work on a
shared core disturbs less) of :func:`scenarios.family.build_instance` in this one process: the generator with every
certificate check, validation of the result through the file parser, and serialization to the
instance's file text -- what ``wsplan bench`` and ``wsplan scenario expand`` pay per instance.
Skipped seeds (no valid instance) are timed too, since their failed attempts cost the same.
One warm-up instance is built first so that imports and compiled kernels are not counted.
Prints the median and 90th percentile per family and the median over all instances.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def measure(suite: str, seeds: int | None, names: list[str] | None = None,
            clock=time.perf_counter) -> tuple[list[tuple[str, np.ndarray, int]], np.ndarray]:
    """Per family (name, times in seconds, skipped count), and all times together."""
    from scenarios.family import SkippedSeed, build_instance, load_family
    from scenarios.suites import family_paths

    families = [f for f in map(load_family, family_paths(suite)) if not names or f.name in names]
    if not families:
        raise SystemExit(f"{suite}: no family files" + (f" named {', '.join(names)}" if names else ""))
    build_instance(families[0], families[0].first_seed)  # warm-up: imports, numba kernels
    per = []
    for fam in families:
        times, skipped = [], 0
        for seed in list(fam.seeds)[:seeds]:
            t0 = clock()
            item = build_instance(fam, seed)
            times.append(clock() - t0)
            skipped += isinstance(item, SkippedSeed)
        per.append((fam.name, np.asarray(times), skipped))
    return per, np.concatenate([t for _, t, _ in per])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--suite", default="families", help="bundled suite name or folder (default families)")
    ap.add_argument("--seeds", type=int, default=None, help="only the first K seeds of each family (default all)")
    ap.add_argument("--family", action="append", help="only this family (repeatable; default all)")
    ap.add_argument("--cpu", action="store_true", help="CPU time of this process instead of wall time")
    args = ap.parse_args(argv)
    per, every = measure(args.suite, args.seeds, args.family, time.process_time if args.cpu else time.perf_counter)
    print(f"{'family':18s} {'instances':>9s} {'skipped':>7s} {'median ms':>9s} {'p90 ms':>8s}")
    for name, t, skipped in per:
        print(f"{name:18s} {len(t):9d} {skipped:7d} {1e3 * np.median(t):9.1f} {1e3 * np.percentile(t, 90):8.1f}")
    print(f"{'ALL':18s} {len(every):9d} {sum(s for *_, s in per):7d} {1e3 * np.median(every):9.1f} "
          f"{1e3 * np.percentile(every, 90):8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
