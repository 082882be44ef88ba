"""The FindNextState attempt loop (wsplan.pipelines.attempts.AttemptContext.realize): which candidate
(attempt, corridor) comes when, and that a hopeless candidate cannot spend the budget."""

import time
from types import SimpleNamespace

import numpy as np
from test_wsplan_subdivision import corner_scenario

import scenarios as sc
from scenarios.generators import generate
from wsplan.core.keypoints import KeypointTree
from wsplan.pipelines.attempts import AttemptContext
from wsplan.pipelines.default import plan
from wsplan.pipelines.run import StageTimers
from wsplan.realize.coordination import CoordinationOptions
from wsplan.realize.subdivision import Realizer, SubdivisionOptions
from wsplan.states.find_next_state import FNSOptions, KeypointSpace

NO_SEARCH = {"restart_steps": 0}  # the planner's joint_search off: its attempts alone


WALL = [[2.8, 0.0], [3.2, 0.0], [3.2, 6.0], [2.8, 6.0]]  # across the whole box


def two_link_box(obstacle):
    """A mobile two-link chain to move across a 6 x 6 box with one obstacle in it."""
    return sc.from_json({
        "format": "wsplan-scenario/1", "name": "box", "bounds": [0, 0, 6, 6], "obstacles": [{"polygon": obstacle}],
        "robot": {"kind": "planar_chain", "links": [0.6, 0.6], "width": 0.1, "base": "mobile"},
        "start": {"base": [1.0, 3.0], "angles": [0.0, 0.0]}, "goal": {"base": [4.2, 3.0], "angles": [0.0, 0.0]}})


class _Corridors:
    """A path source whose query from key point k's start offers corridors ``[k, 0], [k, 1], ...``
    (``counts[k]`` of them), recording the queries it answers lazily."""

    def __init__(self, counts):
        self.counts, self.pulled = counts, []

    def corridors(self, a, b):
        k = int(a[0])
        for i in range(self.counts[k]):
            self.pulled.append((k, i))
            yield [k, i]


def _context(counts, max_paths=4):
    source = _Corridors(counts)
    opts = SimpleNamespace(max_topological_paths=max_paths)
    return AttemptContext(None, None, source, opts, None, None, 0.1, StageTimers()), source


def _ends():
    P = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])  # key point k sits at x = k
    return P, P + 5.0


def test_corridors_first_tries_every_attempts_cheapest_corridor_before_any_second_one():
    ctx, source = _context({0: 3, 2: 2})
    attempts = [("direct", 0, False), ("turn", 2, False), ("direct", 2, False)]
    got = [(a, n, c) for a, n, c in ctx.candidates(attempts, *_ends(), corridors_first=True)]
    assert [(a[0], a[1], n) for a, n, _ in got] == [
        ("direct", 0, 0), ("turn", 2, 0), ("direct", 2, 0),  # every attempt in its cheapest corridor
        ("direct", 0, 1), ("direct", 2, 1),  # a turn has a single candidate
        ("direct", 0, 2)]
    assert [c for a, _, c in got if a[0] == "direct" and a[1] == 0] == [[0, 0], [0, 1], [0, 2]]
    assert [c for a, _, c in got if a[0] == "turn"] == [None]


def test_attempt_by_attempt_is_the_papers_order_and_corridors_are_searched_lazily():
    ctx, source = _context({0: 3, 2: 2}, max_paths=2)
    attempts = [("direct", 0, False), ("direct", 2, False)]
    it = ctx.candidates(attempts, *_ends(), corridors_first=False)
    assert next(it)[1:] == (0, [0, 0]) and source.pulled == [(0, 0)]  # nothing searched ahead
    assert [(a[1], n) for a, n, _ in it] == [(0, 1), (2, 0), (2, 1)]  # at most max_topological_paths each
    assert list(ctx.candidates(attempts, *_ends(), corridors_first=True, max_corridors=1)) == [
        (attempts[0], 0, [0, 0]), (attempts[1], 0, [2, 0])]


def test_a_realization_says_whether_it_ran_out_of_subdivisions_or_of_depth():
    s = corner_scenario()  # its one stretch sweeps a link across the obstacle's corner: it needs a subdivision
    world = sc.World(s)
    states = np.concatenate([world.chain.keypoints(s.start), world.chain.keypoints(s.goal)])
    rm = sc.disc_roadmap(s, conservative=True)

    def run(sub):
        realizer = Realizer(world, KeypointTree.chain(s.robot).with_root(2), KeypointSpace(world, 0.01),
                            rm.shortest_path, CoordinationOptions(push_keypoints=True), FNSOptions(), sub,
                            None, {}, time.perf_counter() + 30)
        return realizer.run(states, s.start, s.goal)

    out_of_total = run(SubdivisionOptions(max_subdivisions=0))
    assert not out_of_total.ok and out_of_total.out_of_subdivisions and "all 0 used" in out_of_total.reason
    out_of_depth = run(SubdivisionOptions(max_depth=0))
    assert not out_of_depth.ok and not out_of_depth.out_of_subdivisions
    full = run(SubdivisionOptions())
    assert full.ok and not full.out_of_subdivisions, full.reason


def test_dead_end_corridor_whose_forward_leads_fail_in_every_corridor_is_solved_without_trying_them_all():
    # corridor tuning seed 6: the trails fail, and so do the turns and the forward leads, in each of
    # their four corridors (0.1-0.6 s apiece); the old attempt-by-attempt loop realized 17 candidates
    # with 262 subdivisions (4 CPU s, the budget of a loaded machine) before the backward lead solved
    # in its cheapest corridor with 4
    s = generate("corridor", 6, links=4, width=0.2, link_length=0.9)
    res = plan(s, 60.0, 0)
    assert res.solved, res.reason
    assert sc.validate_path(s, res.waypoints).valid
    assert res.stats["subdivisions"] < 130, res.stats["subdivisions"]


def test_a_fixed_base_tries_first_the_corridor_it_can_sweep_through():
    # chain16_fixed tuning seed 82: the tip's cheapest corridors go round the other side of an
    # obstacle from the goal chain (the loop of start chain, tip path and goal chain encloses it);
    # deferring them, the first attempt solves in the first corridor it realizes
    from wsplan.pipelines.default import plan

    s = sc.generate("random_polygons", 82, links=16, width=0.08, link_length=0.35, base="fixed", count=8)
    deferred = plan(s, budget_s=10, joint_pool=False, drag_pools=False)
    assert deferred.solved and sc.validate_path(s, deferred.waypoints).valid
    assert deferred.stats["topological_paths_tried"] == 1
    cheapest_first = plan(s, budget_s=10, defer_enclosing=False, joint_pool=False, drag_pools=False)
    assert cheapest_first.stats["topological_paths_tried"] > 1


def test_a_long_fixed_base_arm_the_tip_drag_cannot_move_goes_by_its_joint_space_motion():
    # chain16_fixed tuning seed 89: dragged by its tip (either way, in every corridor) the arm's
    # stretches still collide after six nested subdivisions; the joint-space motion, its colliding
    # gaps subdivided and bridged, is a valid path
    s = sc.generate("random_polygons", 89, links=16, width=0.08, link_length=0.35, base="fixed", count=8)
    dragged = plan(s, budget_s=2, joint_pool=False, drag_pools=False, joint_search=NO_SEARCH)
    assert not dragged.solved
    res = plan(s, budget_s=2, drag_pools=False, joint_search=NO_SEARCH)
    assert res.solved and sc.validate_path(s, res.waypoints).valid


def test_a_long_fixed_base_arms_drag_realized_as_a_pool_keeps_its_valid_motions():
    # chain16_fixed tuning seed 116: stretch by stretch, a coordinated stretch of every drag still
    # collides after six nested subdivisions (and the joint-space motion self-collides almost
    # throughout); realized as a pool, the drag's own valid linear motions stand where a coordinated
    # stretch collides, and only the gaps between them are subdivided
    s = sc.generate("random_polygons", 116, links=16, width=0.08, link_length=0.35, base="fixed", count=8)
    by_stretch = plan(s, budget_s=2, drag_pools=False, joint_search=NO_SEARCH)
    assert not by_stretch.solved
    res = plan(s, budget_s=2, joint_search=NO_SEARCH)
    assert res.solved and sc.validate_path(s, res.waypoints).valid


def test_a_long_fixed_base_arm_every_attempt_misses_is_found_by_the_joint_space_search():
    # chain16_fixed tuning seed 148: every FindNextState attempt and the joint-space pool still
    # collide after six nested subdivisions; the restarted joint-space search, given the second
    # half of the budget, finds a path, which is realized and shortened as a pool
    s = sc.generate("random_polygons", 148, links=16, width=0.08, link_length=0.35, base="fixed", count=8)
    attempts_only = plan(s, budget_s=4, joint_search=NO_SEARCH)
    assert not attempts_only.solved
    res = plan(s, budget_s=4)
    assert res.solved and sc.validate_path(s, res.waypoints).valid
    assert res.time_s <= 4 * 1.05


def test_no_joint_space_search_where_no_disc_path_reaches_the_goal():
    # a wall across the whole box: the attempts fail for want of a disc path, and a search in
    # joint space could not do better, so none runs
    blocked = two_link_box(WALL)
    res = plan(blocked, budget_s=2)
    assert not res.solved and "no joint-space search" in res.reason, res.reason


def test_without_any_attempt_the_search_still_runs_and_its_reason_is_reported(monkeypatch):
    # should the FindNextState pipeline offer no attempt at all, the last resort runs as usual,
    # and a failure says what the search found, not "no topological path"
    monkeypatch.setattr(AttemptContext, "leading_attempts", lambda self, Ps, Pg: [])
    open_box = two_link_box([[2.8, 2.6], [3.2, 2.6], [3.2, 3.4], [2.8, 3.4]])  # a pillar in the straight way
    res = plan(open_box, budget_s=2, use_trails=False)
    assert res.solved and res.stats["solved_by"].startswith("search:"), res.reason
    walled = two_link_box(WALL)
    res = plan(walled, budget_s=2, use_trails=False)
    assert not res.solved and "no joint-space search (no FindNextState attempt before it)" in res.reason, res.reason


def test_the_joint_space_pool_steps_no_key_point_further_than_the_leader_step():
    from wsplan.pipelines.attempts import joint_motion

    s = sc.generate("random_polygons", 3, links=16, width=0.08, link_length=0.35, base="fixed", count=8)
    chain = sc.World(s).chain
    Q = joint_motion(chain, s.start, s.goal, 0.175)
    assert np.array_equal(Q[0], s.start) and np.array_equal(Q[-1], s.goal)
    P = chain.keypoints(Q)
    assert np.linalg.norm(np.diff(P, axis=0), axis=2).max() <= 0.175 + 1e-9
    assert len(Q) <= np.ceil(float(chain.sweep_bound(s.start, s.goal)) / 0.175) + 1
