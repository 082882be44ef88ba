"""Certified motions: conservative advancement in the kernel and the judge.

A motion is certified only when it is free of collision everywhere, not only at the judge's
width/4 samples.  Checked against constructed corner cuts and touches, and against brute-force
sampling at 1e-4 of the width on random motions near obstacles and on folding chains.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference_geometry import random_polygons, robot_json, scenario_json

from scenarios import World, from_json, validate_path

SQUARE = [[4.0, 2.0], [5.0, 2.0], [5.0, 3.0], [4.0, 3.0]]
U = np.array([1.0, -1.0]) / math.sqrt(2)  # the rod passes the square's corner (5, 3) along U
OUT = np.array([1.0, 1.0]) / math.sqrt(2)


def _corner_scene(gap: float, before: float, after: float):
    """A rod (one link, pointing away from the corner) whose base passes the corner (5, 3) at
    distance ``gap``, from ``before`` ahead of the closest approach to ``after`` past it."""
    closest = np.array([5.0, 3.0]) + gap * OUT
    a, b = closest - before * U, closest + after * U
    heading = math.pi / 4
    start = [a[0] - 0.3 * U[0], a[1] - 0.3 * U[1], heading]
    sc = from_json(scenario_json([SQUARE], robot_json([0.5], width=0.2), start, [b[0], b[1], heading]),
                   check_states=False)
    return sc, np.r_[a, heading], np.r_[b, heading], np.r_[closest, heading]


def test_a_path_that_cuts_a_corner_between_two_samples_is_rejected_at_that_motion():
    # closest approach 0.099 < r = 0.1, midway between the samples at +-0.025 (3 steps of 0.05)
    sc, a, b, closest = _corner_scene(0.099, 0.075, 0.075)
    world = World(sc)
    assert world.chain.steps_for(a, b) == 3
    assert world.is_valid_batch(world.chain.interpolate(a, b)).all()  # every sample is valid ...
    assert not world.is_valid(closest)  # ... yet the state between two of them collides
    W = np.vstack([sc.start, a, b])
    v = validate_path(sc, W)
    assert v.sample_valid and not v.certified and not v.valid
    assert v.first_bad_index == 1 and "motion 1 -> 2 is not certified" in v.reason and "link 1" in v.reason
    cert = world.certify_motion(a, b)
    assert cert.outcome == 1 and cert.t == pytest.approx(0.5, abs=0.1)


def test_a_path_with_positive_clearance_is_certified():
    sc, a, b, _ = _corner_scene(0.12, 0.075, 0.075)
    v = validate_path(sc, np.vstack([sc.start, a, b]))
    assert v.valid and v.certified and v.sample_valid


def test_a_touching_motion_reaches_the_floor_and_says_so():
    # closest approach exactly r, a third of the way along: no bisection point lands on it
    sc, a, b, _ = _corner_scene(0.1, 0.05, 0.1)
    world = World(sc)
    cert = world.certify_motion(a, b)
    assert not cert.certified and cert.outcome == 2
    # the linear bound fails within ~sqrt(r * floor / speed) of a quadratic touch: ~1e-4 here
    assert cert.t == pytest.approx(1 / 3, abs=2e-3)
    assert "floor" in cert.reason
    sc2, a2, b2, _ = _corner_scene(0.1 + 1e-6, 0.05, 0.1)  # a micrometre away: certified
    assert World(sc2).certify_motion(a2, b2).certified


def _brute_force_valid(world: World, qa, qb, spacing: float) -> bool:
    steps = max(1, int(math.ceil(float(world.chain.sweep_bound(qa, qb)) / spacing)))
    return bool(world.is_valid_batch(world.chain.interpolate(qa, qb, steps=steps)).all())


def _near_contact_motions(sc, world, count, rng, scale):
    n = sc.robot.n_links
    xmin, ymin, xmax, ymax = sc.bounds
    Q = np.c_[rng.uniform(xmin, xmax, 40 * count), rng.uniform(ymin, ymax, 40 * count),
              rng.uniform(-math.pi, math.pi, (40 * count, n))]
    clear = world.clearance_batch(Q)
    Q = Q[(clear > 0) & (clear < 0.15)][:count]  # valid states near an obstacle or a link
    return Q, Q + rng.normal(0, scale, Q.shape)


def _check_against_brute_force(seed: int, count: int) -> None:
    sc = random_polygons(4, 10, seed=seed)
    world = World(sc)
    rng = np.random.default_rng(seed)
    qa, qb = _near_contact_motions(sc, world, count, rng, scale=0.03)
    assert len(qa) == count
    spacing = 1e-4 * sc.robot.width
    certified = 0
    for a, b in zip(qa, qb):
        if world.certify_motion(a, b).certified:
            certified += 1
            assert _brute_force_valid(world, a, b, spacing)
    assert 0.3 * count < certified < count  # both outcomes occur near obstacles


@pytest.mark.parametrize("seed, count", [(1, 60), pytest.param(1, 150, marks=pytest.mark.slow),
                                         pytest.param(2, 150, marks=pytest.mark.slow)])
def test_certified_motions_collide_nowhere_under_brute_force_sampling(seed, count):
    _check_against_brute_force(seed, count)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_2000_certified_motions_collide_nowhere_under_brute_force_sampling(seed):
    _check_against_brute_force(seed, 1000)


def test_batched_certificates_agree_with_one_by_one():
    sc = random_polygons(4, 10, seed=3)
    world = World(sc)
    qa, qb = _near_contact_motions(sc, world, 30, np.random.default_rng(3), scale=0.03)
    one = [world.certify_motion(a, b) for a, b in zip(qa, qb)]
    world.checks = 0
    ok, t = world.certify_motions(qa, qb)
    assert ok.tolist() == [c.certified for c in one] and 0 < ok.sum() < len(ok)
    assert np.allclose(t[~ok], [c.t for c in one if not c.certified]) and not t[ok].any()
    assert world.checks >= 2 * len(qa)  # it counts the states it evaluates
    with pytest.raises(ValueError, match="configurations"):
        world.certify_motions(qa, qb[:, :-1])


def test_self_collision_certificates_on_folding_motions():
    """A six-link chain folding in free space: a certified fold keeps every pair of non-adjacent
    links apart under brute-force sampling, and folds that pass through self-contact between
    two valid ends are caught."""
    sc = from_json(scenario_json([], robot_json([0.6] * 6, width=0.1), [6, 4] + [0] * 6, [6, 4] + [0] * 6))
    world = World(sc)
    rng = np.random.default_rng(4)
    spacing = 1e-3 * sc.robot.width  # folds sweep far: 1e-3 keeps this test short
    certified = self_rejections = 0
    for _ in range(600):
        qa = np.r_[6.0, 4.0, rng.uniform(-2.6, 2.6, 6)]
        qb = qa + np.r_[0.0, 0.0, rng.normal(0, 0.6, 6)]
        if not (world.is_valid(qa) and world.is_valid(qb)):
            continue
        cert = world.certify_motion(qa, qb)
        if cert.certified:
            certified += 1
            if certified <= 60:
                assert _brute_force_valid(world, qa, qb, spacing)
        else:
            assert "self-contact of links" in cert.part  # nothing else is there to touch
            if cert.outcome == 1:  # the state it names collides
                assert not world.is_valid(qa + cert.t * world.chain.motion_delta(qa, qb))
            self_rejections += 1
    assert certified > 200 and self_rejections > 5


def test_certificates_count_their_states_and_need_few_in_open_space():
    sc, a, b, _ = _corner_scene(0.5, 0.075, 0.075)
    world = World(sc)
    far = a + np.r_[3.0, 3.0, 0.0]
    world.checks = 0
    assert world.certify_motion(far, far + np.r_[0.5, 0.0, 0.0]).certified
    assert 2 <= world.checks < world.chain.steps_for(far, far + np.r_[0.5, 0.0, 0.0]) + 1


def test_the_judge_command_prints_the_certificate_and_fails_an_uncertified_path(tmp_path, capsys):
    import json

    from bench.cli import main
    from scenarios import PathFile, save, save_path

    sc, a, b, _ = _corner_scene(0.099, 0.075, 0.075)
    scen = tmp_path / "corner.json"
    save(sc, scen)
    cut = tmp_path / "cut.json"
    save_path(PathFile(sc.name, "test", True, np.vstack([sc.start, a, b])), cut)
    assert main(["scenario", "judge", str(scen), str(cut)]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["certified"] is False and out["verdict"]["sample_valid"] is True
    assert 0 < out["min_clearance"] < 0.03  # positive at the samples, yet the motion collides
    sc2, a2, b2, _ = _corner_scene(0.12, 0.075, 0.075)
    save(sc2, scen)
    save_path(PathFile(sc2.name, "test", True, np.vstack([sc2.start, a2, b2])), cut)
    assert main(["scenario", "judge", str(scen), str(cut)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["certified"] is True and 0.02 <= out["min_clearance"] < 0.03  # over the samples
