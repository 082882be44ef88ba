"""Scenario families (wsplan-family/1): validation, deterministic expansion, the new generators,
intervals of the family report, and skipped seeds in a benchmark report."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
import shapely

from bench.cli import main
from bench.metrics import bootstrap_median_interval, bootstrap_ratio_interval, wilson_interval
from scenarios import World, dumps
from scenarios.family import build_instance, expand, family_from_json, load_family
from scenarios.generators import GeneratorError, default_width, generate
from scenarios.suites import expand_suite, family_paths, suite_paths

D = "tests.planner_doubles:"
ROD = {"format": "wsplan-family/1", "name": "rod_open", "generator": "random_polygons",
       "params": {"links": 1, "size": [8.0, 8.0], "count": 3, "gap": 1.0}, "seeds": {"first": 1000, "count": 3},
       "tags": ["tiny"], "description": "a rod among three polygons"}


def write_family(folder: Path, data: dict) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{data['name']}.family.json"
    path.write_text(json.dumps(data))
    return path


# ----------------------------------------------------------------------------- intervals


def test_wilson_interval_against_hand_computed_values():
    z2 = 1.959963984540054 ** 2
    # 0/n and n/n: one end exact, the other z^2 / (n + z^2) from it
    assert wilson_interval(0, 10) == (0.0, pytest.approx(z2 / (10 + z2)))
    assert wilson_interval(10, 10) == (pytest.approx(10 / (10 + z2)), 1.0)
    assert wilson_interval(0, 10)[1] == pytest.approx(0.27753, abs=1e-5)
    # 5/10: centre 0.5, half width z sqrt(0.025 + z^2/400) / (1 + z^2/10) = 0.26340
    lo, hi = wilson_interval(5, 10)
    assert (lo, hi) == (pytest.approx(0.23659, abs=1e-5), pytest.approx(0.76341, abs=1e-5))
    # 47/50 (the "94% [..]" example): 0.83783 and 0.97939 by hand
    assert wilson_interval(47, 50) == (pytest.approx(0.83783, abs=1e-5), pytest.approx(0.97939, abs=1e-5))
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_bootstrap_interval_is_reproducible_for_a_seed():
    x = np.random.default_rng(3).lognormal(size=40)
    a = bootstrap_median_interval(x, seed=7)
    assert a == bootstrap_median_interval(x, seed=7)
    assert a[0] <= np.median(x) <= a[1] and a[0] < a[1]
    assert bootstrap_median_interval(x, seed=8) != a  # the seed is what fixes it
    r, lo, hi = bootstrap_ratio_interval(3 * x, x, seed=7)  # paired: every resample has ratio 3
    assert (r, lo, hi) == (pytest.approx(3.0), pytest.approx(3.0), pytest.approx(3.0))
    assert bootstrap_ratio_interval(x, np.zeros_like(x))[2] == math.inf  # no bound when the reference is 0


# ----------------------------------------------------------------------------- family files


def test_expansion_is_deterministic_and_named_by_seed(tmp_path):
    fam = family_from_json(ROD, "rod.family.json")
    one, two = expand(fam), expand(fam)
    assert [i.text for i in one.instances] == [i.text for i in two.instances]
    assert [i.scenario.name for i in one.instances] == ["rod_open_1000", "rod_open_1001", "rod_open_1002"]
    inst = one.instances[0]
    assert inst.scenario.provenance["family"] == "rod_open" and inst.scenario.provenance["seed"] == 1000
    assert "tiny" in inst.scenario.tags
    # the CLI writes exactly those bytes
    src = write_family(tmp_path, ROD)
    for out in (tmp_path / "a", tmp_path / "b"):
        assert main(["scenario", "expand", str(src), "--out", str(out)]) == 0
    a = sorted((tmp_path / "a").glob("*.json"))
    assert [p.name for p in a] == [f"rod_open_{s}.json" for s in (1000, 1001, 1002)]
    for p in a:
        assert p.read_bytes() == (tmp_path / "b" / p.name).read_bytes()
    assert a[0].read_text() == inst.text


BAD_FAMILIES = [  # (change to ROD, field named in the one-line error)
    ({"generator": "no_such_generator"}, "generator"),
    ({"params": {"links": 1, "colour": "red"}}, "params.colour"),
    ({"params": {"links": 21}}, "params.links"),
    ({"params": {"links": 1, "base": "floating"}}, "params.base"),
    ({"params": {"name": "x"}}, "params.name"),
    ({"seeds": {"first": -1, "count": 3}}, "seeds.first"),
    ({"seeds": {"first": 1.5, "count": 3}}, "seeds.first"),
    ({"seeds": {"first": 2**63 - 2, "count": 3}}, "seeds"),
    ({"seeds": {"first": 1000, "count": 0}}, "seeds.count"),
    ({"seeds": {"first": 1000, "count": 100_001}}, "seeds.count"),
    ({"seeds": {"first": 1000, "count": 3, "step": 2}}, "seeds.step"),
    ({"format": "wsplan-family/2"}, "format"),
    ({"name": "has space"}, "name"),
    ({"seed": 3}, "seed"),
    ({"tags": "narrow"}, "tags"),
]


@pytest.mark.parametrize("change,field", BAD_FAMILIES, ids=[f for _, f in BAD_FAMILIES])
def test_each_family_rejection_names_its_field(tmp_path, capsys, change, field):
    path = write_family(tmp_path, {**ROD, **change} if "name" not in change else {**ROD, **change, "name": "x"})
    if "name" in change:  # the file name is independent of the bad name
        path.write_text(json.dumps({**ROD, **change}))
    assert main(["scenario", "check", str(path)]) == 2
    out = capsys.readouterr().out.strip().splitlines()
    assert out == [out[0]] and out[0].startswith(f"{path}: {field}: ")
    capsys.readouterr()
    assert main(["scenario", "expand", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f": {field}: " in err[0] and "Traceback" not in err[0]
    assert not (tmp_path / "out").exists()  # nothing half-written


def test_family_files_expand_wherever_a_suite_is_taken(tmp_path, capsys):
    folder = tmp_path / "suite"
    write_family(folder, ROD)
    (folder / "plain.json").write_text(build_instance(family_from_json(ROD), 7).text.replace("rod_open_7", "plain"))
    assert [p.name for p in suite_paths(folder)] == ["plain.json"]
    assert [p.name for p in family_paths(folder)] == ["rod_open.family.json"]
    suite = expand_suite(folder)
    assert [(e.scenario.name, e.family, e.seed) for e in suite.entries] == [
        ("plain", "", None), ("rod_open_1000", "rod_open", 1000), ("rod_open_1001", "rod_open", 1001),
        ("rod_open_1002", "rod_open", 1002)]
    assert main(["scenario", "list", str(folder)]) == 0
    listing = capsys.readouterr().out
    assert "1 families" in listing and "rod_open" in listing and "3 instances" in listing


def test_bundled_families_suite():
    families = [load_family(p) for p in family_paths("families")]
    assert len(families) >= 12
    assert all(f.count >= 25 and f.first_seed >= 1000 for f in families)  # held out: tuning uses seeds < 1000
    generators = {f.generator for f in families}
    assert {"random_polygons", "door", "corridor", "zigzag", "bugtrap", "rooms"} <= generators
    assert any(f.params.get("links") == 16 and f.params.get("base") == "fixed" for f in families)


# ----------------------------------------------------------------------------- generators


def _check_instance(kind: str, seed: int, **params):
    s = generate(kind, seed, **params)
    assert dumps(s) == dumps(generate(kind, seed, **params))  # byte-for-byte reproducible
    world = World(s)
    assert world.is_valid(s.start) and world.is_valid(s.goal)
    return s, world


@pytest.mark.parametrize("base", ["mobile", "fixed"])
def test_bugtrap_is_deterministic_and_traps_the_start(base):
    for seed in (1, 2):
        s, world = _check_instance("bugtrap", seed, base=base)
        (trap,) = s.obstacles
        poly = shapely.Polygon(trap)
        assert poly.convex_hull.area > poly.area + 1.0  # non-convex
        hull = poly.convex_hull
        start_pts, goal_pts = world.chain.keypoints(s.start)[0], world.chain.keypoints(s.goal)[0]
        assert shapely.contains_xy(hull, *start_pts.T).all()
        if base == "mobile":
            assert not shapely.contains_xy(hull, *goal_pts.T).any()  # the goal is outside, behind the trap
        assert "narrow_passage" in s.tags


def _room_of(s, p: np.ndarray) -> int:
    """Index of the room whose interior (a free region cut off by the walls) holds point p."""
    free = shapely.box(*s.bounds).difference(shapely.union_all([shapely.Polygon(o) for o in s.obstacles]))
    # closing the doors (gap wide, along the box edges) separates the rooms from the hall
    width = s.robot.width
    plugged = free.difference(shapely.union_all([shapely.Polygon(o).buffer(3 * width) for o in s.obstacles]))
    parts = list(shapely.get_parts(plugged))
    hits = [i for i, part in enumerate(parts) if part.contains(shapely.Point(p))]
    assert len(hits) == 1
    return hits[0]


@pytest.mark.parametrize("base", ["mobile", "fixed"])
def test_rooms_is_deterministic_with_l_and_u_walls(base):
    s, world = _check_instance("rooms", 3, base=base)
    corners = sorted(len(o) for o in s.obstacles)
    assert 6 in corners and 8 in corners  # L-shaped walls have 6 vertices, U-shaped ones 8
    if base == "mobile":
        a, b = world.chain.keypoints(s.start)[0][0], world.chain.keypoints(s.goal)[0][0]  # key points 0
        assert _room_of(s, a) != _room_of(s, b)


def test_every_generator_takes_long_and_short_chains():
    assert default_width(None, 0.9) == 0.2 and default_width(None, 1.0) == 0.2 and default_width(None, 0.45) == 0.1
    assert default_width(0.3, 0.9) == 0.3
    _check_instance("corridor", 1, links=20, link_length=0.3)
    _check_instance("bugtrap", 1, links=1, link_length=1.0)
    s, _ = _check_instance("door", 1, links=16, link_length=0.35, base="fixed")
    assert s.robot.width == pytest.approx(0.0778) and s.robot.n_links == 16
    with pytest.raises(GeneratorError, match="from 1 to 20"):
        generate("door", 1, links=21)


# ----------------------------------------------------------------------------- the report


@pytest.mark.slow  # a whole benchmark of a family suite; tests/test_bench_runner.py runs the fast ones
def test_skipped_seeds_appear_in_the_report(tmp_path):
    folder = tmp_path / "suite"
    empty = {"links": 1, "size": [8.0, 8.0], "count": 0, "nontrivial": False}  # the straight line solves these
    write_family(folder, {**ROD, "params": empty})
    crowded = {**ROD, "name": "crowded", "params": {"links": 1, "size": [6.0, 6.0], "count": 60, "gap": 1.0},
               "seeds": {"first": 1000, "count": 2}}
    write_family(folder, crowded)
    out = tmp_path / "out"
    rc = main(["bench", "--quiet", "--suite", str(folder), "--planners", f"{D}straight_planner", "--seeds", "1",
               "--budget", "0.3", "--grace", "60", "--out", str(out), "--reference", f"{D}straight_planner",
               "--no-plots"])  # a generous grace: worker start-up on a loaded machine is no timeout
    assert rc == 0
    report = (out / "report.md").read_text()
    assert "### crowded" in report and "0 instances, 2 skipped" in report
    for seed in (1000, 1001):  # each skipped seed on a line of its own, with the generator's reason
        line = next((t for t in report.splitlines() if t.startswith(f"- seed {seed}: ")), "")
        assert "could place only" in line, line
    assert "### rod_open" in report and "### rod_open_1000" not in report  # instances collapse into the family
    with (out / "runs.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert {(r["scenario"], r["family"], r["instance_seed"]) for r in rows} == {
        (f"rod_open_{s}", "rod_open", str(s)) for s in (1000, 1001, 1002)}
    families = json.loads((out / "families.json").read_text())
    assert [sk["seed"] for sk in families["crowded"]["skipped"]] == [1000, 1001]
    table = [line for line in report.splitlines() if line.startswith("| tests.planner_doubles:straight_planner | 3/3")]
    assert table and "100% [44–100]" in table[0]  # Wilson 3/3: 3 / (3 + z^2) = 0.438
