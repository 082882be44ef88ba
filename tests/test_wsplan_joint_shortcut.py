"""The joint-space shortcut pass: it only ever returns a path the judge accepts, never a longer one."""

import math
import time
from pathlib import Path

import numpy as np
import pytest

import scenarios as sc
from scenarios.family import build_instance, load_family
from wsplan.pipelines.default import plan
from wsplan.realize.joint_shortcut import JointShortcutOptions, shortcut_path

FAMILIES = Path(sc.__file__).parent / "suites" / "families"


def _open_world():
    s = sc.Scenario("open", (0, 0, 8, 4), [], sc.Robot((0.5, 0.5), 0.2), np.r_[1.0, 2, 0, 0], np.r_[5.0, 2, 0, 0])
    return s, sc.World(s)


def test_a_swinging_joint_is_straightened():
    s, world = _open_world()
    # the first joint swings out and back, then a straight move
    detour = np.array([s.start, [2, 2, 1.5, 0], [3, 2, -1.5, 0], [4, 2, 0, 0], s.goal])
    out = shortcut_path(world, detour, JointShortcutOptions())
    assert out.accepted > 0
    assert sc.validate_path(s, out.waypoints, world).valid
    assert out.sweep_after < out.sweep_before
    assert out.sweep_after == pytest.approx(sc.sweep_length(s, out.waypoints, world))
    assert out.sweep_after == pytest.approx(12.0, rel=0.02)  # three key points, 4 units each
    np.testing.assert_array_equal(out.waypoints[0], s.start)
    np.testing.assert_array_equal(out.waypoints[-1], s.goal)


def test_untouched_motions_are_the_original_ones():
    s, world = _open_world()
    straight = np.array([s.start, [3, 2, 0, 0], s.goal])  # nothing to shorten
    out = shortcut_path(world, straight, JointShortcutOptions())
    assert out.accepted == 0
    np.testing.assert_array_equal(out.waypoints, straight)


@pytest.mark.parametrize("family,seed", [("door_4r", 3), ("rp_dense_4r", 5), ("rp_fixed_4r", 2)])
def test_planned_paths_stay_valid_never_longer_and_deterministic(family, seed):
    s = build_instance(load_family(FAMILIES / f"{family}.family.json"), seed).scenario  # tuning seeds
    world = sc.World(s)
    res = plan(s, 10.0, 0, joint_shortcut={"tries": 0})
    assert res.solved, res.reason
    a = shortcut_path(world, res.waypoints, JointShortcutOptions())
    b = shortcut_path(world, res.waypoints, JointShortcutOptions())
    np.testing.assert_array_equal(a.waypoints, b.waypoints)
    assert sc.validate_path(s, a.waypoints, world).valid
    assert a.sweep_after <= a.sweep_before == pytest.approx(sc.sweep_length(s, res.waypoints, world))
    if s.robot.base == "fixed":
        assert np.all(a.waypoints[:, :2] == s.start[:2])
    # the planner runs the same pass last
    full = plan(s, 10.0, 0)
    np.testing.assert_allclose(full.waypoints, a.waypoints)
    assert full.stats["joint_shortcut"]["sweep_after"] == pytest.approx(a.sweep_after)


def test_stops_at_the_deadline_and_when_it_stops_gaining():
    s, world = _open_world()
    detour = np.array([s.start, [2, 2, 1.5, 0], [3, 2, -1.5, 0], s.goal])
    late = shortcut_path(world, detour, JointShortcutOptions(), deadline=time.perf_counter() - 1.0)
    assert late.tries == 0 and late.waypoints is not None
    np.testing.assert_array_equal(late.waypoints, detour)
    stalled = shortcut_path(world, detour, JointShortcutOptions(tries=100_000, min_gain=math.inf))
    assert stalled.tries == JointShortcutOptions().stall_tries  # no window of tries can gain infinitely much
    off = shortcut_path(world, detour, JointShortcutOptions(tries=0))
    assert off.tries == 0 and off.sweep_after == off.sweep_before
