"""Planar-chain kinematics: forward kinematics by hand, the inverse, joint limits, and the
motion resolution rule (no key point moves more than delta = width / 4 between checked states)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference_geometry import door, ref_keypoints

from scenarios import PlanarChain, Robot, World, wrap_angle

TAU = 2 * math.pi


def chain(links=(1.0, 2.0), width=0.2, limits=None):
    return PlanarChain(Robot(tuple(links), width, "mobile", limits))


def test_forward_kinematics_two_links_by_hand():
    c = chain((1.0, 2.0))
    P = c.keypoints(np.array([[1.0, 2.0, math.pi / 2, -math.pi / 2],  # up 1, then right 2
                              [0.0, 0.0, 0.0, math.pi],  # out 1 and folded back 2
                              [0.0, 0.0, math.pi / 4, math.pi / 2]]))  # 45 deg, then 135 deg absolute
    assert P.shape == (3, 3, 2)
    s = math.sqrt(0.5)
    assert P[0] == pytest.approx(np.array([[1, 2], [1, 3], [3, 3]]), abs=1e-12)
    assert P[1] == pytest.approx(np.array([[0, 0], [1, 0], [-1, 0]]), abs=1e-12)
    assert P[2] == pytest.approx(np.array([[0, 0], [s, s], [s - 2 * s, s + 2 * s]]), abs=1e-12)


def test_forward_kinematics_batch_matches_independent_reference():
    rng = np.random.default_rng(0)
    links = (0.7, 1.1, 0.4, 0.9, 0.5, 1.3)
    c = chain(links)
    Q = np.c_[rng.uniform(-5, 5, (500, 2)), rng.uniform(-10, 10, (500, 6))]
    P = c.keypoints(Q)
    ref = np.array([[(p.real, p.imag) for p in ref_keypoints(links, q)] for q in Q])
    assert P == pytest.approx(ref, abs=1e-12)
    a, b = c.segments(Q)
    assert np.array_equal(a, P[:, :-1]) and np.array_equal(b, P[:, 1:])
    assert c.keypoints(Q[3]).shape == (1, 7, 2)  # a single configuration is a batch of one


def test_from_keypoints_inverts_forward_kinematics():
    rng = np.random.default_rng(1)
    c = chain((0.7, 1.1, 0.4, 0.9))
    Q = np.c_[rng.uniform(-5, 5, (400, 2)), rng.uniform(-12, 12, (400, 4))]
    R = c.from_keypoints(c.keypoints(Q))
    assert R[:, :2] == pytest.approx(Q[:, :2], abs=1e-12)
    assert np.all((R[:, 2:] >= -math.pi) & (R[:, 2:] < math.pi))
    assert wrap_angle(R[:, 2:] - Q[:, 2:]) == pytest.approx(np.zeros((400, 4)), abs=1e-9)  # equal modulo 2 pi
    # with a reference near the original, unwrapping gives back Q itself (angles beyond +-pi too)
    ref = Q + np.c_[np.zeros((400, 2)), rng.uniform(-1, 1, (400, 4))]
    assert c.from_keypoints(c.keypoints(Q), reference=ref) == pytest.approx(Q, abs=1e-9)
    # a single reference configuration broadcasts over the batch
    q0 = np.array([0.0, 0.0, 3.1, 3.1, -3.1, 6.2])
    near = q0 + np.r_[0, 0, 0.2, 0.2, -0.2, 0.2]
    assert c.from_keypoints(c.keypoints(near), reference=q0)[0] == pytest.approx(near, abs=1e-9)
    # a stretched link keeps its direction
    P = c.keypoints(Q[:1])
    P[0, 2:] += (P[0, 2] - P[0, 1]) * 0.5
    assert wrap_angle(c.from_keypoints(P)[0, 2:] - Q[0, 2:]) == pytest.approx(np.zeros(4), abs=1e-9)


def test_joint_limits_hold_inclusively_and_never_limit_the_heading():
    c = chain((1.0, 1.0, 1.0), limits=((-1.0, 1.0), (0.0, 2.0)))
    Q = np.array([[0, 0, 5.0, 0.0, 1.0],  # a1 is never limited
                  [0, 0, 0.0, -1.0, 2.0],  # on the limits: inside
                  [0, 0, 0.0, -1.01, 1.0],
                  [0, 0, 0.0, 0.5, 2.01],
                  [0, 0, 0.0, 0.5, -0.1]])
    assert c.within_limits(Q).tolist() == [True, True, False, False, False]
    assert not c.wraps[1:].any() and c.wraps[0]
    assert chain((1.0, 1.0, 1.0)).within_limits(Q).all()
    assert chain((1.0, 1.0, 1.0)).wraps.all()


def test_motion_delta_takes_the_short_way_only_where_angles_wrap():
    free = chain((1.0, 1.0, 1.0))
    limited = chain((1.0, 1.0, 1.0), limits=((-3.2, 3.2), (-3.2, 3.2)))
    qa = np.array([0.0, 0.0, 3.0, 3.0, -3.0])
    qb = np.array([1.0, -1.0, -3.0, -3.0, 3.0])
    short = TAU - 6.0
    assert free.motion_delta(qa, qb) == pytest.approx([1.0, -1.0, short, short, -short])
    assert limited.motion_delta(qa, qb) == pytest.approx([1.0, -1.0, short, -6.0, 6.0])
    # a1 several turns apart still goes the short way; batches of pairs work
    d = free.motion_delta(np.zeros((2, 5)), np.array([[0, 0, 4 * math.pi + 0.1, 0, 0], [0, 0, -0.1, 0, 0]]))
    assert d[:, 2] == pytest.approx([0.1, -0.1])


def _max_keypoint_step(c, dense, sub=16):
    """Largest distance a key point travels between consecutive checked states, measured along
    the motion (sum of chords of a finer subdivision, which approaches the arc length)."""
    worst = 0.0
    for qa, qb in zip(dense[:-1], dense[1:]):
        t = np.linspace(0, 1, sub + 1)[:, None]
        P = c.keypoints(qa + t * c.motion_delta(qa, qb))
        worst = max(worst, float(np.linalg.norm(np.diff(P, axis=0), axis=2).sum(axis=0).max()))
    return worst


@pytest.mark.parametrize("limits", [None, ((-2.5, 2.5),) * 3])
def test_densify_never_moves_a_keypoint_more_than_delta(limits):
    rng = np.random.default_rng(2)
    c = chain((0.9, 0.6, 1.2, 0.5), width=0.2, limits=limits)
    for trial in range(25):
        k = int(rng.integers(2, 5))
        W = np.c_[rng.uniform(0, 10, (k, 2)), rng.uniform(-9, 9, (k, 1)), rng.uniform(-2.5, 2.5, (k, 3))]
        if trial % 3 == 0:  # across the +-pi seam of a1 (and of a2..an when unlimited)
            W[:, 2:] = np.where(np.arange(k)[:, None] % 2, 3.1, -3.1)
        if trial % 5 == 0:  # a pure rotation of the base link by a large angle
            W[:, :2] = W[0, :2]
        dense = c.densify(W)
        assert _max_keypoint_step(c, dense) <= c.delta * (1 + 1e-9)
        # waypoints are checked states, in order, and the path starts/ends on them
        assert np.array_equal(dense[0], W[0]) and np.array_equal(dense[-1], W[-1])
        for w in W[1:-1]:
            assert np.any(np.all(np.abs(c.motion_delta(dense, w)) < 1e-9, axis=1))
        # consecutive checked states are close in q too (no jump the long way round)
        steps = c.motion_delta(dense[:-1], dense[1:])
        assert np.all(np.abs(steps[:, 2:]) * min(c.lengths) <= c.delta * (1 + 1e-9))


def test_interpolate_and_check_motion_respect_delta():
    sc = door(4)
    world = World(sc, motions="sampled")
    c = world.chain
    rng = np.random.default_rng(3)
    for _ in range(30):
        qa = sc.start + np.r_[rng.uniform(0, 0.5, 2), rng.uniform(-0.3, 0.3, 4)]
        qb = qa + np.r_[rng.uniform(-0.5, 0.5, 2), rng.uniform(-4, 4, 4)]
        states = c.interpolate(qa, qb)
        assert np.array_equal(states[0], qa)
        assert c.motion_delta(states[-1], qb) == pytest.approx(np.zeros(6), abs=1e-12)
        assert _max_keypoint_step(c, states) <= c.delta * (1 + 1e-9)
        assert len(states) == int(c.steps_for(qa, qb)) + 1
        before = world.checks
        if world.check_motion(qa, qb):  # a valid motion checks every one of those states
            assert world.checks - before == len(states)
            assert world.is_valid_batch(states).all()
        else:
            assert not world.is_valid_batch(states).all()


def test_sweep_bound_bounds_the_true_travel():
    rng = np.random.default_rng(4)
    c = chain((0.9, 0.6, 1.2, 0.5))
    qa = np.c_[rng.uniform(0, 5, (200, 2)), rng.uniform(-3, 3, (200, 4))]
    qb = np.c_[rng.uniform(0, 5, (200, 2)), rng.uniform(-3, 3, (200, 4))]
    bound = c.sweep_bound(qa, qb)
    t = np.linspace(0, 1, 201)[:, None, None]
    Q = qa[None] + t * c.motion_delta(qa, qb)[None]
    P = c.keypoints(Q.reshape(-1, 6)).reshape(201, 200, 5, 2)
    travel = np.linalg.norm(np.diff(P, axis=0), axis=3).sum(axis=0).max(axis=1)
    assert np.all(travel <= bound * (1 + 1e-9))


def test_unwrap_path_makes_wrapping_angles_continuous():
    c = chain((1.0, 1.0))
    Q = np.array([[0, 0, 3.0, 3.0], [0, 0, -3.0, -3.0], [0, 0, -2.0, 3.0]])
    U = c.unwrap_path(Q)
    assert U[:, 2:] == pytest.approx(np.array([[3.0, 3.0], [TAU - 3.0, TAU - 3.0], [TAU - 2.0, 3.0]]))
    assert c.keypoints(U) == pytest.approx(c.keypoints(Q), abs=1e-12)


def test_densify_paths_is_densify_of_each_path():
    rng = np.random.default_rng(5)
    c = chain((0.9, 0.6, 1.2), width=0.2)
    paths = []
    for k in (1, 3, 2, 1, 4):
        W = np.c_[rng.uniform(0, 10, (k, 2)), rng.uniform(-3.1, 3.1, (k, 3))]
        W[:, 2] = np.where(np.arange(k) % 2, 3.1, -3.1)  # motions across the +-pi seam
        paths.append(W)
    dense, starts = c.densify_paths(paths)
    assert len(starts) == len(paths) + 1 and starts[-1] == len(dense)
    for k, W in enumerate(paths):
        assert np.array_equal(dense[starts[k]:starts[k + 1]], c.densify(W))
    assert c.densify_paths([])[0].shape == (0, 5)
