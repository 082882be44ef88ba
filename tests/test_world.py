"""The collision world against an independent exact reference (tests/reference_geometry.py).

Over 12,500 random states in five worlds (a door, random overlapping non-convex polygons, a
fixed-base arm, joint limits, a rigid rod) plus states bisected to within 1e-3 .. 1e-8 of
contact, every backend and code path (the compiled kernel's single state, batch and motion;
shapely's single-state fast path and batch; fcl) must agree with the reference except within
1e-6 of contact.  (fcl's GJK is approximate, yet its disagreements
measured here all lie within 4e-7 of contact; a World whose radius is off by 1e-5 fails.)
"""

from __future__ import annotations

import math
import zlib
from functools import lru_cache

import numpy as np
import pytest
import shapely
from reference_geometry import (
    door,
    random_polygons,
    ref_disc_penetration,
    ref_margin,
    robot_json,
    scenario_json,
    star_polygons,
)

from scenarios import World, from_json, link_distances, segment_distances

EXACT_TOL = 1e-6
FCL_TOL = 1e-6  # measured worst: 3.3e-7


def _fixed_arm():
    sc = from_json(scenario_json(star_polygons(8, 7, rmin=0.3, rmax=0.8), robot_json([0.8] * 5, base="fixed"),
                                 [6.0, 4.0, 0, 0, 0, 0, 0], [6.0, 4.0, 0, 0, 0, 0, 0]), check_states=False)
    return sc


SCENARIOS = {
    "door_4r": lambda: door(4),
    "random_nonconvex_6r": lambda: random_polygons(6, 10, seed=1),
    "fixed_base_5r": _fixed_arm,
    "limits_4r": lambda: random_polygons(4, 6, seed=2, joint_limits=[[-1.0, 1.5], [-0.5, 0.5], [-2.0, 0.3]]),
    "rod_1": lambda: random_polygons(1, 12, seed=3),
}
UNIFORM, NEAR = 2200, 300  # per scenario: 5 x 2500 = 12,500 states


def _uniform_states(sc, N, rng):
    n = sc.robot.n_links
    xmin, ymin, xmax, ymax = sc.bounds
    Q = np.c_[rng.uniform(xmin - 0.2, xmax + 0.2, N), rng.uniform(ymin - 0.2, ymax + 0.2, N),
              rng.uniform(-7, 7, N), rng.uniform(-3.3, 3.3, (N, n - 1))]
    if sc.robot.base == "fixed":
        Q[:, :2] = sc.start[:2]
    return Q


def _near_contact_states(sc, Q, ok, count, rng):
    """Bisect between valid and invalid states (a state generator only: classification is the
    reference's job) and stop after 10..26 halvings, i.e. at 1e-3 .. 1e-8 from contact."""
    world = World(sc)
    good, bad = Q[ok], Q[~ok]
    a = good[rng.integers(0, len(good), count)]
    b = bad[rng.integers(0, len(bad), count)]
    out = []
    for qa, qb, iters in zip(a, b, rng.integers(10, 27, count)):
        short = qa + (qb - qa) * 0.05  # a short segment lands near a nearby surface, when invalid
        if not world.is_valid(short):
            qb = short
        for _ in range(iters):
            mid = 0.5 * (qa + qb)
            if world.is_valid(mid):
                qa = mid
            else:
                qb = mid
        out.append(qa if rng.random() < 0.5 else qb)
    return np.array(out)


@lru_cache(maxsize=None)
def _case(name):
    rng = np.random.default_rng(zlib.crc32(name.encode()))  # the same states in every process
    sc = SCENARIOS[name]()
    Q = _uniform_states(sc, UNIFORM, rng)
    ok = World(sc).is_valid_batch(Q)
    Q = np.vstack([Q, _near_contact_states(sc, Q, ok, NEAR, rng)])
    margin = np.array([ref_margin(sc, q) for q in Q])
    return sc, Q, margin


def _assert_agrees(valid, margin, tol, what):
    truth = margin > 0
    bad = np.flatnonzero(valid != truth)
    worst = float(np.max(np.abs(margin[bad]))) if len(bad) else 0.0
    assert worst < tol, f"{what}: {len(bad)} disagreements, one {worst:.3g} from contact"


def test_enough_states_and_both_classes():
    total = 0
    for name in SCENARIOS:
        _, Q, margin = _case(name)
        total += len(Q)
        assert (margin > 0).sum() > 100 and (margin <= 0).sum() > 100, name
        assert (np.abs(margin) < 1e-3).sum() > 100, f"{name}: too few near-contact states"
    assert total >= 10_000


@pytest.mark.parametrize("backend", ["kernel", "shapely"])
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_single_state_path_matches_reference(name, backend):
    sc, Q, margin = _case(name)
    world = World(sc, backend=backend)
    valid = np.array([world.is_valid(q) for q in Q])
    _assert_agrees(valid, margin, EXACT_TOL, "is_valid")
    # the other input types OMPL-side code may pass: lists and (1, dof) arrays
    assert [world.is_valid(list(q)) for q in Q[:50]] == valid[:50].tolist()
    assert [world.is_valid(q[None]) for q in Q[:50]] == valid[:50].tolist()


@pytest.mark.parametrize("backend", ["kernel", "shapely"])
@pytest.mark.parametrize("name", list(SCENARIOS))
def test_batch_matches_reference(name, backend):
    sc, Q, margin = _case(name)
    _assert_agrees(World(sc, backend=backend).is_valid_batch(Q), margin, EXACT_TOL, "is_valid_batch")


def test_kernel_is_the_default_backend():
    assert World(door(4)).backend == "kernel"


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_kernel_and_shapely_agree_state_by_state(name):
    """Beyond the reference tolerance: the two exact backends give the same answer on every
    state that is not within 1e-9 of contact."""
    sc, Q, margin = _case(name)
    k, s = World(sc).is_valid_batch(Q), World(sc, backend="shapely").is_valid_batch(Q)
    differ = np.flatnonzero(k != s)
    assert np.all(np.abs(margin[differ]) < 1e-9), f"{len(differ)} states differ"


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_fcl_backend_matches_reference(name):
    sc, Q, margin = _case(name)
    world = World(sc, backend="fcl")
    _assert_agrees(world.is_valid_batch(Q), margin, FCL_TOL, "fcl is_valid_batch")
    single = np.array([world.is_valid(q) for q in Q[:300]])
    _assert_agrees(single, margin[:300], FCL_TOL, "fcl is_valid")


@pytest.mark.parametrize("name", ["door_4r", "random_nonconvex_6r", "limits_4r"])
def test_invalid_reason_agrees_with_validity(name):
    sc, Q, margin = _case(name)
    world = World(sc)
    for q, m in zip(Q[:400], margin[:400]):
        if abs(m) > EXACT_TOL:
            assert (world.invalid_reason(q) is None) == (m > 0)


@pytest.mark.parametrize("name", ["door_4r", "random_nonconvex_6r", "limits_4r"])
def test_check_motion_matches_reference_on_its_states(name):
    """check_motion == all reference-valid over the very states PlanarChain.interpolate gives."""
    sc, Q, margin = _case(name)
    rng = np.random.default_rng(5)
    world, sworld, fworld = World(sc, motions="sampled"), World(sc, backend="shapely"), World(sc, backend="fcl")
    valid = Q[margin > 1e-3]
    n_checked = 0
    for _ in range(60):
        qa = valid[rng.integers(len(valid))]
        qb = qa + rng.normal(0, 1, qa.shape) * np.r_[0.3, 0.3, np.full(sc.robot.n_links, 0.3)]
        if sc.robot.base == "fixed":
            qb[:2] = qa[:2]
        states = world.chain.interpolate(qa, qb)
        m = np.array([ref_margin(sc, q) for q in states])
        if np.min(np.abs(m)) < EXACT_TOL:
            continue
        n_checked += 1
        assert world.check_motion(qa, qb) == bool(np.all(m > 0))
        assert sworld.check_motion(qa, qb) == bool(np.all(m > 0))
        if np.min(np.abs(m)) > FCL_TOL:
            assert fworld.check_motion(qa, qb) == bool(np.all(m > 0))
    assert n_checked > 40


# ----------------------------------------------------------------------------- hand-made cases

SQUARE = [[4, 2], [8, 2], [8, 6], [4, 6]]
L_SHAPE = [[9, 1], [11, 1], [11, 2], [10, 2], [10, 4], [9, 4]]  # non-convex


@pytest.fixture(scope="module")
def hand_world():
    sc = from_json(scenario_json([SQUARE, L_SHAPE], robot_json([0.9, 0.9], width=0.2), [1, 1, 0, 0], [1, 1, 0, 0]))
    return World(sc)


@pytest.mark.parametrize("p, depth, direction", [
    ([3.95, 4.0], 0.05, [-1, 0]),  # centre outside, disc overlaps by r - dist = 0.05
    ([4.05, 4.0], 0.15, [-1, 0]),  # centre inside: r + dist to the boundary
    ([6.0, 2.07], 0.17, [0, -1]),
    ([5.5, 4.0], 1.6, [-1, 0]),  # deep inside (deeper than fcl's prism half-height used to be)
    ([8.0 + 0.072, 6.0 + 0.096], 0.0, [0, 0]),  # off a corner at distance 0.12: free
    ([8.0 + 0.03, 6.0 + 0.04], 0.05, [0.6, 0.8]),  # off a corner: direction from the corner
    ([9.5, 1.95], 0.6, [-1, 0]),  # inside the non-convex L: the true nearest boundary, not a triangle's
    ([9.55, 2.0], 0.55, [1, 0]),
    ([0.05, 3.0], 0.05, [1, 0]),  # walls
    ([3.0, 7.96], 0.06, [0, -1]),
    ([11.97, 0.5], 0.07, [-1, 0]),
    ([1.0, 1.0], 0.0, [0, 0]),  # free
])
def test_keypoint_penetration_hand_cases(hand_world, p, depth, direction):
    d, v = hand_world.keypoint_penetration(np.array([p]))
    assert d[0] == pytest.approx(depth, abs=1e-12)
    if depth > 0 or np.any(direction):
        assert v[0] == pytest.approx(direction, abs=1e-12)


def test_keypoint_penetration_matches_exact_reference(hand_world):
    rng = np.random.default_rng(3)
    r = hand_world.r
    checked = 0
    for poly in (SQUARE, L_SHAPE):
        P = shapely.Polygon(poly)
        pts = rng.uniform(np.min(poly, 0) - 0.15, np.max(poly, 0) + 0.15, (400, 2))
        depth, direction = hand_world.keypoint_penetration(pts)
        for p, d, v in zip(pts, depth, direction):
            if P.distance(shapely.Point(p)) > r or P.exterior.distance(shapely.Point(p)) < 1e-9:
                continue
            if min(p[0], p[1], 12 - p[0], 8 - p[1]) < r + 0.3:
                continue  # near a wall, the wall may be deeper
            ref_d, ref_v = ref_disc_penetration(poly, p, r)
            assert d == pytest.approx(ref_d, abs=1e-9)
            assert v == pytest.approx(ref_v, abs=1e-6)
            checked += 1
    assert checked > 300
    # batched call gives the same as one by one
    d1 = np.array([hand_world.keypoint_penetration(p[None])[0][0] for p in pts[:20]])
    assert np.allclose(d1, hand_world.keypoint_penetration(pts[:20])[0])


def test_keypoint_penetration_kernel_agrees_with_the_shapely_backend():
    # the kernel's disc contact (the default) and the shapely backend's, on random points and points
    # near the obstacles' vertices of overlapping, concave and convex obstacles
    rng = np.random.default_rng(5)
    worlds = [from_json(scenario_json([SQUARE, L_SHAPE], robot_json([0.9, 0.9], width=0.2), [1, 1, 0, 0],
                                      [1, 1, 0, 0])),
              from_json(scenario_json([SQUARE, [[4.5, 3.5], [6.5, 3.5], [5.5, 6.0]], L_SHAPE],
                                      robot_json([0.9, 0.9], width=0.3), [1, 1, 0, 0], [1, 1, 0, 0]))]
    for s in worlds:
        kern, ref = World(s), World(s, backend="shapely")
        V = np.vstack([np.asarray(o, dtype=float) for o in s.obstacles])
        pts = np.vstack([rng.uniform([0, 0], [12, 8], (1500, 2)),
                         V[rng.integers(0, len(V), 1500)] + rng.normal(0, kern.r, (1500, 2))])
        dk, vk = kern.keypoint_penetration(pts)
        dr, vr = ref.keypoint_penetration(pts)
        assert np.allclose(dk, dr, atol=1e-12) and np.allclose(vk, vr, atol=1e-9)
        assert (dk > 0).sum() > 500


def _contacts(world, q):
    return {(c.part, c.obstacle): c for c in world.penetration(np.array(q, dtype=float))}


def test_capsule_penetration_hand_cases(hand_world):
    # link 0 lies flat 0.03 above the square's top edge: axis outside, depth r - 0.03, push up
    c = _contacts(hand_world, [4.5, 6.03, 0.0, math.pi])
    assert set(c) == {(0, 0), (1, 0)}
    assert c[(0, 0)].depth == pytest.approx(0.07, abs=1e-12)
    assert c[(0, 0)].direction == pytest.approx([0, 1], abs=1e-12)
    # a horizontal link crossing the square's left edge by 0.3: the cheapest way out is left by 0.3 + r
    c = _contacts(hand_world, [3.4, 4.0, 0.0, math.pi])
    assert c[(0, 0)].depth == pytest.approx(0.4, abs=1e-12)
    assert c[(0, 0)].direction == pytest.approx([-1, 0], abs=1e-12)
    # a vertical link sticking 0.1 up into the square through its bottom edge: down by 0.1 + r
    c = _contacts(hand_world, [6.0, 0.3, math.pi / 2, 0.0])
    assert set(c) == {(1, 0)}
    assert c[(1, 0)].depth == pytest.approx(0.2, abs=1e-9)
    assert c[(1, 0)].direction == pytest.approx([0, -1], abs=1e-9)
    # link in the L's inner corner region: axis inside the thin vertical arm (x 9..10), out left or right by 0.5 + r
    c = _contacts(hand_world, [9.5, 2.5, math.pi / 2, 0.0])
    assert c[(0, 1)].depth == pytest.approx(0.6, abs=1e-9)
    assert abs(c[(0, 1)].direction[1]) == pytest.approx(0.0, abs=1e-9)
    # walls: both end discs count, the deeper wins
    c = _contacts(hand_world, [0.05, 3.0, 0.0, 0.0])
    assert c[(0, -1)].depth == pytest.approx(0.05, abs=1e-12)
    assert c[(0, -1)].direction == pytest.approx([1, 0])
    assert _contacts(hand_world, [1.0, 1.0, 0.0, 0.0]) == {}


def test_clearance_sign_and_value(hand_world):
    w = hand_world
    # free: nearest is the square's left edge at x = 4 from key point (3.3, 4): 0.7 - r
    assert w.clearance(np.array([1.5, 4.0, 0.0, 0.0])) == pytest.approx(4.0 - 3.3 - 0.1, abs=1e-12)
    # nearest is a wall: key point at y = 0.5 -> 0.4
    assert w.clearance(np.array([1.0, 0.5, 0.0, 0.0])) == pytest.approx(0.4, abs=1e-12)
    # penetrating: minus the deepest penetration
    assert w.clearance(np.array([3.4, 4.0, 0.0, math.pi])) == pytest.approx(-0.4, abs=1e-9)
    assert w.clearance(np.array([4.5, 6.03, 0.0, math.pi])) == pytest.approx(-0.07, abs=1e-12)


@pytest.mark.parametrize("name", ["door_4r", "random_nonconvex_6r", "rod_1"])
def test_clearance_equals_reference_margin_on_free_states(name):
    sc, Q, margin = _case(name)
    free = Q[margin > 1e-3][:300]
    clear = World(sc).clearance_batch(free)
    ref = np.array([ref_margin(sc, q) for q in free])
    assert clear == pytest.approx(ref, abs=1e-9)


def test_self_collision_hand_cases():
    sc = from_json(scenario_json([], robot_json([1.0, 0.3, 1.0], width=0.2), [5, 4, 0, 0, 0], [5, 4, 0, 0, 0]))
    w = World(sc)
    # folded back on itself: links 1 and 3 parallel at distance 0.3 (> 2r = 0.2): valid
    assert w.is_valid(np.array([5, 4, 0.0, math.pi / 2, math.pi / 2]))
    assert w.is_valid_batch(np.array([[5, 4, 0.0, math.pi / 2, math.pi / 2]]))[0]
    # (even straight, links 1 and 3 are only 0.15 apart here, so the file's start is invalid too)
    sc2 = from_json(scenario_json([], robot_json([1.0, 0.15, 1.0], width=0.2), [5, 4, 0, 0, 0], [5, 4, 0, 0, 0]),
                    check_states=False)
    w2 = World(sc2)
    q = np.array([5, 4, 0.0, math.pi / 2, math.pi / 2])  # now 0.15 apart: collides
    assert not w2.is_valid(q) and not w2.is_valid_batch(q)[0]
    assert "self-collision between links 1 and 3" in w2.invalid_reason(q)
    # adjacent links may fold completely onto each other (only non-adjacent pairs count)
    sc3 = from_json(scenario_json([], robot_json([1.0, 1.0], width=0.2), [5, 4, 0, 0], [5, 4, 0, 0]))
    assert World(sc3).is_valid(np.array([5, 4, 0.0, math.pi]))
    # self_collision false switches the test off
    sc4 = from_json(scenario_json([], robot_json([1.0, 0.15, 1.0], width=0.2, self_collision=False),
                                  [5, 4, 0, 0, 0], [5, 4, 0, 0, 0]))  # valid: no self-collision test
    assert World(sc4).is_valid(q)


def test_segment_distances_against_shapely():
    rng = np.random.default_rng(11)
    a0, a1, b0, b1 = (rng.uniform(0, 3, (3000, 2)) for _ in range(4))
    # parallel, collinear and degenerate cases
    b0[:500], b1[:500] = a0[:500] + [0.0, 0.3], a1[:500] + [0.0, 0.3]
    b0[500:800] = a0[500:800] + 1.5 * (a1[500:800] - a0[500:800])
    b1[500:800] = a0[500:800] + 2.5 * (a1[500:800] - a0[500:800])
    b1[800:900] = b0[800:900]
    d = segment_distances(a0, a1, b0, b1)
    ref = [shapely.LineString([p, q]).distance(shapely.LineString([s, t]) if np.any(s != t) else shapely.Point(s))
           for p, q, s, t in zip(a0, a1, b0, b1)]
    assert d == pytest.approx(ref, abs=1e-12)


def test_link_distances_agree_with_segment_distances():
    rng = np.random.default_rng(12)
    P = rng.uniform(0, 3, (400, 7, 2))  # six links, random (crossing) chains
    P[:50, 3] = P[:50, 2]  # a zero-length link
    P[50:100, 4] = P[50:100, 1] + 0.5 * (P[50:100, 2] - P[50:100, 1])  # a key point on another link
    ii, jj = np.triu_indices(6, k=2)
    ref = segment_distances(P[:, ii], P[:, ii + 1], P[:, jj], P[:, jj + 1])
    assert link_distances(P, ii, jj) == pytest.approx(ref, abs=1e-12)
    assert link_distances(P[:, ::-1], ii, jj).shape == (400, len(ii))  # any layout in, C order inside


def test_checks_counter_counts_every_state():
    sc = door(4)
    for backend in World.BACKENDS:
        w = World(sc, backend=backend, motions="sampled")
        assert w.checks == 0
        w.is_valid(sc.start)
        assert w.checks == 1
        w.is_valid_batch(np.vstack([sc.start] * 7))
        assert w.checks == 8
        qb = sc.start + np.r_[0.5, 0.0, 0.0, 0.2, 0.0, 0.0]
        n = len(w.chain.interpolate(sc.start, qb))
        assert w.check_motion(sc.start, qb)
        assert w.checks == 8 + n
        w.invalid_reason(sc.start)
        w.clearance_batch(np.vstack([sc.start] * 3))
        w.penetration(sc.start)
        assert w.checks == 8 + n + 1 + 3 + 1
    # an invalid motion stops early on the fast paths but counts each state it checked
    for backend, motions in (("kernel", "certified"), ("kernel", "sampled"), ("shapely", "sampled")):
        w = World(sc, backend=backend, motions=motions)
        into_wall = np.array([4.5, 2.0, 0.0, 0.0, 0.0, 0.0])
        ok = w.check_motion(sc.start, into_wall)
        assert not ok and 1 <= w.checks <= len(w.chain.interpolate(sc.start, into_wall))
        w.checks = 0
        assert w.checks == 0


@pytest.mark.parametrize("name", ["random_nonconvex_6r", "door_4r"])
def test_capsule_penetration_is_the_minimal_translation(name):
    """No translation 0.1 % shorter than ``depth``, in any of 360 directions, clears the link (a
    lower bound on the way out, for any obstacle); for a convex obstacle, moving by depth along
    ``direction`` leaves the link exactly touching, so it is the minimal translation."""
    sc, Q, margin = _case(name)
    world = World(sc)
    r = world.r
    polys = [shapely.Polygon(p) for p in sc.obstacles]
    convex = [abs(p.convex_hull.area - p.area) < 1e-12 for p in polys]
    dirs = np.c_[np.cos(np.linspace(0, 2 * np.pi, 360, endpoint=False)),
                 np.sin(np.linspace(0, 2 * np.pi, 360, endpoint=False))]
    crossing = tested = exact = 0
    for q in Q[margin < -1e-3][:300]:
        P = world.chain.keypoints(q)[0]
        for c in world.penetration(q):
            if c.obstacle < 0 or c.depth < 1e-3:
                continue
            a, b = P[c.part], P[c.part + 1]
            poly = polys[c.obstacle]
            crossing += shapely.LineString([a, b]).intersects(poly)
            assert np.linalg.norm(c.direction) == pytest.approx(1.0)
            shorter = shapely.linestrings(np.stack([a + 0.999 * c.depth * dirs, b + 0.999 * c.depth * dirs], axis=1))
            assert np.all(shapely.distance(shorter, poly) < r)
            moved = shapely.LineString([a + c.depth * c.direction, b + c.depth * c.direction]).distance(poly)
            if convex[c.obstacle]:
                assert moved == pytest.approx(r, abs=1e-9)
                exact += 1
            else:  # pushed clear of the nearest feature; another part of a pocket may still be near
                assert moved <= r + 1e-9
            tested += 1
    assert tested >= 30 and crossing >= 10 and exact >= 10


def test_non_finite_states_are_invalid_not_errors():
    sc = door(4)
    for backend in World.BACKENDS:
        w = World(sc, backend=backend)
        for bad in (math.nan, math.inf, -math.inf):
            for k in range(6):
                q = sc.start.copy()
                q[k] = bad
                assert not w.is_valid(q) and not w.is_valid_batch(q)[0]
                assert not w.check_motion(sc.start, q) and not w.check_motion(q, sc.start)


def _bundled():
    from scenarios.suites import suite_names, suite_paths

    paths = [p for name in suite_names() for p in suite_paths(name)]
    assert len(paths) >= 15, "the bundled suites are missing"  # smoke + quick + paper: collected, not skipped
    return paths


@pytest.mark.parametrize("path", _bundled(), ids=lambda p: p.stem)
def test_bundled_scenarios_agree_with_reference(path):
    """Every bundled scenario: start and goal valid by the reference too, and the world agrees
    with the reference on 200 random states of it."""
    from scenarios import load

    sc = load(path)
    assert ref_margin(sc, sc.start) > 0 and ref_margin(sc, sc.goal) > 0
    rng = np.random.default_rng(0)
    Q = _uniform_states(sc, 200, rng)
    margin = np.array([ref_margin(sc, q) for q in Q])
    world = World(sc)
    _assert_agrees(np.array([world.is_valid(q) for q in Q]), margin, EXACT_TOL, "is_valid")
    _assert_agrees(world.is_valid_batch(Q), margin, EXACT_TOL, "is_valid_batch")


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_nearest_obstacle_points_agree_with_shapely(name):
    """Distances and nearest points to the obstacles' boundaries and the bounds, for segments and
    points outside the obstacles, against GEOS; within the cutoff only."""
    sc = SCENARIOS[name]()
    w = World(sc)
    xmin, ymin, xmax, ymax = sc.bounds
    boundary = shapely.union_all([shapely.box(xmin, ymin, xmax, ymax).exterior]
                                 + [shapely.Polygon(p).exterior for p in sc.obstacles])
    solid = shapely.union_all([shapely.Polygon(p) for p in sc.obstacles])
    rng = np.random.default_rng(3)
    A = rng.uniform((xmin, ymin), (xmax, ymax), (600, 2))
    B = A + rng.normal(0, 0.3, (600, 2))
    B[:100] = A[:100]  # points
    B = np.clip(B, (xmin, ymin), (xmax, ymax))
    segs = shapely.linestrings(np.stack([A, B], axis=1))
    keep = ~shapely.within(shapely.points(A), solid) & ~shapely.within(shapely.points(B), solid)
    ref = shapely.distance(segs, boundary)
    cutoff = float(np.median(ref))
    d, on_seg, on_obst = w.nearest_obstacle_points(A, B, cutoff)
    near = keep & (ref <= cutoff - 1e-9)
    assert near.sum() > 100
    assert d[near] == pytest.approx(ref[near], abs=1e-9)
    assert np.all(np.isinf(d[keep & (ref > cutoff + 1e-9)]))
    assert np.hypot(*(on_seg[near] - on_obst[near]).T) == pytest.approx(d[near], abs=1e-9)
    assert shapely.distance(shapely.points(on_obst[near]), boundary).max() < 1e-9
    assert shapely.distance(shapely.points(on_seg[near]), segs[near]).max() < 1e-9
    d_all, _, _ = w.nearest_obstacle_points(A, B)  # no cutoff: every segment has a nearest point
    assert d_all[keep] == pytest.approx(ref[keep], abs=1e-9)
    assert w.checks == 0


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_segments_clear_is_the_capsule_test_of_shapely(name):
    """A capsule of radius c around a segment is free exactly when GEOS finds it farther than c
    from the obstacles (as solids: a segment inside one is not clear) and from the walls."""
    sc = SCENARIOS[name]()
    w = World(sc)
    xmin, ymin, xmax, ymax = sc.bounds
    solid = shapely.union_all([shapely.Polygon(p) for p in sc.obstacles])
    walls = shapely.box(xmin, ymin, xmax, ymax).exterior
    rng = np.random.default_rng(5)
    A = rng.uniform((xmin, ymin), (xmax, ymax), (2000, 2))
    B = A + rng.normal(0, 0.4, (2000, 2))
    B[:400] = A[:400]  # discs
    c = 0.15
    segs = shapely.linestrings(np.stack([A, B], axis=1))
    ref = (shapely.distance(segs, solid) > c) & (shapely.distance(segs, walls) > c) & shapely.within(segs, shapely.box(
        xmin, ymin, xmax, ymax))
    got = w.segments_clear(A, B, c)
    margin = np.minimum(np.abs(shapely.distance(segs, solid) - c), np.abs(shapely.distance(segs, walls) - c))
    assert ref.any() and (~ref).any()
    assert np.all((got == ref) | (margin < 1e-9))
    assert [w.segment_clear(*a, *b, c) for a, b in zip(A[:300].tolist(), B[:300].tolist())] == got[:300].tolist()
    assert not w.segments_clear(np.array([[np.nan, 1.0]]), None, c)[0]


def test_is_valid_takes_read_only_and_list_states_and_the_geometry_queries_check_shapes():
    sc = door(4)
    w = World(sc)
    q = np.array(sc.start, dtype=float)
    q.setflags(write=False)
    assert w.is_valid(q) and w.is_valid(list(sc.start)) and w.is_valid(np.broadcast_to(q, q.shape))
    with pytest.raises(ValueError):
        w.segments_clear(np.zeros((3, 2)), np.zeros((1, 2)), 0.1)
    with pytest.raises(ValueError):
        w.nearest_obstacle_points(np.zeros((2, 1)))
    with pytest.raises(ValueError):
        w.nearest_obstacle_points(np.zeros((1, 2)), cutoff=-1.0)
