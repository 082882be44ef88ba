"""Subdivision (paper Section 5): a stretch that cuts a corner gets an intermediate state."""

import time

import numpy as np

import scenarios as sc
from wsplan.core.keypoints import KeypointTree
from wsplan.realize.coordination import CoordinationOptions, coordinate_stretches
from wsplan.realize.subdivision import Realizer, SubdivisionOptions
from wsplan.states.find_next_state import FNSOptions, KeypointSpace


def corner_scenario():
    return sc.from_json({
        "format": "wsplan-scenario/1", "name": "corner", "bounds": [0, 0, 8, 8],
        "obstacles": [{"polygon": [[4, 4], [6, 4], [6, 6], [4, 6]]}],
        "robot": {"kind": "planar_chain", "links": [1.0, 1.0], "width": 0.2, "base": "mobile"},
        "start": {"base": [2.0, 3.75], "angles": [0.0, 0.0]},
        "goal": {"base": [3.75, 4.4], "angles": [np.pi / 2, 0.0]}})


def realizer_for(s, root: int) -> Realizer:
    """A Realizer for scenario ``s`` at default options, its tree rooted at key point ``root``."""
    world = sc.World(s)
    return Realizer(world, KeypointTree.chain(s.robot).with_root(root), KeypointSpace(world, 0.01),
                    sc.disc_roadmap(s, conservative=True).shortest_path, CoordinationOptions(), FNSOptions(),
                    SubdivisionOptions(), None, {}, time.perf_counter() + 10)


def test_subdivision_fixes_a_stretch_that_cuts_a_corner():
    s = corner_scenario()
    world = sc.World(s)
    chain = world.chain
    A, B = chain.keypoints(s.start), chain.keypoints(s.goal)
    tree = KeypointTree.chain(s.robot).with_root(2)
    # precondition: the single coordinated stretch sweeps link 2 across the obstacle's corner
    S = coordinate_stretches(A, B, tree, world.delta, CoordinationOptions())
    Q = chain.from_keypoints(S.P)
    Q[0], Q[-1] = s.start, s.goal
    assert not sc.validate_path(s, Q).valid
    space = KeypointSpace(world, 0.01)
    rm = sc.disc_roadmap(s, conservative=True)
    # the key-point push-out inside the optimizer is what keeps the swinging chain off the wall here
    realizer = Realizer(world, tree, space, rm.shortest_path, CoordinationOptions(push_keypoints=True), FNSOptions(),
                        SubdivisionOptions(),
                        None, {}, time.perf_counter() + 10)
    res = realizer.run(np.concatenate([A, B]), s.start, s.goal)
    assert res.ok, res.reason
    assert res.subdivisions >= 1 and len(res.states) >= 3
    assert np.array_equal(res.waypoints[0], s.start) and np.array_equal(res.waypoints[-1], s.goal)
    assert sc.validate_path(s, res.waypoints).valid


class _Judged:
    """A stand-in for the Realizer's batched check: validity given per candidate, checks counted."""

    def __init__(self, valid):
        self.valid, self.checked, self.batches = valid, [], 0

    def _check(self, todo):
        self.batches += 1
        for s in todo:
            self.checked.append(s.k)
            s.bad = None if self.valid[s.k] else 0


def _greedy_all_checked(gain, spans, valid, n):
    taken, out = np.zeros(n, dtype=bool), []
    for k in np.argsort(-gain, kind="stable"):
        i, j = spans[k]
        if gain[k] > 1e-9 and valid[k] and not taken[i:j].any():
            taken[i:j] = True
            out.append(int(k))
    return out


def test_lazy_choice_of_shortening_spans_is_the_greedy_choice_over_checked_ones():
    """Realizer._choose_valid checks lazily (at most two batches) and must choose exactly what
    checking every candidate first would choose; a valid span over the whole path settles it in
    one check."""
    from types import SimpleNamespace

    rng = np.random.default_rng(3)
    saved = 0
    for trial in range(300):
        n = int(rng.integers(2, 12))
        m = int(rng.integers(1, 15))
        i = rng.integers(0, n - 1, m)
        j = np.minimum(n, i + rng.integers(1, n, m))
        spans = np.c_[i, j]
        gain = rng.normal(0.5, 1.0, m)
        valid = rng.random(m) < 0.6
        fake = _Judged(valid)
        cand = [SimpleNamespace(k=k, bad=None) for k in range(m)]
        chosen = Realizer._choose_valid(fake, cand, gain, spans, n)
        assert chosen == _greedy_all_checked(gain, spans, valid, n)
        assert fake.batches <= 2 and len(set(fake.checked)) == len(fake.checked)
        saved += int((gain > 1e-9).sum()) - len(fake.checked)
    assert saved > 0  # it does skip checks
    whole = _Judged(np.ones(3, dtype=bool))
    cand = [SimpleNamespace(k=k, bad=None) for k in range(3)]
    assert Realizer._choose_valid(whole, cand, np.array([3.0, 1.0, 1.0]), np.array([[0, 4], [0, 2], [2, 4]]), 4) == [0]
    assert whole.checked == [0]


def test_the_intermediate_state_is_the_best_valid_candidate_not_an_invalid_one(monkeypatch):
    """The look-ahead ranks the valid candidates only; the state it picks must be one of them even
    when an invalid candidate comes first (an invalid intermediate state makes every stretch out
    of it fail: "no collision-free intermediate state (self)")."""
    from wsplan.realize.subdivision import _Stretch

    s = corner_scenario()
    realizer = realizer_for(s, 2)
    world, chain = realizer.world, realizer.chain
    q_in_obstacle = np.r_[4.2, 5.0, 0.0, 0.0]
    q_free = np.r_[2.0, 2.0, 0.3, 0.2]
    assert not world.is_valid(q_in_obstacle) and world.is_valid(q_free)
    candidates = [chain.keypoints(q_in_obstacle)[0], chain.keypoints(q_free)[0]]
    monkeypatch.setattr(realizer, "_via_candidates", lambda *args: candidates)
    stretch = _Stretch(chain.keypoints(s.start)[0], chain.keypoints(s.goal)[0], s.start, s.goal, bad_q=q_in_obstacle)
    M, kind = realizer._intermediate(stretch)
    assert kind == "obstacle"
    assert np.allclose(M, candidates[1])
    assert world.is_valid(chain.from_keypoints(M)[0])


def test_the_subdivision_looks_at_the_deadline_before_each_intermediate_state():
    # three stretches that cut the corner fail in the same round; when the deadline passes while
    # the first one's intermediate state is found (tens of ms for a long chain), the others wait
    s = corner_scenario()
    realizer = realizer_for(s, 2)
    A, B = realizer.chain.keypoints(s.start), realizer.chain.keypoints(s.goal)
    found, calls = realizer._intermediate, []

    def late(stretch):
        calls.append(stretch)
        out = found(stretch)
        realizer.deadline = time.perf_counter() - 1.0  # the budget ran out meanwhile
        return out

    realizer._intermediate = late
    res = realizer.run(np.concatenate([A, B, A, B]), s.start, s.goal)
    assert not res.ok and "time budget exhausted" in res.reason
    assert len(calls) == 1
