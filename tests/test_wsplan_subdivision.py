"""Subdivision (paper Section 5): a stretch that cuts a corner gets an intermediate state."""

import time

import numpy as np

import scenarios as sc
from wsplan.coordination import CoordinationOptions, coordinate_stretches
from wsplan.find_next_state import FNSOptions, KeypointSpace
from wsplan.keypoints import KeypointTree
from wsplan.subdivision import Realizer, SubdivisionOptions


def corner_scenario():
    return sc.from_json({
        "format": "wsplan-scenario/1", "name": "corner", "bounds": [0, 0, 8, 8],
        "obstacles": [{"polygon": [[4, 4], [6, 4], [6, 6], [4, 6]]}],
        "robot": {"kind": "planar_chain", "links": [1.0, 1.0], "width": 0.2, "base": "mobile"},
        "start": {"base": [2.0, 3.75], "angles": [0.0, 0.0]},
        "goal": {"base": [3.75, 4.4], "angles": [np.pi / 2, 0.0]}})


def test_subdivision_fixes_a_stretch_that_cuts_a_corner():
    s = corner_scenario()
    world = sc.World(s)
    chain = world.chain
    A, B = chain.keypoints(s.start), chain.keypoints(s.goal)
    tree = KeypointTree.chain(s.robot).with_root(2)
    # precondition: the single coordinated stretch sweeps link 2 across the obstacle's corner
    S = coordinate_stretches(A, B, tree, world.delta, CoordinationOptions())
    Q = chain.from_keypoints(S.P)
    Q[0], Q[-1] = s.start, s.goal
    assert not sc.validate_path(s, Q).valid
    space = KeypointSpace(world, 0.01)
    rm = sc.disc_roadmap(s, conservative=True)
    # the key-point push-out inside the optimizer is what keeps the swinging chain off the wall here
    realizer = Realizer(world, tree, space, rm.shortest_path, CoordinationOptions(push_keypoints=True), FNSOptions(),
                        SubdivisionOptions(),
                        None, {}, time.perf_counter() + 10)
    res = realizer.run(np.concatenate([A, B]), s.start, s.goal)
    assert res.ok, res.reason
    assert res.subdivisions >= 1 and len(res.states) >= 3
    assert np.array_equal(res.waypoints[0], s.start) and np.array_equal(res.waypoints[-1], s.goal)
    assert sc.validate_path(s, res.waypoints).valid
