"""Narrow passages on a disc path and the straight way through them (wsplan.workspace.passages), and the
planner's retry of its trails through them."""

from __future__ import annotations

import numpy as np
import shapely

from scenarios import validate_path
from scenarios.family import build_instance, load_family
from scenarios.suites import family_paths
from wsplan.pipelines.default import plan
from wsplan.workspace.passages import build_walls, narrow_passages, ray_lengths, straight_through

BOX = (0.0, 0.0, 10.0, 6.0)


def test_a_door_between_a_wall_end_and_the_box_edge_is_crossed_along_its_axis():
    # a wall from the floor that stops 0.45 short of the ceiling; the path takes the gap diagonally
    walls = build_walls(BOX, shapely.box(5.0, 0.0, 5.3, 5.55))
    path = np.array([[2.0, 1.0], [5.15, 5.78], [8.0, 1.0]])
    (p,) = narrow_passages(walls, path, width_limit=0.8, step=0.05)
    assert abs(p.width - 0.45) < 1e-6
    assert 5.0 - 1e-9 <= p.centre[0] <= 5.3 + 1e-9 and abs(p.centre[1] - 5.775) < 1e-6
    assert np.allclose(p.axis, [1.0, 0.0], atol=1e-9)  # across the wall, in the direction of travel
    A, B = straight_through(walls, p, radius=0.2, lead=1.5)
    assert np.allclose(B - A, [3.0, 0.0]) and abs(A[1] - p.centre[1]) < 1e-9
    assert shapely.distance(shapely.LineString([A, B]), walls.geometry) >= 0.2 - 1e-9
    # the leg stops where a disc of the clearance asked would touch a wall
    A, B = straight_through(walls, p, radius=0.2, lead=20.0)
    assert 0.2 - 1e-3 <= shapely.distance(shapely.LineString([A, B]), walls.geometry)
    assert 0.2 - 1e-2 <= A[0] < 0.2 + 1e-2 and 10.0 - 0.2 - 1e-2 < B[0] <= 10.0 - 0.2 + 1e-2


def test_rays_stop_where_geos_says_they_meet_the_walls():
    # overlapping, concave and holed obstacles; every ray's length is checked against GEOS's
    # intersection of the ray with the walls
    rng = np.random.default_rng(3)
    solid = shapely.union_all([shapely.Point(rng.uniform(1, 9), rng.uniform(1, 5)).buffer(rng.uniform(0.2, 0.9), 3)
                               for _ in range(12)] + [shapely.box(2, 2, 8, 4).difference(shapely.box(3, 2.5, 7, 3.5))])
    walls = build_walls(BOX, solid)
    origins = rng.uniform((0, 0), (10, 6), size=(400, 2))
    origins = origins[~shapely.contains_xy(walls.geometry, origins[:, 0], origins[:, 1])]
    th = rng.uniform(0, 2 * np.pi, len(origins))
    U = np.stack([np.cos(th), np.sin(th)], axis=1)
    got = ray_lengths(walls, origins, U, 3.0)
    hit = shapely.intersection(shapely.linestrings(np.stack([origins, origins + 3.0 * U], axis=1)), walls.geometry)
    want = np.where(shapely.is_empty(hit), 3.0, shapely.distance(shapely.points(origins), hit))
    assert len(origins) > 200 and np.allclose(got, want, atol=1e-9)
    assert (got < 3.0).sum() > 50  # most rays meet a wall


def test_a_path_hugging_one_wall_or_turning_a_corner_takes_no_narrow_passage():
    walls = build_walls(BOX, shapely.box(4.0, 2.0, 6.0, 6.0))  # a block hanging from the ceiling
    hugging = np.array([[1.0, 1.0], [3.9, 1.9], [6.1, 1.9], [9.0, 1.0]])  # 0.1 from the block, 1.9 above the floor
    assert narrow_passages(walls, hugging, width_limit=0.8, step=0.05) == []
    # the same block 0.5 above the floor: the path now goes through a passage, crossed left to right
    walls = build_walls(BOX, shapely.box(4.0, 0.5, 6.0, 6.0))
    (p,) = narrow_passages(walls, np.array([[1.0, 0.25], [9.0, 0.25]]), width_limit=0.8, step=0.05)
    assert abs(p.width - 0.5) < 1e-6 and np.allclose(p.axis, [1.0, 0.0], atol=1e-9)
    (p,) = narrow_passages(walls, np.array([[9.0, 0.25], [1.0, 0.25]]), width_limit=0.8, step=0.05)
    assert np.allclose(p.axis, [-1.0, 0.0], atol=1e-9)


def test_a_room_whose_door_is_a_gap_at_the_box_edge_is_left_through_it():
    # rooms_4r tuning seed 178: the start room's one door is a gap 2.2 widths high between a
    # wall's end and the box edge, which the trails' legs reached diagonally and could not realize
    path = next(p for p in family_paths("families") if p.name == "rooms_4r.family.json")
    scenario = build_instance(load_family(path), 178).scenario
    res = plan(scenario, budget_s=10.0)
    assert res.solved, res.reason
    assert validate_path(scenario, res.waypoints).valid
