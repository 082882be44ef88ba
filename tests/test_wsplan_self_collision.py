"""Self-crossing (paper Fig. self-crossing): detected along a stretch and removed by an unfolded state."""

import time

import numpy as np

import scenarios as sc
from wsplan.coordination import CoordinationOptions, coordinate_stretches
from wsplan.find_next_state import FNSOptions, KeypointSpace
from wsplan.keypoints import KeypointTree
from wsplan.self_collision import crossing_pairs, unfold_candidates
from wsplan.subdivision import Realizer, SubdivisionOptions


def folded_scenario():
    # a 3-link arm folded as a Z one way, then the other way (first and last links swap sides)
    return sc.from_json({
        "format": "wsplan-scenario/1", "name": "folded", "bounds": [0, 0, 8, 8], "obstacles": [],
        "robot": {"kind": "planar_chain", "links": [1.0, 1.0, 1.0], "width": 0.2, "base": "mobile"},
        "start": {"base": [3.5, 4.0], "angles": [0.0, 2.8, -2.8]},
        "goal": {"base": [3.5, 4.0], "angles": [0.0, -2.8, 2.8]}})


def test_crossing_is_detected_on_the_straight_line_stretch():
    s = folded_scenario()
    world = sc.World(s)
    chain = world.chain
    A, B = chain.keypoints(s.start), chain.keypoints(s.goal)
    S = coordinate_stretches(A, B, KeypointTree.chain(s.robot), world.delta, CoordinationOptions())
    hit, i, j = crossing_pairs(S.P, world.r)
    assert not hit[0] and not hit[-1] and hit.any()
    assert (i[hit] == 0).all() and (j[hit] == 2).all()  # the first and last links cross


def test_unfold_candidates_keep_link_lengths():
    s = folded_scenario()
    chain = sc.PlanarChain(s.robot)
    C = unfold_candidates(chain, s.start, 0, 2)
    P = chain.keypoints(C)
    assert np.allclose(np.linalg.norm(np.diff(P, axis=1), axis=2), 1.0)
    assert np.allclose(C[0, 3:], 0.0)  # fully unfolded, base side anchored


def test_self_collision_is_removed():
    s = folded_scenario()
    world = sc.World(s)
    chain = world.chain
    tree = KeypointTree.chain(s.robot).with_root(0)
    realizer = Realizer(world, tree, KeypointSpace(world, 0.01), sc.disc_roadmap(s, conservative=True).shortest_path,
                        CoordinationOptions(), FNSOptions(), SubdivisionOptions(), None, {}, time.perf_counter() + 10)
    res = realizer.run(chain.keypoints(np.stack([s.start, s.goal])), s.start, s.goal)
    assert res.ok, res.reason
    assert res.self_collision_fixes >= 1
    assert sc.validate_path(s, res.waypoints).valid
