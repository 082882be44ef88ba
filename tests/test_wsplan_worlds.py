"""wsplan on worlds the convex-hull decomposition got wrong (issue 14): concave obstacles, thin
walls, overlapping and touching polygons, long chains, and the budget as a hard limit.  Every
scene is built here; every solved path is checked by the judge."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import shapely

import scenarios as sc
from scenarios import from_json
from scenarios.generators import door
from wsplan.core.budget import BudgetExhausted, Deadline
from wsplan.pipelines.default import plan
from wsplan.pipelines.run import STAGES
from wsplan.workspace.decomposition import decompose
from wsplan.workspace.regions import build_region_graph


def scene(name, bounds, obstacles, links, width, start, goal, base="mobile", check_states=True):
    """A planar chain scenario; ``start`` / ``goal`` are (base xy, angles)."""
    return from_json({
        "format": "wsplan-scenario/1", "name": name, "bounds": list(bounds),
        "obstacles": [{"polygon": np.asarray(p, dtype=float).tolist()} for p in obstacles],
        "robot": {"kind": "planar_chain", "links": list(links), "width": width, "base": base},
        "start": {"base": list(start[0]), "angles": list(start[1])},
        "goal": {"base": list(goal[0]), "angles": list(goal[1])},
    }, check_states=check_states)


def assert_solved(s, res):
    assert res.solved and res.status == "ok", res.reason
    assert sc.validate_path(s, res.waypoints).valid
    assert np.array_equal(res.waypoints[0], s.start) and np.array_equal(res.waypoints[-1], s.goal)


def assert_key_points_located(s):
    """Every key point of the start and the goal lies in a region of the decomposition."""
    g = build_region_graph(decompose(s))
    chain = sc.World(s).chain
    for q in (s.start, s.goal):
        for p in chain.keypoints(q)[0]:
            assert g.locate(p) is not None, p
    return g


def c_wall_chain(links: int):
    """A thin C-shaped wall (0.1 thick) round a fixed-base chain of ``links`` links (width a tenth
    of a link); the chain points up inside the C and must reach out through the mouth on the right."""
    x0, y0, x1, y1, t, m0, m1 = 3.0, 3.0, 9.0, 9.0, 0.1, 5.4, 6.6
    wall = [(x0, y0), (x1, y0), (x1, m0), (x1 - t, m0), (x1 - t, y0 + t), (x0 + t, y0 + t), (x0 + t, y1 - t),
            (x1 - t, y1 - t), (x1 - t, m1), (x1, m1), (x1, y1), (x0, y1)]
    L = 2.4 / links
    return scene(f"c_wall_{links}", (0, 0, 12, 12), [wall], [L] * links, L / 10,
                 ((6.8, 6.0), [math.pi / 2] + [0.0] * (links - 1)), ((6.8, 6.0), [0.0] * links), base="fixed")


def test_thin_c_wall_round_a_fixed_base_chain():
    s = c_wall_chain(10)
    wall = shapely.Polygon(s.obstacles[0])
    assert wall.convex_hull.contains(shapely.Point(s.start[:2]))  # the hull would swallow the start
    g = assert_key_points_located(s)
    assert g.locate(s.start[:2]) == g.locate((10.0, 6.0))  # the inside is one free space with the outside
    res = plan(s, 20.0)
    assert_solved(s, res)


def bug_trap(mouth: float = 0.5):
    """A 4-link mobile chain (width 0.2) in the chamber of a bug trap: a walled box whose only way
    out is a channel ``mouth`` wide that reaches into the chamber; the goal is behind the trap."""
    t = 0.3
    parts = [shapely.box(4, 2, 10, 2 + t), shapely.box(4, 8 - t, 10, 8), shapely.box(4, 2, 4 + t, 8),
             shapely.box(10 - t, 2, 10, 5 - mouth / 2), shapely.box(10 - t, 5 + mouth / 2, 10, 8),
             shapely.box(8.9, 5 - mouth / 2 - t, 10, 5 - mouth / 2),
             shapely.box(8.9, 5 + mouth / 2, 10, 5 + mouth / 2 + t)]
    trap = shapely.union_all(parts)
    assert trap.geom_type == "Polygon" and not trap.interiors  # one non-convex obstacle
    return scene("bug_trap", (0, 0, 14, 10), [np.asarray(trap.exterior.coords)[:-1]], [0.9] * 4, 0.2,
                 ((8.6, 5.0), [math.pi, 0, 0, 0]), ((2.0, 2.0), [math.pi / 2, 0, 0, 0]))


def test_bug_trap_is_solved():
    s = bug_trap()
    assert_key_points_located(s)
    res = plan(s, 20.0)
    assert_solved(s, res)


def test_overlapping_and_touching_obstacles_are_solved():
    # a wall across the box made of overlapping bars (below the door) and bars that touch along an
    # edge (above it), and two squares touching at a corner in the left room
    below = [[(5.8, 0), (6.2, 0), (6.2, 1.5), (5.8, 1.5)], [(5.7, 1.2), (6.3, 1.2), (6.3, 2.8), (5.7, 2.8)],
             [(5.8, 2.5), (6.2, 2.5), (6.2, 3.75), (5.8, 3.75)]]
    above = [[(5.8, 4.25), (6.2, 4.25), (6.2, 6.2), (5.8, 6.2)], [(5.8, 6.2), (6.2, 6.2), (6.2, 8), (5.8, 8)]]
    corner = [[(2, 5.5), (2.5, 5.5), (2.5, 6), (2, 6)], [(2.5, 6), (3, 6), (3, 6.5), (2.5, 6.5)]]
    s = scene("overlap_door", (0, 0, 12, 8), below + above + corner, [0.9] * 4, 0.2,
              ((0.5, 7.0), [0, 0, 0, 0]), ((8.0, 1.0), [math.pi / 2, 0, 0, 0]))
    d = decompose(s)
    assert d.groups == [(0, 1, 2), (3, 4), (5, 6)]
    g = assert_key_points_located(s)
    door = [e for e in g.edges if e.clearance < 1.0]
    assert door and max(e.clearance for e in door) == pytest.approx(0.5)
    res = plan(s, 20.0)
    assert_solved(s, res)


def test_sixteen_link_fixed_base_chain_through_a_door():
    s = door(0, links=16, width=0.09, base="fixed", link_length=0.9)  # width a tenth of a link
    res = plan(s, 30.0)
    assert_solved(s, res)
    door_x = 0.5 * s.bounds[2]
    tips = sc.World(s).chain.keypoints(res.waypoints)[:, -1]
    assert tips[0, 0] < door_x < tips[-1, 0]  # the tip ends beyond the wall


def test_budget_is_a_hard_limit_on_5000_overlapping_polygons():
    from bench.experiments.decomposition_scaling import overlapping_world

    polys, bounds = overlapping_world(5000, 0)
    side = bounds[2]
    s = scene("overlap5000", bounds, polys, [0.4, 0.4], 0.1, ((0.5, 0.5), [0, 0]), ((side - 1.5, side - 1.0), [0, 0]),
              check_states=False)
    budget = 1.0
    t0 = time.perf_counter()
    res = plan(s, budget)
    elapsed = time.perf_counter() - t0
    assert elapsed < budget + 1.5  # generous slack: a contract, not a speed test
    if not res.solved:
        assert res.status == "no_solution"
        stage = res.stats["budget_exhausted_in"]
        assert stage in STAGES and stage in res.reason


def test_bounded_work_stops_at_the_deadline():
    deadline = Deadline.after(0.05)
    with pytest.raises(BudgetExhausted) as err:
        deadline.bounded("decomposition", lambda: time.sleep(3))
    assert err.value.stage == "decomposition" and "decomposition" in str(err.value)
    assert Deadline.after(5).bounded("decomposition", lambda: 42) == 42
    with pytest.raises(ZeroDivisionError):
        Deadline.after(5).bounded("decomposition", lambda: 1 / 0)
    # a check inside the work reports the stage of the bounded call
    with pytest.raises(BudgetExhausted) as err:
        Deadline.after(5).bounded("decomposition", lambda: Deadline(0.0).check("topological_search"))
    assert err.value.stage == "decomposition"


def test_a_plan_out_of_budget_names_the_stage_that_spent_it():
    s = sc.load_suite("paper")[0]  # paper_corridor_6r: without trails it cannot be solved in 0.05 s
    res = plan(s, 0.05, use_trails=False)
    assert not res.solved and res.status == "no_solution"
    noticed, spent = res.stats["budget_exhausted_in"], res.stats["dominant_stage"]
    assert f"time budget exhausted in stage {noticed}" in res.reason
    assert f"most of the time in {spent}: " in res.reason
    assert res.stats["stage_s"][spent] == max(res.stats["stage_s"].values())
