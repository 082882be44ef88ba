"""Map import: ROS map_server and MovingAI readers, the covering rule, the map generator, its CLI and families."""

from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

import scenarios
from bench.cli import main
from scenarios import World, disc_roadmap, dumps
from scenarios.family import build_instance, expand, load_family
from scenarios.generators import generate
from scenarios.maps import FREE, OCCUPIED, UNKNOWN, CoverOptions, MapError, OccupancyGrid, cover_grid, load_grid
from scenarios.maps.grid import read_movingai, read_ros, save_movingai
from scenarios.suites import SUITES_DIR

MAPS = SUITES_DIR / "maps"
BUNDLED = [("office.yaml", None), ("warehouse.yaml", None), ("maze.yaml", None), ("office.map", 0.1),
           ("warehouse.map", 0.1), ("maze.map", 0.1)]
F, O, U = FREE, OCCUPIED, UNKNOWN


# ----------------------------------------------------------------------------- an independent coverage check


def blocked_squares(grid: OccupancyGrid, bounds) -> np.ndarray:
    """Every blocked cell's square (clipped to the bounds), built here from the grid alone: one box per
    horizontal run of blocked cells, corners at ``origin + index * resolution``."""
    res, (x0, y0) = grid.resolution, grid.origin
    boxes = []
    for i, row in enumerate(grid.cells != FREE):
        padded = np.r_[False, row, False].astype(np.int8)
        edges = np.flatnonzero(np.diff(padded))
        for a, b in zip(edges[::2], edges[1::2]):
            boxes.append(shapely.box(x0 + a * res, y0 + i * res, x0 + b * res, y0 + (i + 1) * res))
    clipped = shapely.intersection(np.asarray(boxes, dtype=object), shapely.box(*bounds))
    return clipped[~shapely.is_empty(clipped) & (shapely.area(clipped) > 0)]


def assert_covers(obstacles, grid: OccupancyGrid, bounds) -> None:
    union = shapely.union_all([shapely.Polygon(p) for p in obstacles])
    squares = blocked_squares(grid, bounds)
    covered = shapely.covers(union, squares)
    assert covered.all(), f"{(~covered).sum()} blocked runs not covered, e.g. {squares[~covered][0].bounds}"


def assert_simple(obstacles) -> None:
    for p in obstacles:
        poly = shapely.Polygon(p)
        assert poly.is_valid and not poly.interiors and poly.area > 0
        assert np.array_equal(np.round(p, 4), p)  # on the 4-decimal grid: the file round trip keeps them


# ----------------------------------------------------------------------------- ROS map_server fields


def _ros(tmp_path, pixels, name="m", image_mode=None, suffix=".pgm", **fields):
    img = Image.fromarray(np.asarray(pixels, dtype=np.uint8), mode=image_mode)
    img.save(tmp_path / f"{name}{suffix}")
    text = {"image": f"{name}{suffix}", "resolution": 0.5, **fields}
    yaml = tmp_path / f"{name}.yaml"
    yaml.write_text("".join(f"{k}: {json.dumps(v)}\n" for k, v in text.items()))
    return yaml


# 5 x 5 grey image, top row first; p = (255 - x) / 255: 0 -> 1.0, 100 -> 0.61, 160 -> 0.37, 205 -> 0.196,
# 206 -> 0.192, 254 -> 0.004; with the defaults (occupied > 0.65, free < 0.196)
IMAGE = [[0, 0, 0, 0, 0],
         [0, 254, 254, 206, 0],
         [0, 100, 160, 205, 0],
         [0, 254, 89, 90, 0],
         [0, 255, 254, 254, 0]]


def test_ros_trinary_fields_on_a_hand_made_image(tmp_path):
    grid = read_ros(_ros(tmp_path, IMAGE, origin=[-1.0, 2.0, 0.0]))
    # row 0 of the grid is the image's bottom row; 89 -> p = 0.651 > 0.65 occupied, 90 -> 0.647 unknown
    assert grid.cells[::-1].tolist() == [[O, O, O, O, O],
                                         [O, F, F, F, O],
                                         [O, U, U, U, O],
                                         [O, F, O, U, O],
                                         [O, F, F, F, O]]
    assert grid.resolution == 0.5 and grid.origin == (-1.0, 2.0) and grid.extent == (-1.0, 2.0, 1.5, 4.5)
    prov = grid.provenance
    assert prov["occupied_thresh"] == 0.65 and prov["free_thresh"] == 0.196 and prov["mode"] == "trinary"
    assert len(prov["sha256"]) == 64 and len(prov["image_sha256"]) == 64


def test_ros_negate_and_thresholds(tmp_path):
    grid = read_ros(_ros(tmp_path, IMAGE, negate=1, occupied_thresh=0.9, free_thresh=0.1))
    # negated p = x / 255: 0 -> 0 free, 254/255 -> occupied, 206 -> 0.81 unknown, 100 -> 0.39 unknown
    assert grid.cells[::-1].tolist() == [[F, F, F, F, F],
                                         [F, O, O, U, F],
                                         [F, U, U, U, F],
                                         [F, O, U, U, F],
                                         [F, O, O, O, F]]


def test_ros_scale_mode_alpha_is_unknown_and_trinary_averages_it(tmp_path):
    rgba = np.zeros((5, 5, 4), dtype=np.uint8)
    rgba[..., :3] = 254
    rgba[..., 3] = 255
    rgba[0, 0, 3] = 0  # transparent white
    rgba[1, 1, :3] = 0  # opaque black
    rgba[2, 2, :3] = [0, 255, 255]  # colour averaged: 170 -> p = 0.333 unknown
    scale = read_ros(_ros(tmp_path, rgba, "s", "RGBA", ".png", mode="scale"))
    top = scale.cells[::-1]
    assert top[0, 0] == U and top[1, 1] == O and top[2, 2] == U and top[3, 3] == F
    trinary = read_ros(_ros(tmp_path, rgba, "t", "RGBA", ".png", mode="trinary"))
    # trinary averages alpha in: (254 * 3 + 0) / 4 = 190.5 -> p = 0.25, unknown
    assert trinary.cells[::-1][0, 0] == U and trinary.cells[::-1][3, 3] == F


def test_ros_raw_mode_values_are_percent(tmp_path):
    raw = [[0, 10, 19, 20, 50], [64, 65, 66, 100, 101], [255, 0, 0, 0, 0], [0] * 5, [0] * 5]
    grid = read_ros(_ros(tmp_path, raw, mode="raw", negate=1))  # negate does not apply in raw mode
    assert grid.cells[::-1][:3].tolist() == [[F, F, F, U, U], [U, U, O, O, U], [U, F, F, F, F]]


def test_movingai_characters_and_cell_size(tmp_path):
    f = tmp_path / "chars.map"
    f.write_text("type octile\nheight 2\nwidth 8\nmap\n.GS@OTWx\n..TT..@.\n")
    grid = read_movingai(f, 0.5)
    assert grid.cells[::-1].tolist() == [[F, F, F, O, O, O, O, O], [F, F, O, O, F, F, O, F]]
    assert grid.extent == (0.0, 0.0, 4.0, 1.0) and grid.provenance["format"] == "movingai"


# ----------------------------------------------------------------------------- covering


@pytest.mark.parametrize("name,cell_size", BUNDLED)
def test_bundled_maps_covered_exactly(name, cell_size):
    grid = load_grid(MAPS / name, cell_size)
    bounds = tuple(np.round(grid.extent, 4))
    for tolerance in (0.0, 0.05):
        obstacles = cover_grid(grid, bounds, CoverOptions(tolerance=tolerance))
        assert_simple(obstacles)
        assert_covers(obstacles, grid, bounds)


@pytest.mark.parametrize("stem", ["office", "warehouse", "maze"])
def test_ros_and_movingai_copies_give_the_same_scenario(stem):
    a = generate("map", 3, map=str(MAPS / f"{stem}.yaml"), name="x")
    b = generate("map", 3, map=str(MAPS / f"{stem}.map"), cell_size=0.1, name="x")
    assert [p.tolist() for p in a.obstacles] == [p.tolist() for p in b.obstacles]
    assert a.bounds == b.bounds and np.array_equal(a.start, b.start)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(2, 18), st.integers(2, 18), st.floats(0.05, 0.95), st.integers(0, 2**32 - 1),
       st.sampled_from([0.05, 0.1, 0.37, 1.0]), st.floats(-5, 5), st.floats(0.0, 1.0))
def test_random_grids_covered_exactly(h, w, density, seed, res, x0, tol_cells):
    rng = np.random.default_rng(seed)
    cells = np.where(rng.random((h, w)) < density, rng.choice([O, U], (h, w)), F).astype(np.int8)
    x0 = float(np.round(x0, 2))
    grid = OccupancyGrid(cells, res, (x0, -x0))
    bounds = tuple(float(v) for v in np.round(grid.extent, 4))
    obstacles = cover_grid(grid, bounds, CoverOptions(tolerance=tol_cells * res))
    assert_simple(obstacles)
    assert_covers(obstacles, grid, bounds)
    for p in obstacles:  # inside the bounds
        assert p[:, 0].min() >= bounds[0] and p[:, 0].max() <= bounds[2]
        assert p[:, 1].min() >= bounds[1] and p[:, 1].max() <= bounds[3]


def test_walls_with_rooms_split_into_simple_pieces():
    cells = np.ones((40, 60), dtype=np.int8)
    for i0, j0 in ((2, 2), (2, 31), (21, 2), (21, 31)):
        cells[i0:i0 + 17, j0:j0 + 27] = F  # four closed rooms: the walls are one polygon with four holes
    grid = OccupancyGrid(cells, 0.1, (0.0, 0.0))
    obstacles = cover_grid(grid, (0.0, 0.0, 6.0, 4.0), CoverOptions(tolerance=0.05))
    assert_simple(obstacles)
    assert_covers(obstacles, grid, (0.0, 0.0, 6.0, 4.0))
    assert 2 <= len(obstacles) <= 8


def test_crop_bounds_and_cover(tmp_path):
    grid = load_grid(MAPS / "warehouse.yaml")
    s = generate("map", 2, map=str(MAPS / "warehouse.yaml"), crop=[5.05, 1.0, 29.0, 19.0])
    assert s.bounds == (5.05, 1.0, 29.0, 19.0)
    assert_covers(s.obstacles, grid, s.bounds)


# ----------------------------------------------------------------------------- start and goal


def _disc_reaches(s) -> bool:
    """Whether the disc of the robot's width travels from every start key point to its goal key point."""
    chain = World(s).chain
    roadmap = disc_roadmap(s, r=s.robot.radius, conservative=False)
    a, b = chain.keypoints(s.start)[0], chain.keypoints(s.goal)[0]
    return all(np.isfinite(roadmap.shortest_path(a[k], b[k])[0]) for k in range(len(a)))


@pytest.mark.parametrize("family", ["map_office_4r", "map_warehouse_4r", "map_maze_4r"])
def test_family_instances_valid_reachable_and_far(family):
    fam = load_family(MAPS / f"{family}.family.json")
    for seed in (1000, 1001, 1002):
        inst = build_instance(fam, seed)
        s = inst.scenario
        world = World(s)
        assert world.is_valid(s.start) and world.is_valid(s.goal)
        assert _disc_reaches(s), (family, seed)
        far = s.provenance["start_goal"]
        assert far["lattice_distance"] >= far["extent"] / 3
        prov = s.provenance
        assert prov["params"]["map"] == fam.params["map"] and prov["family"] == family and prov["seed"] == seed
        assert prov["map"]["file"] == fam.params["map"] and len(prov["map"]["sha256"]) == 64


@pytest.mark.parametrize("links,base", [(1, "mobile"), (6, "mobile"), (4, "fixed")])
def test_other_robots(links, base):
    s = generate("map", 4, map=str(MAPS / "office.yaml"), links=links, base=base)
    world = World(s)
    assert world.is_valid(s.start) and world.is_valid(s.goal) and _disc_reaches(s)
    if base == "fixed":
        assert np.array_equal(s.start[:2], s.goal[:2])


def test_same_bytes_from_the_same_inputs(tmp_path):
    args = ["scenario", "from-map", str(MAPS / "maze.map"), "--cell-size", "0.1", "--seed", "7"]
    assert main(args + ["-o", str(tmp_path / "a.json")]) == 0
    assert main(args + ["-o", str(tmp_path / "b.json")]) == 0
    assert main(args[:-1] + ["8", "-o", str(tmp_path / "c.json")]) == 0
    a, b, c = ((tmp_path / f"{k}.json").read_bytes() for k in "abc")
    assert a == b and a != c
    s = scenarios.loads(a)
    assert s.provenance["map"]["cell_size"] == 0.1 and s.provenance["seed"] == 7
    assert dumps(scenarios.generators.regenerate(s)) == a.decode()


def test_family_relative_map_and_bytes_independent_of_the_folder(tmp_path, monkeypatch):
    for name in ("office.yaml", "office.pgm"):
        shutil.copy(MAPS / name, tmp_path / name)
    spec = json.loads((MAPS / "map_office_4r.family.json").read_text())
    spec["seeds"] = {"first": 1000, "count": 2}
    (tmp_path / "f.family.json").write_text(json.dumps(spec))
    monkeypatch.chdir(tmp_path.parent)  # the map path resolves against the family file, not the working folder
    here = expand(load_family(tmp_path / "f.family.json"))
    bundled = expand(load_family(MAPS / "map_office_4r.family.json"), range(1000, 1002))
    assert [i.text for i in here.instances] == [i.text for i in bundled.instances] and not here.skipped


def test_family_with_a_bad_map_fails_the_file(tmp_path, capsys):
    spec = json.loads((MAPS / "map_office_4r.family.json").read_text())
    spec["params"]["map"] = "nowhere.yaml"
    (tmp_path / "bad.family.json").write_text(json.dumps(spec))
    assert main(["scenario", "check", str(tmp_path / "bad.family.json")]) == 2
    out = capsys.readouterr().out
    assert "bad.family.json: params.map: no such file" in out
    (tmp_path / "broken.yaml").write_text("image: m.pgm\n")
    spec["params"]["map"] = "broken.yaml"
    (tmp_path / "bad.family.json").write_text(json.dumps(spec))
    assert main(["scenario", "check", str(tmp_path / "bad.family.json")]) == 2
    assert "params.map" in (out := capsys.readouterr().out) and "resolution: missing" in out


def test_show_draws_the_map_under_the_polygons(tmp_path, capsys):
    out = tmp_path / "s.json"
    assert main(["scenario", "from-map", str(MAPS / "office.yaml"), "-o", str(out), "--seed", "1"]) == 0
    from scenarios.plot import find_map_grid

    s = scenarios.load(out)
    grid, note = find_map_grid(s, out)  # the map is found by name in the bundled suite
    assert grid is not None and grid.cells.shape == load_grid(MAPS / "office.yaml").cells.shape
    assert main(["scenario", "show", str(out), "-o", str(tmp_path / "s.png")]) == 0
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG" and "without the map" not in capsys.readouterr().err
    from scenarios.plot import draw_scene, new_axes

    fig, ax = new_axes(s)  # what the benchmark's gallery draws: the map's image, then the obstacles
    assert draw_scene(ax, s, out) == "" and len(ax.images) == 1 and len(ax.patches) >= 1 + len(s.obstacles)
    s.provenance["map"]["sha256"] = "0" * 64  # another map file of the same name is not taken for it
    fig, ax = new_axes(s)
    assert "not found" in draw_scene(ax, s, out) and not ax.images


# ----------------------------------------------------------------------------- your own map, end to end


def test_benchmark_your_own_map_in_three_commands(tmp_path, capsys):
    """The README's recipe on a copy of a bundled map: a scenario from the map and a family file on it in
    one folder, which check, expand, bench and report take like any suite."""
    suite = tmp_path / "my_maps"
    suite.mkdir()
    for name in ("office.yaml", "office.pgm"):  # the map files beside the suite's JSON files are not scenarios
        shutil.copy(MAPS / name, suite / name)
    assert main(["scenario", "from-map", str(suite / "office.yaml"), "-o", str(suite / "office_s1.json"),
                 "--seed", "1"]) == 0
    family = {"format": "wsplan-family/1", "name": "my_office", "generator": "map",
              "params": {"map": "office.yaml", "links": 4}, "seeds": {"first": 1000, "count": 3}}
    (suite / "my_office.family.json").write_text(json.dumps(family))
    assert main(["scenario", "check", str(suite / "office_s1.json"), str(suite / "my_office.family.json")]) == 0
    assert main(["scenario", "expand", str(suite / "my_office.family.json"), "--out", str(tmp_path / "inst")]) == 0
    assert sorted(p.name for p in (tmp_path / "inst").iterdir()) == [f"my_office_{k}.json" for k in (1000, 1001, 1002)]
    capsys.readouterr()

    out = tmp_path / "results"
    assert main(["bench", "--quiet", "--no-plots", "--suite", str(suite), "--planners", "wsplan", "--seeds", "1",
                 "--budget", "30", "--family-count", "1", "--out", str(out)]) == 0
    assert main(["report", str(out), "--no-plots"]) == 0
    with (out / "runs.csv").open() as fh:
        rows = {(r["scenario"], r["family"], r["status"], r["certified"]) for r in csv.DictReader(fh)}
    assert rows == {("map_office_4r_s1", "", "ok", "True"), ("my_office_1000", "my_office", "ok", "True")}
    report = (out / "report.md").read_text()
    assert "### my_office" in report and "seeds 1000–1002: 3 instances, 0 skipped" in report


# ----------------------------------------------------------------------------- bad input


def _bad(tmp_path, capsys, args, *expected):
    out = tmp_path / "out.json"
    assert main(["scenario", "from-map", *args, "-o", str(out), "--seed", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and not out.exists(), err
    for text in expected:
        assert text in err, err


def test_bad_ros_inputs(tmp_path, capsys):
    good = _ros(tmp_path, IMAGE)
    (tmp_path / "noimage.yaml").write_text("image: gone.pgm\nresolution: 0.1\n")
    _bad(tmp_path, capsys, [str(tmp_path / "noimage.yaml")], "noimage.yaml", "image", "cannot read")
    (tmp_path / "junk.pgm").write_bytes(b"P5 this is not an image")
    (tmp_path / "junk.yaml").write_text("image: junk.pgm\nresolution: 0.1\n")
    _bad(tmp_path, capsys, [str(tmp_path / "junk.yaml")], "junk.yaml", "not a readable image")
    (tmp_path / "nores.yaml").write_text("image: m.pgm\n")
    _bad(tmp_path, capsys, [str(tmp_path / "nores.yaml")], "nores.yaml: resolution: missing")
    (tmp_path / "noimg.yaml").write_text("resolution: 0.1\n")
    _bad(tmp_path, capsys, [str(tmp_path / "noimg.yaml")], "noimg.yaml: image: missing")
    for key, value in (("occupied_thresh", 1.5), ("free_thresh", -0.1)):
        text = good.read_text() + f"{key}: {value}\n"
        (tmp_path / "th.yaml").write_text(text)
        _bad(tmp_path, capsys, [str(tmp_path / "th.yaml")], f"th.yaml: {key}: must lie in [0, 1]")
    _bad(tmp_path, capsys, [str(tmp_path / "missing.yaml")], "missing.yaml", "cannot read")
    _bad(tmp_path, capsys, [str(good), "--crop", "0,0,9,1"], "m.yaml: crop:", "outside the map")
    _bad(tmp_path, capsys, [str(good), "--crop", "0,0,1"], "--crop", "four numbers")


def test_bad_movingai_inputs(tmp_path, capsys):
    f = tmp_path / "rows.map"
    f.write_text("type octile\nheight 3\nwidth 4\nmap\n....\n...\n....\n")
    _bad(tmp_path, capsys, [str(f)], "rows.map: line 6: row 1 has 3 cells, width is 4")
    f.write_text("type octile\nheight 3\nwidth 4\nmap\n....\n....\n")
    _bad(tmp_path, capsys, [str(f)], "rows.map: height: 3 in the header, but the grid has 2 rows")
    f.write_text("type octile\nwidth 4\nmap\n....\n")
    _bad(tmp_path, capsys, [str(f)], "rows.map: height: missing")


def test_no_free_component_wide_enough(tmp_path, capsys):
    cells = np.full((30, 60), O, dtype=np.int8)
    cells[10, 2:58] = F  # a corridor one cell (0.1 m) wide: the 0.2 m robot does not fit
    save_movingai(OccupancyGrid(cells, 0.1, (0.0, 0.0)), tmp_path / "narrow.map")
    _bad(tmp_path, capsys, [str(tmp_path / "narrow.map"), "--cell-size", "0.1"], "narrow.map",
         "no free component wide enough")
    cells[5:25, 2:10] = F  # a room too small for a 4-link chain of 0.9 m links
    save_movingai(OccupancyGrid(cells, 0.1, (0.0, 0.0)), tmp_path / "small.map")
    _bad(tmp_path, capsys, [str(tmp_path / "small.map"), "--cell-size", "0.1"], "small.map",
         "no valid configuration")


def test_map_errors_are_scenario_errors():
    with pytest.raises(MapError, match="unknown map format"):
        load_grid(MAPS / "office.pgm")
