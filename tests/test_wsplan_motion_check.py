"""wsplan accepts a motion the way the judge does: valid at the δ samples *and* certified.

A constructed corner cut that every sample misses is rejected where it collides; and on a
tuning instance (seed < 1000) where checking samples alone let the shortening return a path the
judge rejects, wsplan now returns a certified one.
"""

from __future__ import annotations

import math

import numpy as np
from reference_geometry import robot_json, scenario_json

from scenarios import World, from_json, validate_path
from scenarios.family import build_instance, load_family
from scenarios.suites import family_paths
from wsplan.core.motion_check import check_paths, path_valid
from wsplan.pipelines.default import plan

SQUARE = [[4.0, 2.0], [5.0, 2.0], [5.0, 3.0], [4.0, 3.0]]
U = np.array([1.0, -1.0]) / math.sqrt(2)  # along the square's corner (5, 3)
OUT = np.array([1.0, 1.0]) / math.sqrt(2)


def _rod_past_corner(gap: float):
    """A one-link rod whose base passes the corner (5, 3) at distance ``gap`` (r = 0.1) between
    three waypoints; the middle motion's samples straddle the closest approach."""
    closest = np.array([5.0, 3.0]) + gap * OUT
    a, b = closest - 0.075 * U, closest + 0.075 * U
    h = math.pi / 4
    start = np.r_[a - 0.3 * U, h]
    sc = from_json(scenario_json([SQUARE], robot_json([0.5], width=0.2), start.tolist(), [b[0], b[1], h]),
                   check_states=False)
    return World(sc), np.vstack([start, np.r_[a, h], np.r_[b, h]]), np.r_[closest, h]


def test_a_corner_cut_between_valid_samples_is_rejected_at_its_motion_and_state():
    world, W, closest = _rod_past_corner(0.099)
    assert world.is_valid_batch(world.chain.densify(W)).all()  # the samples alone pass
    c = check_paths(world, [W, W[:2]])
    assert c[0].ok.tolist() == [True, False] and c[0].first_bad == 1 and c[1].first_bad is None
    assert not world.is_valid(c[0].bad_q[1])  # the state named collides, near the closest approach
    assert np.linalg.norm(c[0].bad_q[1][:2] - closest[:2]) < 0.05
    assert not path_valid(world, W) and path_valid(world, _rod_past_corner(0.12)[1])


def test_a_path_invalid_at_a_sample_names_that_sample():
    world, W, _ = _rod_past_corner(0.05)
    c = check_paths(world, [W])[0]
    assert not c.ok[1] and not world.is_valid(c.bad_q[1])


def test_wsplan_returns_a_certified_path_where_its_samples_alone_did_not_suffice():
    # rp_fixed_4r, tuning seed 86: checked at the samples only, the shortening cut a corner and
    # the judge rejected motion 9 -> 10 ("collides at t=0.72, link 4")
    family = load_family(next(p for p in family_paths("families") if p.name == "rp_fixed_4r.family.json"))
    sc = build_instance(family, 86).scenario
    res = plan(sc, 20.0, 1)
    assert res.status == "ok", res.reason
    v = validate_path(sc, res.waypoints)
    assert v.valid and v.certified and v.sample_valid


def test_path_check_answers_as_the_dense_samples_and_the_certificates():
    # the compiled check (samples in order up to the first invalid one, then the certificate)
    # against its definition: every δ sample of the densified paths, then certify_motions
    rng = np.random.default_rng(5)
    sc = from_json(scenario_json([SQUARE, [[1.0, 3.5], [2.0, 3.2], [1.6, 4.5]]], robot_json([0.6, 0.5, 0.4], width=0.2),
                                 [1.0, 1.0, 0.0, 0.0, 0.0], [6.0, 4.0, 0.0, 0.0, 0.0]), check_states=False)
    world = World(sc)
    counts = {True: 0, False: 0}
    for _ in range(150):
        paths = [np.r_[3.0, 2.5, 0, 0, 0] + np.cumsum(rng.normal(0, 1, (int(rng.integers(1, 6)), 5))
                                                     * np.r_[0.6, 0.6, 0.4, 0.4, 0.4], axis=0)
                 for _ in range(int(rng.integers(1, 4)))]
        D, starts = world.chain.densify_paths(paths)
        state_ok = world.is_valid_batch(D)
        for Q, c, first in zip(paths, check_paths(world, paths), starts[:-1]):
            n_steps = world.chain.steps_for(Q[:-1], Q[1:]) if len(Q) > 1 else np.zeros(0, int)
            certified, t = world.certify_motions(Q[:-1], Q[1:]) if len(Q) > 1 else (np.zeros(0, bool), None)
            a = first + np.r_[0, np.cumsum(n_steps)].astype(int)
            for i in range(len(Q) - 1):
                samples = state_ok[a[i] : a[i + 1] + 1]
                assert c.ok[i] == (samples.all() and certified[i])
                if not samples.all():  # the first invalid sample is named
                    np.testing.assert_array_equal(c.bad_q[i], D[a[i] + int(np.argmin(samples))])
                counts[bool(c.ok[i])] += 1
    assert min(counts.values()) > 50


def test_motion_sweeps_sum_to_the_judges_sweep_length():
    from scenarios import sweep_length
    from wsplan.core.motion_check import motion_sweeps

    rng = np.random.default_rng(8)
    sc = from_json(scenario_json([SQUARE], robot_json([0.6, 0.5, 0.4], width=0.2),
                                 [1.0, 1.0, 0.0, 0.0, 0.0], [6.0, 4.0, 0.0, 0.0, 0.0]), check_states=False)
    world = World(sc)
    paths = [np.cumsum(rng.normal(0, 1, (int(rng.integers(1, 7)), 5)), axis=0) for _ in range(40)]
    for Q, per_motion in zip(paths, motion_sweeps(world, paths)):
        assert per_motion.shape == (len(Q) - 1,)
        for i in range(len(Q) - 1):  # each motion's sweep is the judge's sweep of that motion alone
            assert math.isclose(per_motion[i], sweep_length(sc, Q[i : i + 2], world), rel_tol=1e-12)
        assert math.isclose(per_motion.sum(), sweep_length(sc, Q, world) if len(Q) > 1 else 0.0, rel_tol=1e-12,
                            abs_tol=1e-12)


def test_path_check_names_a_non_finite_waypoint_and_checks_each_waypoint_once():
    world, W, _ = _rod_past_corner(0.2)
    assert all(c.ok.all() for c in check_paths(world, [W]))
    bad = W.copy()
    bad[1, 2] = np.nan
    c = check_paths(world, [bad])[0]
    assert c.ok.tolist() == [False, False] and np.isnan(c.bad_q[0, 2]) and np.isnan(c.bad_q[1, 2])
    # a waypoint inside the square: the motion into it stops at its first invalid sample, and the
    # next motion checks its start, which no motion has checked yet
    inside = np.vstack([W[0], np.r_[4.5, 2.5, W[0, 2]], W[2]])
    first_invalid = int(np.argmin(world.is_valid_batch(world.chain.densify(inside[:2]))))
    assert 0 < first_invalid < world.chain.steps_for(inside[0], inside[1])
    before = world.checks
    c = check_paths(world, [inside])[0]
    assert world.checks - before == (first_invalid + 1) + 1
    assert c.ok.tolist() == [False, False]
    np.testing.assert_array_equal(c.bad_q[1], inside[1])
    # a motion that fails at its end waypoint: the next motion does not check that waypoint again
    xmin = world.bounds[0] + world.r
    qa, qb = np.r_[xmin + 1e-3, 2.0, W[0, 2]], np.r_[xmin - 1e-3, 2.0, W[0, 2]]
    assert world.is_valid(qa) and not world.is_valid(qb) and world.chain.steps_for(qa, qb) == 1
    before = world.checks
    c = check_paths(world, [np.stack([qa, qb, qa])])[0]
    assert world.checks - before == 2
    assert c.ok.tolist() == [False, False]
    np.testing.assert_array_equal(c.bad_q, np.stack([qb, qb]))
