"""Workspace decomposition, regions, topological paths and disc paths (issue 4)."""

from __future__ import annotations

import heapq
import json
import math

import numpy as np
import pytest
import shapely

from scenarios import ScenarioError, from_json
from scenarios.geometry import grow_radius
from wsplan.workspace.decomposition import decompose
from wsplan.workspace.disc_paths import DiscPathFinder, DiscPathOptions
from wsplan.workspace.regions import build_region_graph, decode_label, godel_label, nth_prime
from wsplan.workspace.topology import topological_paths


def world(obstacles, bounds=(0, 0, 10, 10), width=0.2, start=(0.5, 0.5), goal=(9.5, 9.5)):
    return from_json({
        "format": "wsplan-scenario/1", "name": "t", "bounds": list(bounds),
        "obstacles": [{"polygon": [list(map(float, p)) for p in poly]} for poly in obstacles],
        "robot": {"kind": "planar_chain", "links": [0.3], "width": width},
        "start": {"base": list(start), "angles": [0.0]}, "goal": {"base": list(goal), "angles": [0.0]},
    }, check_states=False)


def square(cx, cy, h):
    return [(cx - h, cy - h), (cx + h, cy - h), (cx + h, cy + h), (cx - h, cy + h)]


def random_convex_world(seed, n=6, side=8.0):
    rng = np.random.default_rng(seed)
    polys, centres = [], []
    while len(polys) < n:
        c = rng.uniform(1.0, side - 1.0, 2)
        if centres and np.min(np.linalg.norm(np.array(centres) - c, axis=1)) < 2.0:
            continue
        ang = np.sort(rng.uniform(0, 2 * np.pi, rng.integers(3, 7)))
        pts = c + np.c_[np.cos(ang), np.sin(ang)] * rng.uniform(0.3, 0.8)
        hull = shapely.Polygon(pts).convex_hull
        if hull.area < 0.05:
            continue
        polys.append(np.asarray(hull.exterior.coords)[:-1])
        centres.append(c)
    return world(polys, bounds=(0, 0, side, side), width=0.3)


# ----------------------------------------------------------------------------- decomposition


C_WALL = [(2, 2), (8, 2), (8, 8), (2, 8), (2, 6.5), (2.2, 6.5), (2.2, 7.8), (7.8, 7.8), (7.8, 2.2), (2.2, 2.2),
          (2.2, 3.5), (2, 3.5)]  # a thin C-shaped wall (thickness 0.2) opening to the left


@pytest.mark.parametrize("obstacles", [
    [],
    [square(5, 5, 1)],
    [[(2, 2), (6, 2), (6, 6), (5, 6), (5, 3), (3, 3), (3, 6), (2, 6)]],  # a U: its bay is free space
    [C_WALL],
    [square(3, 3, 1), square(5, 3, 1), square(8, 8, 0.5)],  # two touching squares merge
    [square(3, 3, 1), square(3.5, 3.6, 1), [(3, 2), (6, 2), (4, 5)]],  # three overlapping polygons
    [[(-1, 4), (3, 4), (3, 5), (-1, 5)], square(7, 7, 1.5)],  # sticks out of the box
], ids=["empty", "one", "concave", "c_wall", "touching", "overlapping", "outside"])
def test_triangles_cover_the_free_space_exactly(obstacles):
    s = world(obstacles)
    d = decompose(s)
    box = shapely.box(*s.bounds)
    solid = shapely.union_all([shapely.Polygon(p) for p in obstacles]) if obstacles else shapely.Polygon()
    free = box.difference(solid)  # the free space as it is: no hulls
    assert d.triangle_areas().sum() == pytest.approx(free.area, rel=1e-12, abs=1e-12)
    tri = shapely.union_all(shapely.polygons(d.vertices[d.triangles]))
    assert tri.symmetric_difference(free).area < 1e-9
    # every triangle is in the free space and counter-clockwise
    P = d.vertices[d.triangles]
    u, v = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    assert (cross > 0).all()
    # every free point is in a triangle and a region
    g = build_region_graph(d)
    rng = np.random.default_rng(0)
    pts = [p for p in rng.uniform(0, 10, (300, 2)) if free.contains(shapely.Point(p))]
    assert all(g.locate(p) is not None for p in pts)
    assert sorted(np.concatenate([r.triangles for r in g.regions]).tolist()) == list(range(d.n_triangles))


def test_merging_and_vertex_obstacles():
    s = world([square(3, 3, 1), square(5, 3, 1), square(8, 8, 0.5)])
    d = decompose(s)
    assert d.groups == [(0, 1), (2,)]
    assert d.solid_ids.tolist() == [0, 2]
    assert d.obstacle_solid.tolist() == [0, 0, 1]
    assert set(d.vertex_obstacle.tolist()) == {-1, 0, 2}  # a vertex gets the id of the merged obstacle it lies on
    corners = np.array([[0, 0], [10, 0], [10, 10], [0, 10]])
    for c in corners:
        assert d.vertex_obstacle[np.flatnonzero((d.vertices == c).all(1))[0]] == -1


def test_overlapping_obstacles_are_one_obstacle():
    # a cross of two overlapping bars: the notches between the bars are one-obstacle bays, and the
    # crossing points of the outlines are vertices of the merged obstacle
    s = world([[(2, 4), (8, 4), (8, 6), (2, 6)], [(4, 2), (6, 2), (6, 8), (4, 8)]])
    d = decompose(s)
    assert d.groups == [(0, 1)] and len(d.solids) == 1
    assert set(d.vertex_obstacle.tolist()) == {-1, 0}
    for crossing in [(4, 4), (6, 4), (6, 6), (4, 6)]:
        assert d.vertex_obstacle[np.flatnonzero((d.vertices == crossing).all(1))[0]] == 0
    g = build_region_graph(d)
    assert [r.obstacles for r in g.regions] == [(-1, 0)]


def test_channel_between_interlocking_obstacles_stays_free():
    # two combs whose hulls overlap: the channel between them is free space like any other
    top = [(3, 10), (3, 5), (5, 5), (5, 7), (7, 7), (7, 5), (9, 5), (9, 10)]
    bottom = [(3, 0), (3, 4), (6, 4), (6, 6), (6.5, 6), (6.5, 4), (9, 4), (9, 0)]
    s = world([top, bottom], start=(1, 5), goal=(9.5, 5))
    d = decompose(s)
    assert d.groups == [(0,), (1,)]
    assert d.locate((4, 4.5)) >= 0  # in the channel
    g = build_region_graph(d)
    paths = list(topological_paths(g, (1, 5), (9.5, 5), 0.2))
    assert paths
    length, P = DiscPathFinder(s).path((1, 5), (9.5, 5), paths[0])
    assert math.isfinite(length) and clearance_of(s, P) >= 0.1 * (1 - 1e-7)


def test_bay_of_a_concave_obstacle_is_a_region():
    u = [(2, 2), (6, 2), (6, 6), (5, 6), (5, 3), (3, 3), (3, 6), (2, 6)]
    s = world([u])
    g = build_region_graph(decompose(s))
    inside_bay = (4.0, 5.0)
    r = g.locate(inside_bay)
    assert r is not None and r == g.locate_nearest(inside_bay)
    assert r == g.locate((4.0, 6.2))  # the bay is folded into the region across its mouth
    assert g.regions[r].obstacles == (-1, 0)
    assert g.locate((2.5, 4.0)) is None and g.locate_nearest((2.5, 4.0)) is not None  # inside the obstacle


def test_start_inside_a_thin_c_wall_has_a_disc_path_out():
    s = world([C_WALL], start=(5, 5), goal=(9.5, 9.5))
    g = build_region_graph(decompose(s))
    start = g.locate((5, 5))
    assert start is not None
    assert shapely.Point(5, 5).within(shapely.Polygon(C_WALL).convex_hull)  # what the hulls used to swallow
    finder = DiscPathFinder(s, graph=g)
    for corridor in topological_paths(g, (5, 5), (9.5, 9.5), s.robot.width):
        length, P = finder.path((5, 5), (9.5, 9.5), corridor)
        if math.isfinite(length):
            break
    assert math.isfinite(length) and clearance_of(s, P) >= s.robot.radius * (1 - 1e-7)
    assert P[:, 0].min() < 2.0  # out through the mouth on the left, not through the wall


# ----------------------------------------------------------------------------- labels and regions


def test_godel_labels_round_trip():
    assert [nth_prime(i) for i in range(6)] == [2, 3, 5, 7, 11, 13]
    assert godel_label([-1]) == 2 * 3
    assert godel_label([-1, 0]) == 4 * 3 * 5
    assert godel_label([0, 1, 2]) == 8 * 5 * 7 * 11
    for obs in [(-1,), (-1, 0), (3, 7), (-1, 2, 5, 9), tuple(range(40))]:
        assert decode_label(godel_label(obs)) == obs
    assert nth_prime(1000) == 7927


def test_one_obstacle_is_one_ring_region():
    g = build_region_graph(decompose(world([square(5, 5, 1)])))
    assert len(g.regions) == 1 and g.edges == []
    r = g.regions[0]
    assert r.obstacles == (-1, 0) and r.label == 60
    assert len(r.triangles) == g.decomposition.n_triangles


def test_empty_box_is_one_boundary_region():
    g = build_region_graph(decompose(world([])))
    assert [(r.obstacles, r.label) for r in g.regions] == [((-1,), 6)]


def test_two_obstacles_corridor_and_junctions():
    # two bars with a gap between them: the gap is a two-obstacle corridor joined by junctions
    s = world([[(1, 4), (4.5, 4), (4.5, 6), (1, 6)], [(5.5, 4), (9, 4), (9, 6), (5.5, 6)]])
    g = build_region_graph(decompose(s))
    labels = sorted(r.label for r in g.regions)
    corridor = [r for r in g.regions if r.obstacles == (0, 1)]
    assert len(corridor) == 1 and corridor[0].label == 4 * 5 * 7
    junctions = [r for r in g.regions if r.junction]
    assert junctions and all(r.obstacles == (-1, 0, 1) for r in junctions)
    assert all(o in ((-1, 0), (-1, 1), (0, 1), (-1, 0, 1)) for o in (r.obstacles for r in g.regions))
    # the gap is the narrowest portal: width 1 between the facing corners
    gap = [e for e in g.edges if corridor[0].id in (e.a, e.b)]
    assert len(gap) == 2 and all(e.clearance == pytest.approx(1.0) for e in gap)
    assert labels == sorted(godel_label(r.obstacles) for r in g.regions)
    # the graph is connected and symmetric
    for e in g.edges:
        assert e.b in g.neighbors(e.a) and e.a in g.neighbors(e.b)


def test_three_obstacle_junction():
    # three triangles around a central free spot: the centre is adjacent to all three
    s = world([[(2, 6), (4, 6), (3, 9)], [(6, 6), (8, 6), (7, 9)], [(4, 2), (6, 2), (5, 4.5)]])
    g = build_region_graph(decompose(s))
    centre = g.locate((5, 5.6))
    r = g.regions[centre]
    assert {0, 1, 2} <= set(r.obstacles) and r.junction
    assert r.label == godel_label(r.obstacles) and decode_label(r.label) == r.obstacles
    # all three pairwise gaps between the obstacles are corridors adjacent to the junction region
    pair_regions = {r2.obstacles for r2 in g.regions if len(r2.obstacles) == 2 and -1 not in r2.obstacles}
    assert pair_regions == {(0, 1), (0, 2), (1, 2)}


# ----------------------------------------------------------------------------- topology


def door_world(gap, width=0.2):
    lo, hi = 4.0 - gap / 2, 4.0 + gap / 2
    return world([[(5.8, 0), (6.2, 0), (6.2, lo), (5.8, lo)], [(5.8, hi), (6.2, hi), (6.2, 8), (5.8, 8)]],
                 bounds=(0, 0, 12, 8), width=width, start=(1, 4), goal=(11, 4))


def test_narrow_door_is_never_crossed_wide_one_is():
    for gap, crossed in ((0.19, False), (0.21, True)):
        s = door_world(gap)
        g = build_region_graph(decompose(s))
        door = [e for e in g.edges if e.clearance < 1.0]
        assert door and all(e.clearance == pytest.approx(gap) for e in door)
        paths = list(topological_paths(g, (1, 4), (11, 4), width=0.2))
        assert bool(paths) == crossed
        for p in paths:
            for a, b in zip(p, p[1:]):
                assert g.portal(a, b).clearance >= 0.2


def test_paths_are_loopless_and_in_cost_order():
    s = world([square(2.5, 2.5, 0.8), square(5, 5, 0.8), square(7.5, 7.5, 0.8), square(2.5, 7.5, 0.8),
               square(7.5, 2.5, 0.8)])
    g = build_region_graph(decompose(s))
    paths = []
    for p in topological_paths(g, (0.5, 0.5), (9.5, 9.5), 0.2):
        paths.append(p)
        if len(paths) == 12:
            break
    assert len(paths) == 12 and len({tuple(p) for p in paths}) == 12
    start, goal = g.locate((0.5, 0.5)), g.locate((9.5, 9.5))

    def cost(p):  # recomputed independently: start -> crossings -> goal
        pos = {r.id: r.point for r in g.regions}
        pos[start], pos[goal] = np.array([0.5, 0.5]), np.array([9.5, 9.5])
        return sum(np.linalg.norm(pos[a] - g.portal(a, b).crossing) + np.linalg.norm(g.portal(a, b).crossing - pos[b])
                   for a, b in zip(p, p[1:]))

    costs = [cost(p) for p in paths]
    assert all(c1 <= c2 + 1e-9 for c1, c2 in zip(costs, costs[1:]))
    for p in paths:
        assert p[0] == start and p[-1] == goal and len(set(p)) == len(p)
        assert all(b in g.neighbors(a) for a, b in zip(p, p[1:]))


# ----------------------------------------------------------------------------- disc paths


def brute_force_length(s, r, a, b):
    """Shortest path on the full visibility graph of the corners of the conservatively grown
    obstacles, written from scratch: every pair tested, Dijkstra with a heap."""
    R = grow_radius(r, True)
    xmin, ymin, xmax, ymax = s.bounds
    box = shapely.box(xmin + r, ymin + r, xmax - r, ymax - r)
    grown = shapely.union_all([shapely.Polygon(p).buffer(R, quad_segs=3) for p in s.obstacles])
    corners = []
    for poly in shapely.get_parts(grown):
        for ring in [poly.exterior, *poly.interiors]:
            corners += list(np.asarray(ring.coords)[:-1])
    pts = [np.asarray(a), np.asarray(b)] + [c for c in corners if box.covers(shapely.Point(c))]
    inner = grown.buffer(-1e-9, join_style="mitre")

    def ok(p, q):
        line = shapely.LineString([p, q])
        return box.covers(line) and not inner.intersects(line)

    n = len(pts)
    dist = [math.inf] * n
    dist[0] = 0.0
    heap, done = [(0.0, 0)], set()
    while heap:
        d, u = heapq.heappop(heap)
        if u in done:
            continue
        done.add(u)
        if u == 1:
            return d
        for v in range(n):
            if v not in done and ok(pts[u], pts[v]):
                nd = d + float(np.linalg.norm(pts[u] - pts[v]))
                if nd < dist[v]:
                    dist[v] = nd
                    heapq.heappush(heap, (nd, v))
    return math.inf


def clearance_of(s, P):
    obstacles = shapely.union_all([shapely.Polygon(p) for p in s.obstacles])
    line = shapely.LineString(P)
    xmin, ymin, xmax, ymax = s.bounds
    wall = min(P[:, 0].min() - xmin, xmax - P[:, 0].max(), P[:, 1].min() - ymin, ymax - P[:, 1].max())
    return min(obstacles.distance(line), wall)


@pytest.mark.parametrize("seed", range(4))
def test_disc_paths_clear_and_optimal(seed):
    s = random_convex_world(seed)
    r = s.robot.radius
    finder = DiscPathFinder(s)
    g = finder.graph
    everything = list(range(len(g.regions)))
    rng = np.random.default_rng(seed)
    R = grow_radius(r, True)
    grown = shapely.union_all([shapely.Polygon(p).buffer(R * 1.01) for p in s.obstacles])
    checked = 0
    while checked < 3:
        a, b = rng.uniform(0.3, 7.7, (2, 2))
        if grown.intersects(shapely.MultiPoint([a, b])):
            continue  # keep both end points outside the conservative margin: the brute force's setting
        checked += 1
        expected = brute_force_length(s, r, a, b)
        for corridor in (None, everything):
            length, P = finder.path(a, b, corridor)
            assert length == pytest.approx(expected, abs=1e-6)
            assert np.allclose(P[0], a) and np.allclose(P[-1], b)
            assert np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1)) == pytest.approx(length, abs=1e-9)
            assert clearance_of(s, P) >= r * (1 - 1e-7)
        for corridor in _first(topological_paths(g, a, b, s.robot.width), 3):
            length, P = finder.path(a, b, corridor)
            if math.isfinite(length):
                assert length >= expected - 1e-9
                assert clearance_of(s, P) >= r * (1 - 1e-7)
                # it stays in the corridor (grown by the regions of its end points)
                allowed = g.corridor_polygon(set(corridor) | {g.locate(a), g.locate(b)})
                assert allowed.buffer(1e-7).covers(shapely.LineString(P))


def _first(it, k):
    out = []
    for x in it:
        out.append(x)
        if len(out) == k:
            break
    return out


@pytest.mark.parametrize("global_search", ["roadmap", "lazy"])  # the planner's paths without a corridor are "lazy"
def test_disc_path_through_a_door_and_end_points_in_the_margin(global_search):
    s = door_world(0.44)
    options = DiscPathOptions(global_search=global_search)
    finder = DiscPathFinder(s, options=options)
    r = s.robot.radius
    # (5.5, 3.78 - 1.02 r) is free (clearance 1.02 r) but inside the conservative grown obstacles
    a = np.array([5.8 - 1.02 * r, 2.0])
    assert finder.is_free(a)
    b = np.array([11.0, 4.0])
    corridor = next(topological_paths(finder.graph, a, b, s.robot.width))
    for cor in (corridor, None):
        length, P = finder.path(a, b, cor)
        assert math.isfinite(length)
        assert clearance_of(s, P) >= r * (1 - 1e-7)
    assert not finder.is_free([5.8 - 0.9 * r, 2.0])
    assert finder.path([5.8 - 0.9 * r, 2.0], b)[0] == math.inf
    # through a door narrower than the disc: no path at all
    narrow = DiscPathFinder(door_world(0.19), options=options)
    length, P = narrow.path([1, 4], [11, 4])
    assert length == math.inf and P.shape == (0, 2)


def test_queries_reuse_the_decomposition(monkeypatch):
    s = random_convex_world(7)
    finder = DiscPathFinder(s)
    g = finder.graph
    import wsplan.workspace.decomposition as dmod
    import wsplan.workspace.regions as rmod

    def boom(*args, **kwargs):
        raise AssertionError("rebuilt")

    monkeypatch.setattr(dmod, "decompose_polygons", boom)
    monkeypatch.setattr(rmod, "build_region_graph", boom)
    corridor = next(topological_paths(g, (0.3, 0.3), (7.7, 7.7), s.robot.width))
    assert math.isfinite(finder.path((0.3, 0.3), (7.7, 7.7), corridor)[0])
    assert finder.graph is g


# ----------------------------------------------------------------------------- command line


def test_decompose_command(tmp_path, capsys):
    from bench.cli import main

    src = tmp_path / "door.json"
    s = door_world(0.44)
    src.write_text(json.dumps(s.to_json()))
    out = tmp_path / "out"
    assert main(["decompose", str(src), "--out", str(out)]) == 0
    data = json.loads((out / "decomposition.json").read_text())
    assert (out / "decomposition.png").stat().st_size > 10_000
    assert {"regions", "edges", "topological_path", "keypoint_paths"} <= set(data)
    assert len(data["keypoint_paths"]) == 2  # one link: two key points
    for r in data["regions"]:
        assert r["label"] == godel_label(r["obstacles"]) and r["triangles"] >= 1
    path = data["topological_path"]
    assert path and all(any(sorted(e["regions"]) == sorted(p) for e in data["edges"]) for p in zip(path, path[1:]))
    ends = [(s.start[:2], s.goal[:2]), (s.start[:2] + [0.3, 0], s.goal[:2] + [0.3, 0])]
    for poly, (a, b) in zip(data["keypoint_paths"], ends):
        assert np.allclose(poly[0], a) and np.allclose(poly[-1], b)


def test_decompose_bad_input(tmp_path, capsys):
    from bench.cli import main

    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "wsplan-scenario/1", "bounds": [0, 0, 1]}')
    assert main(["decompose", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bad.json" in err and "bounds" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()
    with pytest.raises(ScenarioError):
        from wsplan.figures.cli import cmd_decompose

        class A:
            scenario = str(bad)
            out = str(tmp_path / "o")
        cmd_decompose(A)
