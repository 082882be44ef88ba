"""Follow the leader along a trail (wsplan.states.trail): exact ends and link lengths, followers on the
trail, the relaxation clears the chords that cut a door's jambs, the pool realization and the
final shortening pass (wsplan.realize.subdivision.Realizer.shortcut)."""

import time
from pathlib import Path

import numpy as np
import pytest
import shapely

import scenarios as sc
from wsplan.core.keypoints import KeypointTree
from wsplan.core.polyline import arclength, point_at, resample
from wsplan.realize.coordination import CoordinationOptions
from wsplan.realize.subdivision import Realized, Realizer, SubdivisionOptions
from wsplan.states.find_next_state import FNSOptions, KeypointSpace
from wsplan.states.trail import TrailRelaxer, behind, leg_states, motions_ok

DOOR = Path(__file__).with_name("door_4r.json")
QUICK = Path(__file__).resolve().parents[1] / "scenarios" / "suites" / "quick"


def _door():
    s = sc.load(DOOR)
    world = sc.World(s)
    chain = world.chain
    return s, world, chain, chain.keypoints(s.start)[0], chain.keypoints(s.goal)[0]


def _on_polyline(P, T):
    d = shapely.distance(shapely.LineString(T), shapely.points(P))
    return np.max(d)


def test_leg_starts_and_ends_exactly_with_exact_links_on_the_trail():
    s, world, chain, Ps, Pg = _door()
    path = sc.disc_roadmap(s, 2 * s.robot.radius, conservative=True).shortest_path(Ps[4], Pg[0])[1]
    S = leg_states(Ps, 4, path, Pg, 0.2)
    assert np.array_equal(S[0], Ps) and np.allclose(S[-1], Pg, atol=1e-9)
    assert np.abs(np.linalg.norm(np.diff(S, axis=1), axis=2) - chain.lengths).max() < 1e-9
    trail = np.vstack([Ps[::-1], path, Pg[::-1]])  # tail (kp 0) ... leader (kp 4)
    assert max(_on_polyline(P, trail) for P in S) < 1e-9


def test_leg_without_the_start_chain_begins_with_the_chain_on_the_path():
    Ps = np.column_stack([np.linspace(0.0, 3.6, 5), np.zeros(5)])  # a 4-link chain, leader 4 at (3.6, 0)
    lengths = np.full(4, 0.9)
    up = np.array([[3.6, 0.0], [3.6, 6.0]])  # the leader's way leaves at a right angle: longer than the chain
    S = leg_states(Ps, 4, up, None, 0.2, from_chain=False)
    assert _on_polyline(S[0], up) < 1e-9 and np.allclose(S[0][4], [3.6, 3.6])
    assert np.abs(np.linalg.norm(np.diff(S, axis=1), axis=2) - lengths).max() < 1e-9
    assert np.allclose(S[-1][4], [3.6, 6.0])
    short = np.array([[3.6, 0.0], [3.6, 2.0]])  # shorter than the chain: straight behind the leader
    S = leg_states(Ps, 4, short, None, 0.2, from_chain=False)
    assert _on_polyline(S[0], [[3.6, -3.6], [3.6, 0.0]]) < 1e-9


def test_behind_is_the_nearest_point_back_along_the_trail():
    T = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])  # a U: the start is also 1 away
    c = arclength(T)
    p = point_at(T, c, np.array([3.0]))
    s = behind(T, c, p, np.array([3.0]), 1.0)
    assert np.isclose(s[0], 2.0)  # (1, 1), not (0, 0) on the first leg


def _behind_everywhere(T, c, p, sp, l):
    """The definition of :func:`behind` over every segment at once (circle-segment roots)."""
    a, d = T[:-1], np.diff(T, axis=0)
    f = a[None] - p[:, None]
    A = np.einsum("sj,sj->s", d, d)[None]
    B = 2 * np.einsum("msj,sj->ms", f, d)
    C = np.einsum("msj,msj->ms", f, f) - l * l
    disc = B * B - 4 * A * C
    sq = np.sqrt(np.where(disc >= 0, disc, 0.0))
    best = np.full(len(p), -np.inf)
    for sgn in (1.0, -1.0):
        t = (-B + sgn * sq) / (2 * A)
        s = c[None, :-1] + t * np.sqrt(A)
        good = (disc >= 0) & (t >= -1e-12) & (t <= 1 + 1e-12) & (s < sp[:, None] - 1e-9 * l)
        best = np.maximum(best, np.where(good, s, -np.inf).max(axis=1))
    return np.where(np.isfinite(best), np.maximum(best, 0.0), 0.0)


def test_behind_scanning_back_answers_as_the_search_of_the_whole_trail():
    # a long wiggly trail of short segments with hairpins: most answers lie a few segments back,
    # some (a circle larger than the hairpin's way back, a point near the start) far back or none
    rng = np.random.default_rng(3)
    heading = np.cumsum(rng.normal(scale=0.5, size=300)) + np.where(np.arange(300) % 60 < 3, np.pi / 3, 0.0)
    T = np.cumsum(0.2 * np.stack([np.cos(heading), np.sin(heading)], axis=1), axis=0)
    c = arclength(T)
    sp = np.r_[0.0, rng.uniform(0.0, c[-1], 200), c[-1], c[50:60]]  # ... and predecessors on vertices
    p = point_at(T, c, sp)
    for link in (0.2, 0.9, 3.0, 40.0):
        whole = _behind_everywhere(T, c, p, sp, link)
        assert behind(T, c, p, sp, link) == pytest.approx(whole, rel=0, abs=1e-12)
    assert (whole == 0.0).any()  # some predecessors have no point that far back


def diagonal_door():
    # a straight chain heads for a door at 40 degrees and leaves it at 40 degrees the other way
    return sc.from_json({
        "format": "wsplan-scenario/1", "name": "diagonal_door", "bounds": [0, 0, 12, 8],
        "obstacles": [{"polygon": [[5.85, 0], [6.15, 0], [6.15, 3.78], [5.85, 3.78]]},
                      {"polygon": [[5.85, 4.22], [6.15, 4.22], [6.15, 8], [5.85, 8]]}],
        "robot": {"kind": "planar_chain", "links": [0.9] * 4, "width": 0.2, "base": "mobile"},
        "start": {"base": [1.0, 7.0], "angles": [-0.7, 0, 0, 0]},
        "goal": {"base": [7.5, 1.5], "angles": [0.7, 0, 0, 0]}})


def test_resampling_places_the_points_of_the_arclength_linspace():
    rng = np.random.default_rng(3)
    for _ in range(50):
        T = np.cumsum(rng.normal(0, 1, (int(rng.integers(2, 12)), 2)), axis=0)
        h = float(rng.uniform(0.05, 2.0))
        c = arclength(T)
        n = max(1, int(np.ceil(c[-1] / h)))
        R = resample(T, h)
        assert np.array_equal(R, point_at(T, c, np.linspace(0.0, c[-1], n + 1)))
        # the compiled polyline helpers give numpy's floats
        assert np.array_equal(c, np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(T, axis=0), axis=1))])
        s = rng.uniform(-0.5, c[-1] + 0.5, 20)
        i = np.clip(np.searchsorted(c, s, side="right") - 1, 0, len(T) - 2)
        t = (s - c[i]) / np.where(c[i + 1] > c[i], c[i + 1] - c[i], 1.0)
        assert np.array_equal(point_at(T, c, s), T[i] + t[:, None] * (T[i + 1] - T[i]))
        assert np.allclose(R[[0, -1]], T[[0, -1]], rtol=0, atol=1e-12)


def test_relaxation_clears_the_chords_at_a_door():
    # the disc path (clearance 2r) bends right at the jambs: the link behind the leader cuts them
    s = diagonal_door()
    world = sc.World(s)
    chain = world.chain
    Ps, Pg = chain.keypoints(s.start)[0], chain.keypoints(s.goal)[0]
    r = s.robot.radius
    path = sc.disc_roadmap(s, 2 * r, conservative=True).shortest_path(Ps[4], Pg[0])[1]
    relaxer = TrailRelaxer(world, shapely.union_all(world.polygons), 1.3 * r, 0.2, iters=30)

    def bad_motions(body):
        pool = leg_states(Ps, 4, body, Pg, 0.2)
        Q = chain.from_keypoints(pool)
        Q[0], Q[-1] = s.start, s.goal
        return int((~motions_ok(world, Q)[0]).sum()), pool, Q

    before = bad_motions(path)[0]
    after, pool, Q = bad_motions(relaxer.relax(Ps[::-1], path, Pg[::-1], chain.lengths))
    assert before > 10 and after == 0


def _door_pool():
    """The relaxed trail's pool of states through the door, its configurations, their motions' validity and
    sweep, and a Realizer for it."""
    s, world, chain, Ps, Pg = _door()
    r = s.robot.radius
    path = sc.disc_roadmap(s, 2 * r, conservative=True).shortest_path(Ps[4], Pg[0])[1]
    relaxer = TrailRelaxer(world, shapely.union_all(world.polygons), 1.3 * r, 0.2, iters=30)
    pool = leg_states(Ps, 4, relaxer.relax(Ps[::-1], path, Pg[::-1], chain.lengths), Pg, 0.2)
    Q = chain.unwrap_path(chain.from_keypoints(pool))
    Q[0], Q[-1] = s.start, s.goal
    ok, sweep = motions_ok(world, Q)
    realizer = Realizer(world, KeypointTree.chain(s.robot), KeypointSpace(world, 0.01), lambda a, b: (0.0, None),
                        CoordinationOptions(), FNSOptions(), SubdivisionOptions(), None, {}, time.perf_counter() + 10)
    return s, pool, Q, ok, sweep, realizer


def test_pool_realization_is_valid_and_no_longer_than_the_pool():
    s, pool, Q, ok, sweep, realizer = _door_pool()
    assert ok.all()
    res = realizer.run_pool(pool, Q, ok)
    assert res.ok
    assert sc.validate_path(s, res.waypoints).valid
    assert sc.sweep_length(s, res.waypoints) <= sweep.sum() * (1 + 1e-9)
    assert len(res.waypoints) < len(Q) * 4


def test_shortening_pass_keeps_the_ends_and_validity_and_never_lengthens():
    s, pool, Q, ok, _, realizer = _door_pool()
    assert ok.all()
    # the pool's own motions as the path: plenty of room to shorten
    res = Realized(True, Q, pool, pool)
    before = sc.sweep_length(s, res.waypoints)
    res = realizer.shortcut(res, rounds=4)
    assert res.pruned > 0
    assert np.array_equal(res.waypoints[0], s.start) and np.array_equal(res.waypoints[-1], s.goal)
    assert len(res.keypoint_paths) == len(res.waypoints)
    assert sc.validate_path(s, res.waypoints).valid
    assert sc.sweep_length(s, res.waypoints) < before


def test_trails_take_the_chosen_corridor_and_none_past_the_last():
    from wsplan.pipelines.trails import Trails
    from wsplan.states.trail import TrailOptions
    from wsplan.workspace.path_source import PathSource

    s, world, chain, Ps, Pg = _door()  # the door: a single corridor
    source = PathSource(s)
    trails = Trails(s, world, source, TrailOptions())
    corridor = next(iter(source.corridors(Ps[0], Pg[-1])))
    length, path = trails.path(Ps[0], Pg[-1], 1.0)
    assert np.isfinite(length) and len(path) >= 2
    assert length == source.path(Ps[0], Pg[-1], corridor, radius=s.robot.radius)[0]
    trails = trails.in_corridor(1)  # no second corridor: no path (not the first one again from the cache)
    length, path = trails.path(Ps[0], Pg[-1], 1.0)
    assert length == np.inf and len(path) == 0


def test_loop_encloses_tells_a_loop_round_an_obstacle_from_one_that_clips_a_corner():
    from wsplan.states.trail import loop_encloses

    obstacles = [shapely.box(4, 4, 6, 6), shapely.box(20, 20, 21, 21)]
    around = np.array([[3, 3], [7, 3], [7, 7], [3, 7]], dtype=float)
    beside = np.array([[0, 0], [3, 0], [3, 3], [0, 3]], dtype=float)
    corner = np.array([[5.5, 5.5], [8, 5.5], [8, 8], [5.5, 8]], dtype=float)  # a quarter of the box
    most = np.array([[3, 3], [5.5, 3], [5.5, 7], [3, 7]], dtype=float)  # three quarters
    assert loop_encloses(obstacles, around)
    assert loop_encloses(obstacles, around[::-1])  # orientation does not matter
    assert not loop_encloses(obstacles, beside)
    assert not loop_encloses(obstacles, corner)
    assert loop_encloses(obstacles, most)
    assert not loop_encloses(obstacles, around[:2])  # no loop
    assert not loop_encloses([], around)  # no obstacles


def test_loop_encloses_answers_as_the_area_of_the_repaired_loop_on_random_self_crossing_loops():
    # the hull pre-filter may only skip obstacles the definition rejects too
    from wsplan.states.trail import loop_encloses

    rng = np.random.default_rng(11)
    obstacles = [shapely.Polygon(c + rng.uniform(0.3, 1.2) * np.c_[np.cos(a), np.sin(a)])
                 for c in rng.uniform(0, 8, (12, 2)) for a in [np.sort(rng.uniform(0, 2 * np.pi, 6))]]
    enclosed = 0
    for _ in range(300):
        ring = rng.uniform(0, 8, (int(rng.integers(3, 12)), 2))
        lobes = shapely.make_valid(shapely.Polygon(ring))
        expected = any(shapely.area(shapely.intersection(lobes, p)) >= 0.5 * p.area for p in obstacles)
        assert loop_encloses(obstacles, ring) == expected
        enclosed += expected
    assert 20 < enclosed < 280


def test_motion_gaps_merge_runs_of_invalid_motions():
    from wsplan.core.motion_check import motion_gaps

    ok = np.array([True, False, False, True, False, True, True, False])
    assert motion_gaps(ok) == [(1, 3), (4, 5), (7, 8)]
    assert motion_gaps(np.ones(4, bool)) == []


def _rp_6r_context():
    """paper_rp_6r with the planner's path source and FindNextState context."""
    from scenarios.suites import suite_paths
    from wsplan.pipelines.attempts import AttemptContext
    from wsplan.pipelines.default import PlannerOptions
    from wsplan.pipelines.run import StageTimers
    from wsplan.workspace.path_source import PathSource

    s = sc.load(next(p for p in suite_paths("paper") if p.stem == "paper_rp_6r"))
    world = sc.World(s)
    chain = world.chain
    opts = PlannerOptions()
    source = PathSource(s)
    ctx = AttemptContext(world, KeypointSpace(world, 0.1 * world.r), source, opts, KeypointTree.chain(s.robot), None,
                         0.4, StageTimers())
    return s, chain, chain.keypoints(s.start)[0], chain.keypoints(s.goal)[0], opts, source, ctx


def test_findnextstate_corridors_whose_end_loops_sweep_an_obstacle_go_last():
    """paper_rp_6r: the tip's cheapest corridors arrive above the obstacle the goal chain hangs
    below; dragged along them the chain must swing through it at the end (measured: 6 nested
    subdivisions, then failure); the first corridor arriving from below goes first."""
    import itertools
    import math

    s, chain, Ps, Pg, opts, source, ctx = _rp_6r_context()
    e = chain.n  # the tip leads
    plain = list(itertools.islice(source.corridors(Ps[e], Pg[e]), opts.max_topological_paths))
    ranked = list(ctx.ranked_corridors(e, Ps, Pg))
    assert sorted(map(tuple, ranked)) == sorted(map(tuple, plain))  # the same corridors, reordered

    def blocked(corridor):
        return ctx._end_loops_blocked(e, source.path(Ps[e], Pg[e], corridor)[1], Ps, Pg)

    assert blocked(plain[0]) and not blocked(ranked[0])
    flags = [blocked(c) for c in ranked]
    assert flags == sorted(flags)  # unblocked first
    assert math.isfinite(source.path(Ps[e], Pg[e], ranked[0])[0])


def test_findnextstate_states_compete_as_pools_when_no_trail_pool_is_valid():
    """paper_rp_6r: every trail pool has invalid motions (a cusp where the chain meets its goal);
    FindNextState's drag, as a pool, is the cheapest estimate and is realized first."""
    from wsplan.pipelines.default import plan
    from wsplan.pipelines.trails import Trails, fns_pools

    s, chain, Ps, Pg, opts, source, ctx = _rp_6r_context()
    pools = fns_pools(ctx, Trails(s, ctx.world, source, opts.trail), Ps, Pg, s)
    assert sorted(c.how for c in pools) == ["fns:0", f"fns:{chain.n}"]
    for c in pools:
        assert np.allclose(c.pool[0], Ps) and np.allclose(c.pool[-1], Pg)
        assert np.array_equal(c.Q[0], s.start) and np.array_equal(c.Q[-1], s.goal)
        assert c.motion_ok.shape == (len(c.pool) - 1,) and c.bad == int((~c.motion_ok).sum())
    res = plan(s, 10.0, 0)
    assert res.solved and sc.validate_path(s, res.waypoints).valid


@pytest.mark.parametrize("fns_always", [True, False])
def test_findnextstate_states_compete_even_where_a_trail_pool_is_valid(fns_always, monkeypatch):
    """quick_rp_4r_b: the base's trail pool is valid throughout; FindNextState's pools still join the
    candidates (``trail.fns_always``, the default), or, switched off, only where no trail pool is."""
    import wsplan.pipelines.default as planner
    import wsplan.pipelines.trails as trails

    built = []

    def counted(*args):
        built.append(planner_pools(*args))
        return built[-1]

    planner_pools = trails.fns_pools
    monkeypatch.setattr(trails, "fns_pools", counted)
    s = sc.load(next(p for p in sc.suite_paths("quick") if "quick_rp_4r_b" in str(p)))
    res = planner.plan(s, 5.0, 0, trail={"fns_always": fns_always})
    assert res.solved and sc.validate_path(s, res.waypoints).valid
    assert len(built) == (1 if fns_always else 0)
    if fns_always:
        assert sorted(c.how for c in built[0]) == ["fns:0", "fns:4"]


def test_a_chain_that_must_turn_round_is_not_second_guessed_for_the_turn():
    """quick_rp_narrow_4r: the tip is in front at the start and behind at the goal, so either end's
    trail has a cusp and the chain turns round on its way; the half turn belongs to the estimate
    the second opinion compares with (it cost 0.25 s there and never beat the trail).  On
    quick_rp_4r_a the base leads smoothly out of the start and into the goal: no turn."""
    from wsplan.pipelines.default import PlannerOptions, plan
    from wsplan.pipelines.trails import Trails
    from wsplan.workspace.path_source import PathSource

    opts = PlannerOptions()
    for name, turns in (("quick_rp_narrow_4r", True), ("quick_rp_4r_a", False)):
        s = sc.load(QUICK / f"{name}.json")
        world = sc.World(s)
        trails = Trails(s, world, PathSource(s, opts.paths), opts.trail)
        Ps, Pg = world.chain.keypoints(s.start)[0], world.chain.keypoints(s.goal)[0]
        assert trails.must_turn(Ps, Pg) is turns, name
    narrow = sc.load(QUICK / "quick_rp_narrow_4r.json")
    res = plan(narrow, 10.0, 0)
    assert res.solved and sc.validate_path(narrow, res.waypoints).valid
