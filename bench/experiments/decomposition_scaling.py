"""Scaling of the workspace decomposition: decomposition, region graph and one disc
path query on random worlds of non-overlapping convex obstacles (3-8 vertices), and on worlds of
overlapping ones (rows ``5000ov``: 5,000 polygons dropped anywhere, most of them overlapping others;
the decomposition unions them first).

    .venv/bin/python -m bench.experiments.decomposition_scaling [--sizes 10 50 100 1000] [--seeds 5] \
        [--overlapping 5000]

A query is: the first topological path from a point near the lower-left corner to one near the
upper-right corner, then the corridor disc path along it (first query on that corridor, so it
includes building the corridor's free space).  "setup" is the per-radius part of
``DiscPathFinder`` (growing the obstacles).  The global visibility roadmap (``corridor=None``) is
timed for comparison on the small worlds only (it is O(V^2)).  Times are medians over seeds of
the best of several runs (the machine is shared), ms.  A query tries at most 10 topological paths.
The targets: decompose + graph + setup + query <= 20 ms at 50 obstacles; the decomposition
<= 20 ms at 50 obstacles and <= 1 s at 1000.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import shapely

from scenarios import from_json
from scenarios.geometry import DiscRoadmap
from wsplan.workspace.decomposition import decompose
from wsplan.workspace.disc_paths import DiscPathFinder
from wsplan.workspace.regions import build_region_graph
from wsplan.workspace.topology import topological_paths

WIDTH = 0.1
MAX_CORRIDORS = 10  # topological paths a query tries (a world of overlapping polygons may have no way through)


def random_world(n: int, seed: int, density: float = 0.2, max_vertices: int = 8, gap: float = 0.25):
    """n random convex polygons (radius <= 0.5) at least ``gap`` apart in a square sized for the
    given covered fraction.  Returns (polygons, bounds)."""
    rng = np.random.default_rng(seed)
    rad = 0.5
    side = float(np.sqrt(n * 0.5 * np.pi * rad**2 / density)) + 2 * rad
    placed: list[shapely.Polygon] = []
    tree_pts = np.zeros((0, 2))
    for _ in range(200 * n):
        if len(placed) == n:
            break
        c = rng.uniform(rad, side - rad, 2)
        if len(tree_pts) and np.min(np.linalg.norm(tree_pts - c, axis=1)) < 2 * rad + gap:
            continue  # centres 2 rad + gap apart: the polygons are at least gap apart
        k = int(rng.integers(3, max_vertices + 1))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        pts = c + np.c_[np.cos(ang), np.sin(ang)] * rng.uniform(0.4, 1.0, k)[:, None] * rad
        poly = shapely.Polygon(pts).convex_hull
        if poly.geom_type != "Polygon" or poly.area < 0.05:
            continue
        placed.append(poly)
        tree_pts = np.vstack([tree_pts, c])
    return [np.asarray(p.exterior.coords)[:-1] for p in placed], (0.0, 0.0, side, side)


def overlapping_world(n: int, seed: int, density: float = 0.8, keep_out: float = 2.0):
    """n random convex polygons (radius <= 0.8) dropped anywhere in a square sized for the given
    summed-area / box-area ratio (0.8: about 55 % of the box covered, below the ~68 % at which
    overlapping shapes close the free space off), so most of them overlap others; the corner squares of side
    ``keep_out`` at the lower left and upper right stay free (room for a start and a goal).
    Returns (polygons, bounds)."""
    rng = np.random.default_rng(seed)
    rad = 0.8
    side = float(np.sqrt(n * 0.5 * np.pi * rad**2 / density)) + 2 * keep_out
    corners = shapely.union_all([shapely.box(0, 0, keep_out, keep_out),
                                 shapely.box(side - keep_out, side - keep_out, side, side)])
    placed: list[np.ndarray] = []
    while len(placed) < n:
        c = rng.uniform(0, side, 2)
        k = int(rng.integers(3, 9))
        pts = c + rng.uniform(-rad, rad, (k, 2))
        poly = shapely.Polygon(pts).convex_hull
        if poly.geom_type != "Polygon" or poly.area < 0.02 or poly.intersects(corners):
            continue
        placed.append(np.asarray(poly.exterior.coords)[:-1])
    return placed, (0.0, 0.0, side, side)


def world_scenario(polys, bounds):
    return from_json({
        "format": "wsplan-scenario/1", "name": "random", "bounds": list(bounds),
        "obstacles": [{"polygon": p.tolist()} for p in polys],
        "robot": {"kind": "planar_chain", "links": [0.3], "width": WIDTH},
        "start": {"base": [0.1, 0.1], "angles": [0.0]}, "goal": {"base": [0.1, 0.1], "angles": [0.0]},
    }, check_states=False)


def free_point(finder: DiscPathFinder, lo, hi, rng) -> np.ndarray:
    for _ in range(10000):
        p = rng.uniform(lo, hi)
        if finder.is_free(p):
            return p
    raise RuntimeError("no free point")


def best_of(fn, repeats: int):
    """(minimum wall time, last result) of ``repeats`` calls: the machine is shared, so the minimum
    is the least disturbed measurement."""
    best, out = np.inf, None
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def run_one(n: int, seed: int, with_global: bool, repeats: int, overlapping: bool = False) -> dict[str, float]:
    polys, bounds = (overlapping_world if overlapping else random_world)(n, seed)
    scenario = world_scenario(polys, bounds)
    side = bounds[2]
    t_dec, dec = best_of(lambda: decompose(scenario), repeats)
    t_graph, graph = best_of(lambda: build_region_graph(dec), repeats)
    t_setup, finder = best_of(lambda: DiscPathFinder(scenario, WIDTH / 2, graph), repeats)
    rng = np.random.default_rng(seed + 1000)
    a = free_point(finder, [0, 0], [0.1 * side] * 2, rng)
    b = free_point(finder, [0.9 * side] * 2, [side] * 2, rng)

    def query():
        f = DiscPathFinder(scenario, WIDTH / 2, graph)  # fresh: no corridor cached
        t = time.perf_counter()
        for k, corridor in enumerate(topological_paths(graph, a, b, WIDTH)):
            length, _ = f.path(a, b, corridor)
            if np.isfinite(length) or k + 1 == MAX_CORRIDORS:
                break
        return time.perf_counter() - t, length, f.segment_tests

    t_query, (length, tests) = np.inf, (np.inf, 0)
    for _ in range(repeats):
        t, length, tests = query()
        t_query = min(t_query, t)
    out = dict(decompose=t_dec, graph=t_graph, setup=t_setup, query=t_query,
               total=t_dec + t_graph + t_setup + t_query, triangles=dec.n_triangles, regions=len(graph.regions),
               tests=tests, length=length)
    if with_global:
        t_glob, (lg, _) = best_of(lambda: DiscRoadmap.build(scenario.obstacles, scenario.bounds, WIDTH / 2,
                                                            conservative=True).shortest_path(a, b), 1)
        out["global"] = t_glob
        out["ratio"] = length / lg
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10, 50, 100, 1000])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=5, help="best of this many runs per seed")
    ap.add_argument("--global-max", type=int, default=50, help="time the global roadmap up to this many obstacles")
    ap.add_argument("--overlapping", type=int, nargs="*", default=[5000],
                    help="sizes of the worlds of overlapping polygons (best of 1 run per seed)")
    args = ap.parse_args(argv)
    head = (f"{'obstacles':>9} {'triangles':>9} {'regions':>7} {'decompose':>9} {'graph':>7} {'setup':>6} "
            f"{'query':>7} {'total':>7} {'seg.tests':>9} {'global VG':>9} {'corr/glob':>9}")
    print(f"medians over {args.seeds} seeds of the best of {args.repeats} runs (2 at 1000 obstacles, "
          f"1 for overlapping), ms, width {WIDTH}")
    print(head)
    cases = [(n, False) for n in args.sizes] + [(n, True) for n in args.overlapping]
    for n, overlapping in cases:
        repeats = 1 if overlapping else args.repeats if n < 1000 else 2
        with_global = n <= args.global_max and not overlapping
        rows = [run_one(n, s, with_global, repeats, overlapping) for s in range(args.seeds)]
        med = {k: statistics.median(r[k] for r in rows) for k in rows[0]}
        ms = {k: 1e3 * med[k] for k in ("decompose", "graph", "setup", "query", "total")}
        glob = f"{1e3 * med['global']:9.1f}" if "global" in med else f"{'-':>9}"
        ratio = f"{med['ratio']:9.3f}" if "ratio" in med else f"{'-':>9}"
        label = f"{n}ov" if overlapping else f"{n}"
        print(f"{label:>9} {med['triangles']:9.0f} {med['regions']:7.0f} {ms['decompose']:9.2f} {ms['graph']:7.2f} "
              f"{ms['setup']:6.2f} {ms['query']:7.2f} {ms['total']:7.2f} {med['tests']:9.0f} {glob} {ratio}")


if __name__ == "__main__":
    main()
