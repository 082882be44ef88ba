"""Map import time and size, and what wsplan's decomposition then costs (the import target: <= 2 s for
a 1000 x 1700 cell map).

    python -m bench.experiments.map_import [--repeat 3] [--crops 4] [--json OUT.json]

Writes the 1000 x 1700 cell office floor of ``tools/make_maps.py --big`` (0.05 m cells, sensor
speckle) to a temporary folder, then measures:

* **import**, in this process: reading the map, covering it (:func:`scenarios.maps.cover_grid`)
  and the whole ``map`` generator (read, cover, start and goal), the caches cleared before each
  repeat; best and median of ``--repeat``; one warm-up first, so imports and compiled kernels are
  not counted;
* **cold**, the wall time of the command ``wsplan scenario from-map`` in a fresh process (its
  start-up included);
* **size and decomposition**, for the bundled maps (seed 1000 of their families) and for crops of
  the big map of growing size: obstacle polygons and vertices, and the wall time of ``wsplan
  decompose SCENARIO --out DIR`` (a subprocess: start-up and the figure included; the command on
  the smoke suite's door, timed the same way, is the start-up baseline) with its triangle and
  region counts.

Prints Markdown tables; ``--json`` also writes the numbers.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _wsplan() -> list[str]:
    return [sys.executable, "-m", "bench"]


def _timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t0


def import_times(path: Path, repeat: int) -> dict:
    """Best and median seconds of reading, covering and the whole generator on one map, in this process."""
    import numpy as np

    from scenarios.generators import generate
    from scenarios.generators.maps import _lattice, _prepare_cached
    from scenarios.maps import CoverOptions, cover_grid, default_tolerance, load_grid

    generate("map", 0, map=str(path))  # warm-up
    read, cover, whole = [], [], []
    for seed in range(repeat):
        _prepare_cached.cache_clear()
        _lattice.cache_clear()
        t0 = time.perf_counter()
        grid = load_grid(path)
        t1 = time.perf_counter()
        obstacles = cover_grid(grid, tuple(np.round(grid.extent, 4)),
                               CoverOptions(tolerance=default_tolerance(grid.resolution, 0.2)))
        t2 = time.perf_counter()
        _prepare_cached.cache_clear()
        _lattice.cache_clear()
        s = generate("map", seed, map=str(path))
        t3 = time.perf_counter()
        read.append(t1 - t0)
        cover.append(t2 - t1)
        whole.append(t3 - t2)

    def stats(v):
        return {"best_s": round(min(v), 3), "median_s": round(statistics.median(v), 3)}

    return {"cells": list(grid.cells.shape), "polygons": len(obstacles), "vertices": sum(len(p) for p in obstacles),
            "read": stats(read), "cover": stats(cover), "generator": stats(whole), "scenario": s.name}


def decompose_row(scenario_file: Path, out: Path) -> dict:
    """Polygon and vertex counts of a scenario and the wall time and counts of ``wsplan decompose`` on it."""
    import scenarios

    s = scenarios.load(scenario_file)
    seconds = _timed(_wsplan() + ["decompose", str(scenario_file), "--out", str(out)])
    counts = json.loads((out / "decomposition.json").read_text())["counts"]
    return {"scenario": s.name, "bounds": list(s.bounds), "polygons": len(s.obstacles),
            "vertices": sum(len(p) for p in s.obstacles), "decompose_s": round(seconds, 2), **counts}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="repeats of the in-process import (default 3)")
    ap.add_argument("--crops", type=int, default=4, help="crops of the big map, of 1/k of its width (default 4)")
    ap.add_argument("--json", metavar="OUT.json", help="also write the numbers to this file")
    args = ap.parse_args(argv)
    from scenarios.generators import generate
    from scenarios.model import save
    from scenarios.suites import SUITES_DIR

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        big = tmp / "big_office.yaml"
        subprocess.run([sys.executable, str(ROOT / "tools" / "make_maps.py"), "--big", str(big)], check=True,
                       capture_output=True)
        result = {"import": import_times(big, args.repeat)}
        result["cold_cli_s"] = round(_timed(_wsplan() + ["scenario", "from-map", str(big), "--seed", "1", "-o",
                                                          str(tmp / "big.json")]), 2)
        baseline = _timed(_wsplan() + ["decompose", str(SUITES_DIR / "smoke" / "smoke_door_4r.json"), "--out",
                                       str(tmp / "base")])
        result["decompose_baseline_s"] = round(baseline, 2)
        rows = []
        for name in ("office", "warehouse", "maze"):
            family = json.loads((SUITES_DIR / "maps" / f"map_{name}_4r.family.json").read_text())
            params = {**family["params"], "map": str(SUITES_DIR / "maps" / family["params"]["map"])}
            f = tmp / f"{name}.json"
            save(generate("map", 1000, **params), f)
            rows.append(decompose_row(f, tmp / f"dec_{name}"))
        x1 = 1700 * 0.05
        for k in range(args.crops, 0, -1):
            f = tmp / f"crop{k}.json"
            save(generate("map", 1, map=str(big), crop=[0.0, 0.0, round(x1 * (args.crops - k + 1) / args.crops, 2),
                                                         50.0]), f)
            rows.append(decompose_row(f, tmp / f"dec_crop{k}"))
        result["decompose"] = rows
    imp = result["import"]
    print(f"import of a {imp['cells'][0]} x {imp['cells'][1]} cell map: {imp['polygons']} polygons, "
          f"{imp['vertices']} vertices")
    print("\n| stage | best s | median s |\n|---|---|---|")
    for stage in ("read", "cover", "generator"):
        print(f"| {stage} | {imp[stage]['best_s']} | {imp[stage]['median_s']} |")
    print(f"\ncold `wsplan scenario from-map` (fresh process): {result['cold_cli_s']} s; "
          f"`wsplan decompose` start-up baseline (smoke door): {result['decompose_baseline_s']} s\n")
    keys = [k for k in rows[0] if k not in ("scenario", "bounds")]
    print("| scenario | bounds | " + " | ".join(keys) + " |\n|" + "---|" * (len(keys) + 2))
    for r in rows:
        print(f"| {r['scenario']} | {','.join(f'{v:g}' for v in r['bounds'])} | "
              + " | ".join(str(r[k]) for k in keys) + " |")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
