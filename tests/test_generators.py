"""Scenario generators and bundled suites: determinism, valid end states, narrow gaps, suites load."""

from __future__ import annotations

import doctest
import importlib
import json

import numpy as np
import pytest

import scenarios
from scenarios import World, disc_roadmap, dumps
from scenarios.generators import GENERATORS, NARROW_MAX_WIDTHS, GeneratorError, follow_the_leader, generate, regenerate
from scenarios.suites import load_suite, suite_names, suite_paths

NARROW = ("door", "corridor", "zigzag", "bugtrap", "rooms")
CASES = [(kind, links, base) for kind in GENERATORS for links in (1, 4, 6) for base in ("mobile", "fixed")
         if not (kind in NARROW and base == "fixed" and links < 3)]


@pytest.mark.parametrize("kind", sorted(GENERATORS))
def test_same_seed_same_bytes_different_seed_differs(kind):
    a, b, c = (dumps(generate(kind, seed)) for seed in (5, 5, 6))
    assert a == b
    assert a != c


@pytest.mark.parametrize("kind", sorted(GENERATORS))
def test_provenance_regenerates_byte_for_byte(kind):
    s = generate(kind, 9, links=4, name="x")
    assert s.provenance["generator"] == kind and s.provenance["seed"] == 9
    again = regenerate(scenarios.loads(dumps(s)))
    assert dumps(again) == dumps(s)


@pytest.mark.parametrize("kind,links,base", CASES)
def test_start_and_goal_valid_over_seeds(kind, links, base):
    for seed in range(3):
        s = generate(kind, seed, links=links, base=base)
        w = World(s)
        assert w.is_valid(s.start) and w.is_valid(s.goal), (kind, links, base, seed)
        assert s.robot.links == (0.9,) * links
        if base == "fixed":
            assert np.array_equal(s.start[:2], s.goal[:2])
            assert "fixed_base" in s.tags
        # what a generator returns survives the file round trip unchanged
        assert dumps(scenarios.loads(dumps(s))) == dumps(s)


@pytest.mark.parametrize("kind", NARROW)
def test_fixed_base_needs_three_links(kind):
    with pytest.raises(GeneratorError, match="at least 3 links"):
        generate(kind, 0, links=2, base="fixed")


def _disc_connects(s, radius, conservative):
    """Whether a disc of ``radius`` can travel from every start key point to its goal key point."""
    chain = World(s).chain
    rm = disc_roadmap(s, r=radius, conservative=conservative)
    ps, pg = chain.keypoints(s.start)[0], chain.keypoints(s.goal)[0]
    return all(np.isfinite(rm.shortest_path(a, b)[0]) for a, b in zip(ps, pg))


@pytest.mark.parametrize("kind", NARROW)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_narrow_gap_is_narrow_and_passable(kind, seed):
    s = generate(kind, seed, links=4)
    w = s.robot.width
    assert "narrow_passage" in s.tags
    # passable: a disc as wide as the links (grown conservatively) gets from start to goal ...
    assert _disc_connects(s, w / 2, conservative=True)
    # ... narrow: a disc of diameter 2.5 widths cannot (the optimistic bound, so this is certain)
    assert not _disc_connects(s, NARROW_MAX_WIDTHS * w / 2 + 1e-3, conservative=False)


def test_door_gap_measured_from_the_walls():
    s = generate("door", 3, gap=0.46)
    a, b = s.obstacle_polygons()
    assert a.distance(b) == pytest.approx(0.46, abs=1e-4)
    with pytest.raises(GeneratorError, match="wider than the width"):
        generate("zigzag", 3, gap=0.2)
    with pytest.raises(GeneratorError, match="at most 2.5 widths"):
        generate("corridor", 3, gap=0.6)


def test_corridor_needs_the_arm_reversed():
    s = generate("corridor", 4)
    chain = World(s).chain
    ps, pg = chain.keypoints(s.start)[0], chain.keypoints(s.goal)[0]
    # the corridor is closed on the left, so the arm leaves it moving right with key point 0 in front ...
    assert ps[0, 0] > ps[-1, 0]
    # ... but the goal slot is entered moving right too, with key point 0 at the back
    assert pg[0, 0] < pg[-1, 0]
    xmin, ymin, xmax, ymax = s.bounds
    assert pg[-1, 0] > xmax - 1.0 and pg[-1, 1] < ymin + 1.0  # lower right corner


def test_follow_the_leader_keeps_link_lengths():
    s = generate("zigzag", 2, links=4)
    w = World(s)
    # follow-the-leader keeps every link length exactly; sliding straight across the box must hit
    # the channel's walls (the check is not vacuous)
    xmin, ymin, xmax, ymax = s.bounds
    y = float(np.clip(s.start[1], 1.0, ymax - 1.0))
    states = follow_the_leader(w.chain, np.array([[xmin + 0.2, y], [xmax - 0.2, y]]))
    key = w.chain.keypoints(states)
    assert np.allclose(np.linalg.norm(np.diff(key, axis=1), axis=2), 0.9, atol=1e-9)
    assert not w.is_valid_batch(w.chain.densify(states)).all()


def _follow_the_leader_one_by_one(chain, polyline, step):
    """Reference for :func:`follow_the_leader`: each leader on its own, each chord point found by
    scanning the whole polyline grid behind the previous one (the batched search skips offsets)."""
    pts = np.asarray(polyline, dtype=float)
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]
    h = 0.002
    s_grid = np.arange(0.0, arc[-1] + h / 2, h)
    G = np.c_[np.interp(s_grid, arc, pts[:, 0]), np.interp(s_grid, arc, pts[:, 1])]
    lengths = chain.lengths[::-1]
    states = []
    for i0 in np.unique(np.r_[np.arange(int(round(lengths.sum() / h)), len(G), max(1, int(step / h))), len(G) - 1]):
        P, i = [G[i0]], i0
        for L in lengths:
            d = np.linalg.norm(G[: i + 1] - P[-1], axis=1)
            far = np.flatnonzero(d[::-1] >= L)
            if not len(far):
                break
            j = i - far[0]
            dj, dj1 = d[j], d[min(j + 1, i)]
            t = 0.0 if dj == dj1 else np.clip((dj - L) / (dj - dj1), 0, 1)
            p = G[j] + t * (G[min(j + 1, i)] - G[j])
            P.append(P[-1] + (p - P[-1]) * (L / max(np.linalg.norm(p - P[-1]), 1e-12)))
            i = j
        else:
            states.append(np.asarray(P)[::-1])
    return chain.unwrap_path(chain.from_keypoints(np.asarray(states)))


@pytest.mark.parametrize("shape", ["straight", "corner", "arcs", "accordion"])
def test_follow_the_leader_equals_the_one_by_one_search_bit_for_bit(shape):
    from scenarios.model import Robot
    from scenarios.robot import PlanarChain

    chain = PlanarChain(Robot((0.9, 0.6, 0.9), 0.2))
    t = np.linspace(0.0, 3.0 * np.pi, 40)
    polyline = {"straight": [[0.0, 0.0], [5.0, 1.0]],
                "corner": [[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [0.5, 3.2]],
                "arcs": np.c_[1.5 * t, 1.2 * np.sin(t)],
                # zigzags far tighter than a link: the chord reaches a link length only more than
                # three link lengths of arc behind, so the search must look past its first window
                "accordion": np.c_[np.arange(60) * 0.05, 0.3 * (np.arange(60) % 2)]}[shape]
    batched = follow_the_leader(chain, np.asarray(polyline, dtype=float), step=0.03)
    one_by_one = _follow_the_leader_one_by_one(chain, polyline, step=0.03)
    assert len(batched) > 10
    assert batched.tobytes() == one_by_one.tobytes()


@pytest.mark.parametrize("module", ["", ".common", ".polygons", ".narrow", ".concave"])
def test_generator_docstring_examples_run(module):
    result = doctest.testmod(importlib.import_module("scenarios.generators" + module), optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def test_bad_parameters_are_reported():
    with pytest.raises(GeneratorError, match="no parameter bogus"):
        generate("door", 1, bogus=3)
    with pytest.raises(GeneratorError, match="unknown generator"):
        generate("maze", 1)
    with pytest.raises(GeneratorError, match="could place only"):
        generate("random_polygons", 1, size=(5.0, 5.0), count=40)


def test_bundled_suites_load_with_expected_content():
    assert {"smoke", "quick", "paper"} <= set(suite_names())
    sizes = {name: len(suite_paths(name)) for name in ("smoke", "quick", "paper")}
    assert sizes["smoke"] == 3 and 8 <= sizes["quick"] <= 12 and 5 <= sizes["paper"] <= 10
    for name in suite_names():
        for path in suite_paths(name):  # plain files; the families suite is tested in test_families.py
            s = scenarios.load(path)
            assert path.stem == s.name
            assert s.provenance["generator"] in GENERATORS
            xmin, ymin, xmax, ymax = s.bounds
            assert max(xmax - xmin, ymax - ymin) <= 20
    paper = load_suite("paper")
    assert any("reversal" in s.tags for s in paper)
    assert any("narrow_passage" in s.tags for s in paper) and any("random_polygons" in s.tags for s in paper)
    assert any(s.robot.n_links == 6 for s in paper)
    assert any(s.robot.base == "fixed" for s in load_suite("quick"))


def test_bundled_suite_files_match_their_generators():
    for name in ("smoke", "quick", "paper"):
        for path in suite_paths(name):
            s = scenarios.load(path)
            assert dumps(regenerate(s)) == path.read_text(encoding="utf-8"), path


def test_folder_of_json_files_is_a_suite(tmp_path):
    src = suite_paths("smoke")[0]
    (tmp_path / "mine.json").write_text(src.read_text(encoding="utf-8"), encoding="utf-8")
    assert [s.name for s in load_suite(tmp_path)] == [json.loads(src.read_text())["name"]]
    with pytest.raises(scenarios.ScenarioError, match="no such suite"):
        suite_paths("no_such_suite")
