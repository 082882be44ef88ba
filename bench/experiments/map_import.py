"""Map import time and size, and what wsplan's decomposition then costs (the import target: <= 2 s for
a 1000 x 1700 cell map).

    python -m bench.experiments.map_import [--repeat 3] [--crop-widths W ...] [--timeout S] [--memory-limit MB]

Writes the two 1000 x 1700 cell timing maps of ``tools/make_maps.py`` to a temporary folder (an
office floor of 0.05 m cells with sensor speckle, ``--big``; a 10 x 17 maze of 0.05 m cells,
``--big-maze``), then measures:

* **import**, in this process, of each big map and of the bundled maps: reading the map, covering
  it (:func:`scenarios.maps.cover_grid`) and the whole ``map`` generator (read, cover, start and
  goal), the caches cleared before each repeat; best and median of ``--repeat``; one warm-up
  first, so imports and compiled kernels are not counted;
* **cold**, the wall time of the command ``wsplan scenario from-map`` on the big office in a fresh
  process (its start-up included);
* **size and decomposition**, for the bundled maps (seed 1000 of their families) and for crops of
  both big maps of growing width (``--crop-widths``, the full height): obstacle polygons and
  vertices, and the wall time and peak resident memory of ``wsplan decompose SCENARIO --out DIR``
  (a subprocess: start-up and the figure included; the command on the smoke suite's door, timed
  the same way, is the start-up baseline) with its triangle, region and edge counts.  A run over
  ``--timeout`` seconds or ``--memory-limit`` MB is stopped, and its row says which.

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


def _watched(cmd: list[str], timeout_s: float, memory_mb: float) -> tuple[str, float, float | None, str]:
    """Run ``cmd``, killed above ``memory_mb`` resident or after ``timeout_s``: (status, seconds, peak MB,
    standard output; a few lines at most).

    The decomposition of a map with hundreds of obstacles can take many gigabytes; on a shared
    machine the watchdog stops it, and the row says so, instead of the machine swapping.
    """
    from bench.worker import status_kb

    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    status, peak_kb = "ok", None
    while proc.poll() is None:
        rss = status_kb("VmRSS", f"/proc/{proc.pid}/status")
        peak_kb = status_kb("VmHWM", f"/proc/{proc.pid}/status") or peak_kb
        if rss is not None and rss > memory_mb * 1024:
            status = f"over {memory_mb:g} MB"
        elif time.perf_counter() - t0 > timeout_s:
            status = f"over {timeout_s:g} s"
        if status != "ok":
            proc.kill()
            proc.wait()
            break
        time.sleep(0.05)
    seconds = time.perf_counter() - t0
    if status == "ok" and proc.returncode != 0:
        status = f"exit {proc.returncode}"
    return status, seconds, None if peak_kb is None else round(peak_kb / 1024), proc.stdout.read()


def stage_times(scenario_file: str) -> None:
    """Print, as JSON, the seconds of wsplan's decomposition and region graph of a scenario (run by
    :func:`decompose_row` in a watched subprocess), with the triangle and region counts."""
    import scenarios
    from wsplan.workspace.decomposition import decompose
    from wsplan.workspace.regions import build_region_graph

    s = scenarios.load(scenario_file)
    decompose(scenarios.load(ROOT / "tests" / "door_4r.json"))  # warm-up: imports and compiled kernels
    t0 = time.perf_counter()
    d = decompose(s)
    t1 = time.perf_counter()
    g = build_region_graph(d)
    t2 = time.perf_counter()
    print(json.dumps({"decomposition_ms": round(1000 * (t1 - t0), 1), "region_graph_ms": round(1000 * (t2 - t1), 1),
                      "triangles": len(d.triangles), "regions": len(g.regions)}))


def import_times(path: Path, repeat: int, **params) -> dict:
    """Best and median seconds of reading, covering and the whole generator on one map, in this process."""
    import numpy as np

    from scenarios.generators import generate
    from scenarios.generators.maps import _lattice, _prepare_cached
    from scenarios.maps import CoverOptions, cover_grid, default_tolerance, load_grid

    cell_size = params.get("cell_size")
    generate("map", 0, map=str(path), **params)  # warm-up
    read, cover, whole = [], [], []
    for seed in range(repeat):
        _prepare_cached.cache_clear()
        _lattice.cache_clear()
        t0 = time.perf_counter()
        grid = load_grid(path, cell_size)
        t1 = time.perf_counter()
        obstacles = cover_grid(grid, tuple(np.round(grid.extent, 4)),
                               CoverOptions(tolerance=default_tolerance(grid.resolution, 0.2)))
        t2 = time.perf_counter()
        _prepare_cached.cache_clear()
        _lattice.cache_clear()
        generate("map", seed, map=str(path), **params)
        t3 = time.perf_counter()
        read.append(t1 - t0)
        cover.append(t2 - t1)
        whole.append(t3 - t2)

    def stats(v):
        return {"best_s": round(min(v), 3), "median_s": round(statistics.median(v), 3)}

    return {"map": path.name, "cells": list(grid.cells.shape), "polygons": len(obstacles),
            "vertices": sum(len(p) for p in obstacles), "read": stats(read), "cover": stats(cover),
            "generator": stats(whole)}


def decompose_row(scenario_file: Path, out: Path, timeout_s: float, memory_mb: float) -> dict:
    """Polygon and vertex counts of a scenario, the times of wsplan's decomposition and region graph on
    it, and the wall time and peak memory of the whole ``wsplan decompose`` command."""
    import scenarios

    s = scenarios.load(scenario_file)
    status, _, _, text = _watched([sys.executable, "-c", "import sys; from bench.experiments.map_import import "
                                   "stage_times; stage_times(sys.argv[1])", str(scenario_file)], timeout_s, memory_mb)
    stages = json.loads(text) if status == "ok" else {"decomposition_ms": status}
    status, seconds, peak_mb, _ = _watched(_wsplan() + ["decompose", str(scenario_file), "--out", str(out)],
                                           timeout_s, memory_mb)
    return {"scenario": s.name, "bounds": list(s.bounds), "polygons": len(s.obstacles),
            "vertices": sum(len(p) for p in s.obstacles), "triangles": stages.get("triangles"),
            "regions": stages.get("regions"), "decomposition_ms": stages["decomposition_ms"],
            "region_graph_ms": stages.get("region_graph_ms"), "command": status, "command_s": round(seconds, 2),
            "command_peak_mb": peak_mb}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="repeats of the in-process import (default 3)")
    ap.add_argument("--crop-widths", type=float, nargs="+", default=[2.5, 5.0, 10.0, 20.0, 40.0, 85.0],
                    help="widths in metres of the crops of each big map (full height) that are decomposed "
                         "(default 2.5 5 10 20 40 85; 85 is the whole map)")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds before a decomposition is stopped")
    ap.add_argument("--memory-limit", type=float, default=3000.0,
                    help="MB resident above which a decomposition is stopped (default 3000)")
    ap.add_argument("--json", metavar="OUT.json", help="also write the numbers to this file")
    args = ap.parse_args(argv)
    from scenarios.generators import generate
    from scenarios.model import save
    from scenarios.suites import SUITES_DIR

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        big = {"office": tmp / "big_office.yaml", "maze": tmp / "big_maze.yaml"}
        subprocess.run([sys.executable, str(ROOT / "tools" / "make_maps.py"), "--big", str(big["office"]),
                        "--big-maze", str(big["maze"])], check=True, capture_output=True)
        families = {name: json.loads((SUITES_DIR / "maps" / f"map_{name}_4r.family.json").read_text())
                    for name in ("office", "warehouse", "maze")}
        bundled = {name: {**f["params"], "map": SUITES_DIR / "maps" / f["params"]["map"]}
                   for name, f in families.items()}
        imports = [import_times(path, args.repeat) for path in big.values()]
        for params in bundled.values():
            extra = {k: v for k, v in params.items() if k == "cell_size"}
            imports.append(import_times(params["map"], args.repeat, **extra))
        result = {"import": imports}
        result["cold_cli_s"] = round(_timed(_wsplan() + ["scenario", "from-map", str(big["office"]), "--seed", "1",
                                                          "-o", str(tmp / "big.json")]), 2)
        baseline = _timed(_wsplan() + ["decompose", str(SUITES_DIR / "smoke" / "smoke_door_4r.json"), "--out",
                                       str(tmp / "base")])
        result["decompose_baseline_s"] = round(baseline, 2)
        rows = []
        for name, params in bundled.items():
            f = tmp / f"{name}.json"
            save(generate("map", 1000, **{**params, "map": str(params["map"])}), f)
            rows.append(decompose_row(f, tmp / f"dec_{name}", args.timeout, args.memory_limit))
        height = 1000 * 0.05
        for name, path in big.items():
            for width in args.crop_widths:
                f = tmp / f"crop_{name}_{width:g}.json"
                save(generate("map", 1, map=str(path), crop=[0.0, 0.0, width, height],
                              name=f"big_{name}_{width:g}m"), f)
                rows.append(decompose_row(f, tmp / f"dec_{f.stem}", args.timeout, args.memory_limit))
                print(rows[-1], file=sys.stderr, flush=True)  # progress: the long rows come last
        result["decompose"] = rows
    print("| map | cells | polygons | vertices | read s (best / median) | cover s | generator s |\n"
          "|---|---|---|---|---|---|---|")
    for imp in result["import"]:
        print(f"| {imp['map']} | {imp['cells'][0]} x {imp['cells'][1]} | {imp['polygons']} | {imp['vertices']} | "
              + " | ".join(f"{imp[k]['best_s']} / {imp[k]['median_s']}" for k in ("read", "cover", "generator"))
              + " |")
    print(f"\ncold `wsplan scenario from-map` on the big office (fresh process): {result['cold_cli_s']} s; "
          f"`wsplan decompose` start-up baseline (smoke door): {result['decompose_baseline_s']} s\n")
    keys = [k for k in rows[0] if k not in ("scenario", "bounds")]
    print("| scenario | bounds | " + " | ".join(keys) + " |\n|" + "---|" * (len(keys) + 2))
    for r in rows:
        print(f"| {r['scenario']} | {','.join(f'{v:g}' for v in r['bounds'])} | "
              + " | ".join("–" if r[k] is None else str(r[k]) for k in keys) + " |")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
