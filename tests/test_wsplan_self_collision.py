"""Self-crossing (paper Fig. self-crossing): detected along a stretch and removed by an unfolded state,
the unfolding being the energy-descent carpenter's-rule construction of wsplan.states.self_collision."""

import numpy as np
import pytest
import shapely
from reference_geometry import ref_keypoints
from test_wsplan_subdivision import realizer_for

import scenarios as sc
from wsplan.core.keypoints import KeypointTree
from wsplan.realize.coordination import CoordinationOptions, coordinate_stretches
from wsplan.states.self_collision import crossing_pairs, free_unfoldings, self_gaps, unfold, unfolded_state


def folded_scenario():
    # a 3-link arm folded as a Z one way, then the other way (first and last links swap sides)
    return sc.from_json({
        "format": "wsplan-scenario/1", "name": "folded", "bounds": [0, 0, 8, 8], "obstacles": [],
        "robot": {"kind": "planar_chain", "links": [1.0, 1.0, 1.0], "width": 0.2, "base": "mobile"},
        "start": {"base": [3.5, 4.0], "angles": [0.0, 2.8, -2.8]},
        "goal": {"base": [3.5, 4.0], "angles": [0.0, -2.8, 2.8]}})


def chain_scenario(links, q_start, q_goal=None, obstacles=(), base="mobile"):
    q_goal = q_start if q_goal is None else q_goal
    return sc.from_json({
        "format": "wsplan-scenario/1", "name": "chain", "bounds": [0, 0, 20, 20],
        "obstacles": [{"polygon": [list(v) for v in o]} for o in obstacles],
        "robot": {"kind": "planar_chain", "links": list(map(float, links)), "width": 0.2, "base": base},
        "start": {"base": list(map(float, q_start[:2])), "angles": list(map(float, q_start[2:]))},
        "goal": {"base": list(map(float, q_goal[:2])), "angles": list(map(float, q_goal[2:]))}})


def zigzag(n, opening=0.45):
    """An accordion: every joint folded back to ``opening`` rad short of pi."""
    return [1.0] * n, np.r_[10.0, 10.0, 0.0, [(np.pi - opening) * (-1) ** k for k in range(n - 1)]]


def spiral():
    """Ten links of growing length, each turning 1 rad: 9 rad of winding, wound about its base."""
    return [0.4 + 0.12 * k for k in range(10)], np.r_[10.0, 10.0, 0.0, [1.0] * 9]


def near_contact(eps=1e-3):
    """A self-touching fold: link 5 runs parallel to link 1 at a capsule gap of ``eps``."""
    return [1.0, 1.0, 1.0, 1.0 - 0.2 - eps, 0.6, 0.5], np.r_[10.0, 10.0, 0.0, [np.pi / 2] * 5]


FOLDS = {"zigzag6": zigzag(6), "zigzag8": zigzag(8), "zigzag10": zigzag(10), "spiral": spiral(),
         "near_contact": near_contact()}


def reference_min_link_distance(links, Q):
    """Smallest distance between non-adjacent link axes over the states Q, by shapely on
    kinematics of the reference geometry (nothing from scenarios.robot / scenarios.world)."""
    n = len(links)
    ii, jj = np.triu_indices(n, k=2)
    P = np.array([[(p.real, p.imag) for p in ref_keypoints(links, q)] for q in Q])  # (T, K, 2)
    segs = shapely.linestrings(np.stack([P[:, :-1], P[:, 1:]], axis=2).reshape(-1, 2, 2)).reshape(len(Q), n)
    return float(shapely.distance(segs[:, ii], segs[:, jj]).min())


def test_crossing_is_detected_on_the_straight_line_stretch():
    s = folded_scenario()
    world = sc.World(s)
    chain = world.chain
    A, B = chain.keypoints(s.start), chain.keypoints(s.goal)
    S = coordinate_stretches(A, B, KeypointTree.chain(s.robot), world.delta, CoordinationOptions())
    hit, i, j = crossing_pairs(S.P, world.r)
    assert not hit[0] and not hit[-1] and hit.any()
    assert (i[hit] == 0).all() and (j[hit] == 2).all()  # the first and last links cross


@pytest.mark.parametrize("anchor", ["base", "tip"])
@pytest.mark.parametrize("name", sorted(FOLDS))
def test_unfolding_straightens_folded_chains_without_self_contact(name, anchor):
    links, q0 = FOLDS[name]
    world = sc.World(chain_scenario(links, q0))
    assert world.is_valid(q0)
    u = unfold(world, q0, anchor=anchor)
    assert u.first_valid == 0 and u.reason == "straight"
    # straighter by at least a factor 10 in the summed |relative angle|
    folds = np.abs(sc.wrap_angle(u.states[:, 3:])).sum(axis=1)
    assert folds[-1] <= 0.1 * folds[0]
    assert np.allclose(folds, u.fold)
    # the judge's dense check accepts every motion between successive states
    verdict = sc.validate_path(chain_scenario(links, u.states[0], u.states[-1]), u.states)
    assert verdict.valid, verdict.reason
    # links never within 2r: independent geometry on the judge's states and 4x finer ones
    fine = np.concatenate([world.chain.interpolate(a, b, 4 * int(world.chain.steps_for(a, b)))
                           for a, b in zip(u.states[:-1], u.states[1:])])
    assert reference_min_link_distance(links, fine) > 2 * world.r
    # and the continuous certificate of every motion: s(a) + s(b) > 2 * sweep(a, b)
    gaps = self_gaps(world.chain.keypoints(u.states), world.r)
    assert np.all(gaps[:-1] + gaps[1:] > 2 * world.chain.sweep_bound(u.states[:-1], u.states[1:]))


def test_unfolding_is_deterministic():
    links, q0 = near_contact()
    world = sc.World(chain_scenario(links, q0))
    a, b = unfold(world, q0), unfold(world, q0)
    assert np.array_equal(a.states, b.states) and a.reason == b.reason


def test_unfolding_pinned_at_the_base_keeps_the_base_and_the_first_link():
    links, q0 = zigzag(8)
    world = sc.World(chain_scenario(links, q0, base="fixed"))
    u = unfold(world, q0, anchor="base")
    assert np.allclose(u.states[:, :3], q0[:3])


def test_unfolding_stops_at_an_obstacle_with_every_motion_valid():
    # a wall across the line the straightened accordion would reach
    links, q0 = zigzag(8)
    wall = [(15.0, 0.5), (15.5, 0.5), (15.5, 19.5), (15.0, 19.5)]
    s = chain_scenario(links, q0, obstacles=[wall])
    world = sc.World(s)
    u = unfold(world, q0, anchor="base")
    assert u.reason != "straight"  # the straight chain (tip at x = 18) would cross the wall
    assert u.fold[-1] < 0.5 * u.fold[0]  # but it unfolded as far as the wall let it
    verdict = sc.validate_path(chain_scenario(links, u.states[0], u.states[-1], obstacles=[wall]), u.states)
    assert verdict.valid, verdict.reason


def test_free_unfoldings_ignore_the_obstacle_that_stops_the_unfolding():
    # the wall of the test above: the unfolding as if the chain were alone gets past it, the
    # amplitudes come in order (the full unfolding first), each state without self-contact
    links, q0 = zigzag(8)
    wall = [(15.0, 0.5), (15.5, 0.5), (15.5, 19.5), (15.0, 19.5)]
    world = sc.World(chain_scenario(links, q0, obstacles=[wall]))
    stopped = unfold(world, q0, anchor="base")
    free = free_unfoldings(world, q0, 0, len(links) - 1, True, (1.0, 0.5))
    assert [anchor for _, anchor in free] == ["base", "base"]
    folds = []
    for P, _ in free:
        q = world.chain.from_keypoints(P, reference=q0)[0]
        assert np.allclose(P[:2], world.chain.keypoints(q0)[0][:2])  # pinned: base and first link kept
        assert self_gaps(P[None], world.r)[0] > 0
        folds.append(np.abs(sc.wrap_angle(q[3:])).sum())
    assert folds[0] < folds[1] < np.abs(q0[3:]).sum()
    assert folds[0] < stopped.fold[-1]
    assert not world.is_valid(world.chain.from_keypoints(free[0][0])[0])  # straight through the wall


def test_unfolding_from_a_self_colliding_state_separates_first():
    # the near-contact fold pushed into contact: link 5 overlaps link 1's capsule
    links, q0 = near_contact(eps=-0.02)
    world = sc.World(chain_scenario(links, np.r_[q0[:2], np.zeros(len(links))]))  # a valid start to build the world
    assert not world.is_valid(q0)
    u = unfold(world, q0, anchor="base")
    assert u.first_valid is not None and u.first_valid > 0
    tail = u.states[u.first_valid:]
    verdict = sc.validate_path(chain_scenario(links, tail[0], tail[-1]), tail)
    assert verdict.valid, verdict.reason
    assert u.fold[-1] <= 0.1 * u.fold[0]


def test_unfolded_state_straightens_the_crossing_sub_chain():
    s = folded_scenario()
    world = sc.World(s)
    chain = world.chain
    S = coordinate_stretches(chain.keypoints(s.start), chain.keypoints(s.goal), KeypointTree.chain(s.robot),
                             world.delta, CoordinationOptions())
    hit, ii, jj = crossing_pairs(S.P, world.r)
    t = int(np.argmax(hit))
    q_bad = chain.from_keypoints(S.P[t], reference=s.start)[0]
    for pinned in (False, True):
        M = unfolded_state(world, q_bad, int(ii[t]), int(jj[t]), pinned)
        assert M is not None
        qM = chain.from_keypoints(M, reference=q_bad)[0]
        assert world.is_valid(qM)
        assert np.allclose(np.linalg.norm(np.diff(M, axis=0), axis=1), chain.lengths)
        assert np.abs(sc.wrap_angle(qM[3:])).sum() < 0.1 * np.abs(sc.wrap_angle(q_bad[3:])).sum()
        if pinned:
            assert np.allclose(qM[:3], q_bad[:3])


def test_self_collision_is_removed():
    s = folded_scenario()
    realizer = realizer_for(s, 0)
    chain = realizer.chain
    res = realizer.run(chain.keypoints(np.stack([s.start, s.goal])), s.start, s.goal)
    assert res.ok, res.reason
    assert res.self_collision_fixes >= 1
    assert sc.validate_path(s, res.waypoints).valid


@pytest.mark.slow  # a 16-link fixed-base chain among 8 polygons: seconds of planning
def test_a_long_chain_whose_stretches_fold_onto_themselves_near_obstacles_is_solved():
    """chain16_fixed at seed 28 (a tuning seed, < 1000): its last attempts used to end in
    "no collision-free intermediate state (self)" -- an invalid obstacle via state chosen as the
    intermediate state, and self-crossings whose unfolding the obstacles stopped."""
    from scenarios.family import expand, load_family
    from scenarios.suites import family_paths
    from wsplan.pipelines.default import plan

    family = next(load_family(p) for p in family_paths("families") if load_family(p).name == "chain16_fixed")
    scenario = expand(family, seeds=range(28, 29)).instances[0].scenario
    result = plan(scenario, 120.0, 0)  # a generous wall budget: this is about success, not speed
    assert result.solved, result.reason
    assert sc.validate_path(scenario, result.waypoints).valid
    assert result.stats["self_collision_fixes"] >= 1


def test_unfolding_past_its_deadline_takes_no_step():
    links, q0 = zigzag(6)
    world = sc.World(chain_scenario(links, q0))
    u = unfold(world, q0, deadline=0.0)
    assert u.reason == "deadline" and u.first_valid == 0 and len(u.states) == 1
    assert np.array_equal(u.states[0], q0) and u.fold[0] == unfold(world, q0).fold[0]
