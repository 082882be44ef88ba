"""FindNextState (Algorithm 1) on hand-made cases: exact link lengths, key points out of collision."""

from pathlib import Path

import numpy as np

import scenarios as sc
from wsplan.core.keypoints import KeypointTree
from wsplan.states.find_next_state import FNSOptions, KeypointSpace, find_next_state, intermediate_states

DOOR = Path(__file__).with_name("door_4r.json")


def _scenario(obstacles, start, goal, links=(0.9, 0.9, 0.9, 0.9), bounds=(0, 0, 12, 8)):
    return sc.from_json({
        "format": "wsplan-scenario/1", "name": "hand", "bounds": list(bounds),
        "obstacles": [{"polygon": p} for p in obstacles],
        "robot": {"kind": "planar_chain", "links": list(links), "width": 0.2, "base": "mobile"},
        "start": {"base": start[:2], "angles": start[2:]}, "goal": {"base": goal[:2], "angles": goal[2:]}})


def test_drag_through_a_door_keeps_lengths_and_clearance():
    s = sc.load(DOOR)
    world = sc.World(s)
    chain = world.chain
    space = KeypointSpace(world, 0.01)
    P0 = chain.keypoints(s.start)[0]
    tree = KeypointTree.chain(s.robot).with_root(4)
    leader = sc.disc_roadmap(s, conservative=True).shortest_path(P0[4], chain.keypoints(s.goal)[0][4])[1]
    seq = intermediate_states(tree, P0, leader, space, FNSOptions(), 0.45)
    assert len(seq.states) > 5
    assert np.abs(tree.violation(seq.states)).max() < 1e-9
    for P in seq.states[1:]:
        assert space.free_points(P).all()
    assert world.is_valid_batch(chain.from_keypoints(seq.states)).all()


def test_push_out_of_an_obstacle_in_the_way():
    # a block right where the direction rule would put key point 1: it must be rotated out of it
    s = _scenario([[[3.0, 3.6], [3.6, 3.6], [3.6, 4.4], [3.0, 4.4]]], [4.0, 4.0, 0.0, 0.0, 0.0, 0.0],
                  [7.0, 4.0, 0.0, 0.0, 0.0, 0.0])
    world = sc.World(s)
    space = KeypointSpace(world, 0.01)
    tree = KeypointTree.chain(s.robot).with_root(0)
    P = np.array([[2.2, 4.0], [1.3, 4.0], [0.4, 4.0], [0.4, 4.9], [0.4, 5.8]])  # kp1 behind the block
    new, ok = find_next_state(tree, P, np.array([4.2, 4.0]), space, FNSOptions())
    assert ok
    assert np.allclose(new[0], [4.2, 4.0])
    assert np.abs(tree.violation(new)).max() < 1e-12
    depth, _ = world.keypoint_penetration(new)
    assert np.all(depth == 0) and space.free_points(new).all()
    assert space.free_links(new[:-1], new[1:]).all()



def test_fixed_base_drag_keeps_the_base_and_reaches_the_target_within_the_margin():
    # FABRIK from a pinned base: the base stays exactly put, lengths stay exact, every key point
    # clear; given passes enough the leader ends within the clearance margin of a target a leader
    # step away, and the passes stop there (more allowed passes change nothing once it is)
    s = _scenario([[[6.0, 1.0], [7.0, 1.0], [7.0, 2.0], [6.0, 2.0]]], [4.0, 4.0, 0.0, 0.0, 0.0, 0.0],
                  [4.0, 4.0, 0.0, 0.0, 0.0, 0.0])
    world = sc.World(s)
    space = KeypointSpace(world, 0.01)
    P = world.chain.keypoints(s.start)[0]
    tree = KeypointTree.chain(s.robot).with_root(4)
    pinned = {0: P[0].copy()}
    for target in ([7.5, 4.4], [7.3, 4.8], [7.0, 5.1], [6.6, 5.3]):
        new, ok = find_next_state(tree, P, np.array(target), space, FNSOptions(fixed_passes=20), pinned)
        assert ok
        assert np.array_equal(new[0], P[0])
        assert np.abs(tree.violation(new)).max() < 1e-9
        assert np.linalg.norm(new[4] - target) <= space.margin
        assert space.free_points(new).all()
        assert np.array_equal(new, find_next_state(tree, P, np.array(target), space, FNSOptions(fixed_passes=40),
                                                   pinned)[0])
        P = new


def test_push_frees_discs_and_leaves_free_ones_in_place():
    # the compiled push: a free disc stays put; a penetrating or margin-touching one ends clear of
    # the obstacles by the margin (or is pushed the whole way out of the box's walls)
    for s in (sc.load(DOOR), _scenario([[[3.0, 3.0], [5.0, 3.0], [4.0, 5.0]]], [1.0, 1.0, 0.0, 0.0, 0.0, 0.0],
                                       [8.0, 4.0, 0.0, 0.0, 0.0, 0.0])):
        world = sc.World(s)
        space = KeypointSpace(world, 0.01)
        xmin, ymin, xmax, ymax = s.bounds
        pts = np.random.default_rng(4).uniform([xmin, ymin], [xmax, ymax], size=(400, 2))
        free = space.free_points(pts)
        pushed = space.push(pts)
        assert np.array_equal(pushed[free], pts[free])
        moved = pushed[~free]
        assert len(moved) > 20
        depth, _ = world.keypoint_penetration(moved)
        # one push frees a disc from its deepest contact; a disc between two obstacles may meet the other
        assert (depth == 0).mean() > 0.9
        assert space.free_points(moved).mean() > 0.8


def test_a_long_arm_dragged_by_its_tip_keeps_clear_of_itself():
    # chain16_fixed tuning seed 7: dragged along its tip's disc path with the paper's placement
    # (obstacles only), the 16-link arm folds onto itself in many states; keeping every placed
    # link clear of the links placed before it leaves fewer self-collisions, and lengths exact
    s = sc.generate("random_polygons", 7, links=16, width=0.08, link_length=0.35, base="fixed", count=8)
    world = sc.World(s)
    chain = world.chain
    space = KeypointSpace(world, 0.1 * s.robot.radius)
    P0, Pg = chain.keypoints(s.start)[0], chain.keypoints(s.goal)[0]
    tree = KeypointTree.chain(s.robot).with_root(16)
    leader = sc.disc_roadmap(s, conservative=True).shortest_path(P0[16], Pg[16])[1]
    crossing = {}
    for avoid in (False, True):
        seq = intermediate_states(tree, P0, leader, space, FNSOptions(avoid_self=avoid), 0.175, {0: P0[0]})
        assert np.allclose(tree.violation(seq.states), 0.0, atol=1e-9)
        assert np.allclose(seq.states[:, 0], P0[0])
        Q = chain.from_keypoints(seq.states)
        crossing[avoid] = sum((world.invalid_reason(q) or "").startswith("self-collision") for q in Q)
    assert crossing[True] < crossing[False] / 2, crossing
