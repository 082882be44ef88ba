"""The local joint-space bridge (wsplan.realize.local_bridge): the trail pools' gaps that the paper's
subdivision cannot free."""

import numpy as np
import pytest

import scenarios as sc
from wsplan.core.motion_check import check_paths
from wsplan.realize.local_bridge import BridgeOptions, bridge


def pillar_scenario(pillar=(2.8, 2.8, 3.2, 3.2)):
    """A rod whose straight motion from start to goal goes through a pillar."""
    x0, y0, x1, y1 = pillar
    return sc.from_json({
        "format": "wsplan-scenario/1", "name": "pillar", "bounds": [0, 0, 6, 6],
        "obstacles": [{"polygon": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]}],
        "robot": {"kind": "planar_chain", "links": [1.0], "width": 0.2, "base": "mobile"},
        "start": {"base": [0.8, 3.0], "angles": [0.0]},
        "goal": {"base": [4.2, 3.0], "angles": [0.0]}})


def test_bridge_goes_round_what_the_straight_motion_hits():
    s = pillar_scenario()
    world = sc.World(s)
    assert not world.check_motion(s.start, s.goal)
    W = bridge(world, s.start, s.goal, BridgeOptions(max_steps=5000, max_seconds=5))
    assert W is not None
    assert np.array_equal(W[0], s.start) and np.array_equal(W[-1], s.goal)
    assert check_paths(world, [W])[0].first_bad is None  # every motion by the judge's rule
    assert sc.validate_path(s, W).valid


def test_bridge_is_deterministic():
    s = pillar_scenario()
    opts = BridgeOptions(max_steps=5000, max_seconds=5)
    a = bridge(sc.World(s), s.start, s.goal, opts)
    b = bridge(sc.World(s), s.start, s.goal, opts)
    assert np.array_equal(a, b)


def test_bridge_off_and_unreachable():
    s = pillar_scenario()
    assert bridge(sc.World(s), s.start, s.goal, BridgeOptions(max_steps=0)) is None
    walled = pillar_scenario((2.8, 0.0, 3.2, 6.0))  # a wall across the whole box
    assert bridge(sc.World(walled), walled.start, walled.goal, BridgeOptions(max_seconds=0.2)) is None


def test_bridge_options_are_declared_and_the_paper_pipeline_has_none():
    from wsplan.pipelines.default import PlannerOptions
    from wsplan.pipelines.paper import PaperOptions

    assert PlannerOptions().subdivision.bridge.max_steps > 0
    assert PaperOptions().subdivision.bridge.max_steps == 0
    opts = PlannerOptions.from_kwargs(subdivision={"bridge": {"max_steps": 0}})
    assert opts.subdivision.bridge.max_steps == 0
    try:
        PlannerOptions.from_kwargs(subdivision={"bridge": {"max_seconds": -1}})
    except sc.OptionError as exc:
        assert "subdivision.bridge.max_seconds" in str(exc)
    else:
        raise AssertionError("a negative bridge time was accepted")


def test_rooms_gap_the_subdivision_cannot_free_is_solved():
    # rooms_4r tuning seed 27 (below 1000): a gap of the trail pool defeats the paper's
    # subdivision (without the bridge the planner runs out of a 5 s budget); solved now, judged valid
    from wsplan.pipelines.default import plan

    s = sc.generate("rooms", 27, links=4, width=0.2, link_length=0.9)
    r = plan(s, budget_s=10)
    assert r.solved, r.reason
    assert sc.validate_path(s, r.waypoints).valid


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_long_arm_is_bridged_although_almost_every_random_state_crosses_itself(seed):
    # a 16-link fixed-base arm among random polygons (tuning seeds): about 2 % of its random states
    # are valid, so the trees must grow towards invalid samples too, as RRT-Connect's do
    s = sc.generate("random_polygons", seed, links=16, width=0.08, link_length=0.35, base="fixed", count=8)
    W = bridge(sc.World(s), s.start, s.goal, BridgeOptions(max_steps=2000))
    assert W is not None
    assert sc.finalize(s, True, W, 0.0, 0.0, 0, {}).solved


def test_a_long_connect_is_resumed_so_the_deadline_is_seen_every_chunk(monkeypatch):
    # chain16_fixed tuning seed 4: a tree of a fixed-base arm can connect for thousands of steps;
    # each compiled call must stop after its chunk of steps (the deadline is only looked at between
    # calls) and resume the connect where it stopped, so the path is the one of a single call
    import wsplan.realize.local_bridge as lb

    s = sc.generate("random_polygons", 4, links=16, width=0.08, link_length=0.35, base="fixed", count=8)
    world = sc.World(s)
    opts = BridgeOptions(max_steps=3000, max_seconds=60)
    grow, steps_per_call = lb._grow, []

    def counted(Q, P, parent, size, state, *args):
        before = int(state[0])
        met = grow(Q, P, parent, size, state, *args)
        steps_per_call.append(int(state[0]) - before)
        return met

    monkeypatch.setattr(lb, "_grow", counted)
    chunked = bridge(world, s.start, s.goal, opts)
    assert max(steps_per_call) <= lb._CHUNK
    assert len(steps_per_call) > 3000 // lb._CHUNK // 2  # the search ran long enough to need resuming
    monkeypatch.setattr(lb, "_CHUNK", 10**9)
    whole = bridge(world, s.start, s.goal, opts)
    assert (chunked is None and whole is None) or np.array_equal(chunked, whole)


def test_search_restarts_until_it_finds_a_path_and_stops_at_its_deadline():
    import time

    from wsplan.realize.local_bridge import SearchOptions, search

    s = pillar_scenario()
    world = sc.World(s)
    # ten steps per search: the first searches stall, a later one (another random stream) gets through
    W = search(world, s.start, s.goal, SearchOptions(restart_steps=10), time.perf_counter() + 10)
    assert W is not None and np.array_equal(W[0], s.start) and np.array_equal(W[-1], s.goal)
    assert sc.validate_path(s, W).valid
    # one search of ten steps does not
    assert bridge(world, s.start, s.goal, BridgeOptions(max_steps=10, metric=SearchOptions().metric)) is None
    assert search(world, s.start, s.goal, SearchOptions(restart_steps=0), time.perf_counter() + 10) is None
    walled = pillar_scenario((2.8, 0.0, 3.2, 6.0))
    t0 = time.perf_counter()
    assert search(sc.World(walled), walled.start, walled.goal, SearchOptions(), t0 + 0.3) is None
    assert time.perf_counter() - t0 < 0.3 + 0.25  # the deadline, not the restarts, ends it


def test_the_joint_metric_weighs_each_angle_by_the_arm_it_swings_and_wraps():
    from wsplan.realize.local_bridge import _nearest_joint

    s = sc.Scenario("open", (0, 0, 6, 6), [], sc.Robot((1.0, 1.0), 0.2), np.r_[3.0, 3, 0, 0], np.r_[3.0, 3, 1, 1])
    world = sc.World(s)
    chain, (_, I) = world.chain, world.kernel_arrays()  # both angles wrap
    w = chain.angle_weights  # a1 swings the elbow and the tip (mean 1), a2 the tip only (mean 1/3)
    Q = np.array([[0.0, 0.0, 0.0, 0.9], [0.0, 0.0, 0.5, 0.0], [0.0, 0.0, 3.1, 0.0]])
    # a2 off by 0.9 (0.3) is nearer than a1 off by 0.5 (0.5)
    assert _nearest_joint(Q, 3, np.zeros(4), w, I) == 0
    # -3.1 is 0.08 from 3.1 the short way round
    assert _nearest_joint(Q, 3, np.r_[0.0, 0.0, -3.1, 0.0], w, I) == 2
    # the base counts by its Euclidean distance
    assert _nearest_joint(Q[:2] + [[2.0, 0, 0, 0], [0, 0, 0, 0]], 2, np.zeros(4), w, I) == 1
