"""The coordination optimizer (paper Section 4.1): monotone violation, fast convergence."""

import numpy as np
import pytest

import scenarios as sc
from wsplan.core.keypoints import KeypointTree
from wsplan.realize.coordination import CoordinationOptions, coordinate, coordinate_stretches, initial_paths


def _chain(n):
    robot = sc.Robot(tuple([1.0] * n), 0.2)
    return robot, sc.PlanarChain(robot), KeypointTree.chain(robot)


@pytest.mark.parametrize("alpha", [0.0, 0.25])
def test_two_link_violation_decreases_monotonically(alpha):
    robot, chain, tree = _chain(2)
    # a half-turn-ish swing: straight lines pull both links far off their length in the middle
    A = chain.keypoints(np.r_[0.0, 0.0, 0.0, 0.0])
    B = chain.keypoints(np.r_[0.5, 0.3, 0.9 * np.pi, 0.0])
    S = coordinate_stretches(A, B, tree, robot.delta, CoordinationOptions(alpha=alpha))
    v = [S.initial_violation] + S.violations
    assert S.initial_violation > 0.5
    assert S.converged
    assert all(b <= a + 1e-12 for a, b in zip(v, v[1:])), v
    assert tree.violation(S.P).max() < 0.05 * robot.delta


@pytest.mark.parametrize("n", [4, 6])
def test_open_space_converges_in_fewer_than_10_iterations(n):
    robot, chain, tree = _chain(n)
    rng = np.random.default_rng(7)
    iters = []
    for _ in range(10):
        qa = np.r_[rng.uniform(0, 5, 2), rng.uniform(-np.pi, np.pi), rng.uniform(-0.6, 0.6, n - 1)]
        qb = np.r_[qa[:2] + rng.uniform(-3, 3, 2), qa[2] + rng.uniform(-1.5, 1.5), rng.uniform(-0.6, 0.6, n - 1)]
        S = coordinate_stretches(chain.keypoints(qa), chain.keypoints(qb), tree, robot.delta, CoordinationOptions())
        assert S.converged
        iters.append(S.iterations)
        # exact ends, link lengths within tolerance everywhere
        assert np.allclose(S.P[0], chain.keypoints(qa)[0]) and np.allclose(S.P[-1], chain.keypoints(qb)[0])
        assert tree.violation(S.P).max() < 0.05 * robot.delta
    assert max(iters) < 10, iters


def test_batched_stretches_equal_single_ones_after_the_same_iterations():
    robot, chain, tree = _chain(4)
    qa = np.r_[1.0, 1.0, 0.0, 0.2, 0.2, 0.2]
    qb = np.r_[3.0, 2.0, 1.0, -0.2, 0.1, 0.3]
    qc = np.r_[4.0, 4.0, 2.0, 0.0, 0.0, 0.0]
    A = chain.keypoints(np.stack([qa, qb]))
    B = chain.keypoints(np.stack([qb, qc]))
    # tol_frac=0: every run does exactly max_iter iterations, so a batch and its members take the same steps
    same_steps = CoordinationOptions(tol_frac=0.0, max_iter=3)
    S = coordinate_stretches(A, B, tree, robot.delta, same_steps)
    assert S.iterations == 3
    for b in range(2):
        single = coordinate_stretches(A[b:b + 1], B[b:b + 1], tree, robot.delta, same_steps)
        assert single.iterations == 3
        np.testing.assert_allclose(S.stretch(b), single.stretch(0), rtol=0, atol=1e-12)
    converged = coordinate_stretches(A, B, tree, robot.delta, CoordinationOptions())
    assert converged.converged and tree.violation(converged.P).max() < 0.05 * robot.delta


def test_per_stretch_iterations_are_those_each_stretch_takes_alone():
    robot, chain, tree = _chain(4)
    qa = np.r_[1.0, 1.0, 0.0, 0.2, 0.2, 0.2]
    qb = np.r_[3.0, 2.0, 1.0, -0.2, 0.1, 0.3]
    qc = np.r_[3.0, 2.0, 2.5, 0.9, -0.8, 0.6]
    A = chain.keypoints(np.stack([qa, qa, qb]))
    B = chain.keypoints(np.stack([qa, qb, qc]))  # a standing stretch is born converged
    opts = CoordinationOptions(alpha_decay=1.0)
    S = coordinate_stretches(A, B, tree, robot.delta, opts)
    alone = [coordinate_stretches(A[b:b + 1], B[b:b + 1], tree, robot.delta, opts) for b in range(3)]
    assert S.stretch_iterations.tolist() == [s.iterations for s in alone]
    assert S.stretch_converged.tolist() == [s.converged for s in alone]
    assert S.stretch_iterations[0] == 0 and S.stretch_iterations.max() == S.iterations > 0


def test_a_nan_sample_never_converges_and_int_options_act_as_floats():
    robot, chain, tree = _chain(3)
    A = chain.keypoints(np.r_[0.0, 0.0, 0.0, 0.3, 0.3])
    B = chain.keypoints(np.r_[1.0, 0.5, 0.8, -0.3, 0.2])
    as_float = coordinate_stretches(A, B, tree, robot.delta, CoordinationOptions(alpha_decay=1.0, v_factor=3.0))
    as_int = coordinate_stretches(A, B, tree, robot.delta, CoordinationOptions(alpha_decay=1, v_factor=3))
    np.testing.assert_array_equal(as_int.P, as_float.P)
    S = initial_paths(A, B, np.array([6]))
    S.P[2, 1, 0] = np.nan
    coordinate(S, tree, robot.delta, CoordinationOptions(max_iter=5))
    assert not S.converged and np.isnan(S.violations[-1])


def test_compiled_iterations_equal_the_stepwise_ones_with_a_push_out():
    # without push_out the iterations run in one compiled loop; with one (here the identity) they
    # run step by step from Python: the same steps, so the same samples, history and counts
    robot, chain, tree = _chain(5)
    rng = np.random.default_rng(2)
    Q = np.c_[rng.uniform(0, 5, (6, 2)), rng.uniform(-2, 2, (6, 1)), rng.uniform(-1, 1, (6, 4))]
    A, B = chain.keypoints(Q[:3]), chain.keypoints(Q[3:])
    fused = coordinate_stretches(A, B, tree, robot.delta, CoordinationOptions())
    stepwise = coordinate_stretches(A, B, tree, robot.delta, CoordinationOptions(), push_out=lambda X: X)
    assert fused.iterations == stepwise.iterations > 1
    assert fused.violations == stepwise.violations and fused.converged == stepwise.converged
    assert np.array_equal(fused.P, stepwise.P)
    assert np.array_equal(fused.stretch_iterations, stepwise.stretch_iterations)


def test_a_nan_stretch_does_not_keep_the_others_of_its_batch_from_converging():
    robot, chain, tree = _chain(3)
    qa, qb = np.r_[1.0, 1.0, 0.0, 0.3, 0.3], np.r_[2.0, 1.5, 0.5, -0.2, 0.2]
    A, B = chain.keypoints(np.stack([qa, qa])), chain.keypoints(np.stack([qb, qb]))
    S = initial_paths(A, B, np.array([6, 6]))
    S.P[2, 1, 0] = np.nan  # a sample of stretch 0
    coordinate(S, tree, robot.delta, CoordinationOptions(max_iter=30))
    alone = coordinate_stretches(A[1:], B[1:], tree, robot.delta, CoordinationOptions(max_iter=30, min_steps=6))
    assert np.isnan(S.violations[-1]) and not S.converged and S.iterations == 30
    assert S.stretch_converged.tolist() == [False, True]
    assert S.stretch_iterations.tolist() == [30, alone.iterations]
