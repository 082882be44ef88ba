#!/usr/bin/env python
"""Draw the bundled maps suite (scenarios/suites/maps/) in code: an office, a warehouse and a maze.

    python tools/make_maps.py           # write every map (ROS YAML + PGM and MovingAI .map) and family file
    python tools/make_maps.py --check   # exit 1 when a committed file differs from what this script draws
    python tools/make_maps.py --big FILE.yaml   # also write a 1000 x 1700 cell office map (for timing imports)
    python tools/make_maps.py --big-maze FILE.yaml   # and a 1000 x 1700 cell maze

The maps are the project's own drawings (no third-party files).  Every map is a grid of 0.1 m
cells with its origin at (0, 0), saved twice, as a ROS ``map_server`` map (``<name>.yaml`` and
``<name>.pgm``) and as a MovingAI map (``<name>.map``, cell size 0.1), which read back as the
same cells.  Unknown cells (grey) surround the office, as in a map built by SLAM.  Each map has
a family file of 100 seeds from 1000 on, a 4R chain of 0.9 m links and width 0.2 m.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from scenarios.maps.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid, save_movingai, save_ros
from scenarios.suites import SUITES_DIR

RES = 0.1  # metres per cell
OUT = SUITES_DIR / "maps"
ROBOT = {"links": 4, "width": 0.2, "link_length": 0.9}


class Canvas:
    """A grid of free cells to draw walls on, in metres (y up)."""

    def __init__(self, width_m: float, height_m: float, res: float = RES):
        self.res = res
        self.cells = np.full((round(height_m / res), round(width_m / res)), FREE, dtype=np.int8)

    def _slice(self, x0, y0, x1, y1):
        r = self.res
        return np.s_[round(y0 / r):round(y1 / r), round(x0 / r):round(x1 / r)]

    def fill(self, x0, y0, x1, y1, state=OCCUPIED):
        self.cells[self._slice(x0, y0, x1, y1)] = state

    def clear(self, x0, y0, x1, y1):
        self.fill(x0, y0, x1, y1, FREE)

    def grid(self) -> OccupancyGrid:
        return OccupancyGrid(self.cells.copy(), self.res, (0.0, 0.0))


def office(rooms_per_side: int = 4, room_w: float = 6.0, room_d: float = 6.0, corridor: float = 2.6,
           wall: float = 0.2, door: float = 1.0, unknown_band: float = 0.6) -> OccupancyGrid:
    """Offices with doors: a row of rooms above and below a corridor, a desk and a cabinet in each room,
    doors of ``door`` metres into the corridor, unknown space around the building."""
    b = unknown_band
    width = 2 * b + rooms_per_side * room_w + wall
    height = 2 * b + 2 * room_d + corridor + 3 * wall
    c = Canvas(width, height)
    c.fill(0, 0, width, height, UNKNOWN)
    c.clear(b, b, width - b, height - b)
    x0, y0, x1, y1 = b, b, width - b, height - b
    for (ax, ay, bx, by) in ((x0, y0, x1, y0 + wall), (x0, y1 - wall, x1, y1), (x0, y0, x0 + wall, y1),
                             (x1 - wall, y0, x1, y1)):
        c.fill(ax, ay, bx, by)
    corridor_lo = y0 + wall + room_d  # the corridor's lower wall starts here
    corridor_hi = corridor_lo + wall + corridor
    c.fill(x0, corridor_lo, x1, corridor_lo + wall)
    c.fill(x0, corridor_hi, x1, corridor_hi + wall)
    rng = np.random.default_rng(7)
    for k in range(rooms_per_side):
        rx = x0 + k * room_w
        if k:
            c.fill(rx, y0, rx + wall, corridor_lo + wall)
            c.fill(rx, corridor_hi, rx + wall, y1)
        for lower in (True, False):
            dx = rx + wall + 0.6 + rng.uniform(0, room_w - door - 1.6)
            wy = corridor_lo if lower else corridor_hi
            c.clear(dx, wy, dx + door, wy + wall)
            ry0 = y0 + wall if lower else corridor_hi + wall
            # a desk against the outer wall and a cabinet in a corner
            desk_x = rx + wall + rng.uniform(0.8, room_w - 2.6)
            desk_y = ry0 if lower else ry0 + room_d - 0.8
            c.fill(desk_x, desk_y, desk_x + 1.6, desk_y + 0.8)
            cab_x = rx + wall if rng.random() < 0.5 else rx + room_w - 0.6
            cab_y = ry0 + room_d / 2 - 0.5
            c.fill(cab_x, cab_y, cab_x + 0.6, cab_y + 1.0)
    return c.grid()


def warehouse() -> OccupancyGrid:
    """A warehouse with shelves: four rows of racks with cross aisles, pallets in the open loading area."""
    c = Canvas(30.0, 20.0)
    wall = 0.2
    c.fill(0, 0, 30, wall)
    c.fill(0, 20 - wall, 30, 20)
    c.fill(0, 0, wall, 20)
    c.fill(30 - wall, 0, 30, 20)
    for row in range(4):  # racks 1.0 m deep, aisles 2.4 m
        y = 2.4 + row * 3.4
        for x0, x1 in ((8.0, 17.0), (19.6, 28.0)):
            c.fill(x0, y, x1, y + 1.0)
    c.fill(19.6, 16.0, 28.0, 17.0)
    rng = np.random.default_rng(11)
    for _ in range(6):  # pallets in the loading area
        x, y = rng.uniform(1.2, 5.0), rng.uniform(1.2, 17.5)
        c.fill(round(x, 1), round(y, 1), round(x, 1) + 1.2, round(y, 1) + 1.0)
    c.fill(26.0, 0.2, 29.8, 1.4)  # an office block in a corner
    return c.grid()


def maze(n: int = 8, cell: float = 3.0, wall: float = 0.2, seed: int = 5, cols: int | None = None,
         res: float = RES) -> OccupancyGrid:
    """A maze of ``n`` rows by ``cols`` (default ``n``) columns of cells of ``cell`` metres (walls ``wall``
    thick, grid cells of ``res`` metres), carved by a seeded depth-first search, with a few extra openings
    so that it has loops."""
    cols = n if cols is None else cols
    width, height = cols * cell, n * cell
    c = Canvas(width, height, res)
    c.fill(0, 0, width, height)
    rng = np.random.default_rng(seed)
    for i in range(n):
        for j in range(cols):
            c.clear(j * cell + wall / 2, i * cell + wall / 2, (j + 1) * cell - wall / 2, (i + 1) * cell - wall / 2)
    c.fill(0, 0, width, wall / 2)
    seen = np.zeros((n, cols), dtype=bool)
    stack = [(0, 0)]
    seen[0, 0] = True

    def open_between(a, b):
        (i, j), (k, m) = a, b
        lo_i, lo_j = min(i, k), min(j, m)
        if i == k:  # horizontal neighbours: clear the wall at x = (lo_j + 1) * cell
            x = (lo_j + 1) * cell
            c.clear(x - wall / 2, i * cell + wall / 2, x + wall / 2, (i + 1) * cell - wall / 2)
        else:
            y = (lo_i + 1) * cell
            c.clear(j * cell + wall / 2, y - wall / 2, (j + 1) * cell - wall / 2, y + wall / 2)

    while stack:
        i, j = stack[-1]
        options = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                   if 0 <= i + di < n and 0 <= j + dj < cols and not seen[i + di, j + dj]]
        if not options:
            stack.pop()
            continue
        nxt = options[int(rng.integers(len(options)))]
        open_between((i, j), nxt)
        seen[nxt] = True
        stack.append(nxt)
    longest = max(n, cols)  # a square maze draws each extra opening from the same ranges as before
    for _ in range(n):  # loops
        a, b = int(rng.integers(longest)), int(rng.integers(longest - 1))
        if rng.random() < 0.5:
            if a < n and b < cols - 1:
                open_between((a, b), (a, b + 1))
        elif b < n - 1 and a < cols:
            open_between((b, a), (b + 1, a))
    return c.grid()


def big_office() -> OccupancyGrid:
    """A 1000 x 1700 cell office floor (0.05 m cells): the import-timing map, not bundled."""
    grid = office(rooms_per_side=14, room_w=6.0, room_d=21.0, corridor=3.4)
    cells = np.repeat(np.repeat(grid.cells, 2, axis=0), 2, axis=1)  # 0.1 m -> 0.05 m cells
    out = np.full((1000, 1700), UNKNOWN, dtype=np.int8)
    h, w = min(1000, cells.shape[0]), min(1700, cells.shape[1])
    out[:h, :w] = cells[:h, :w]
    rng = np.random.default_rng(3)
    noise = rng.random(out.shape) < 0.002  # sensor speckle: isolated occupied cells in free space
    out[noise & (out == FREE)] = OCCUPIED
    return OccupancyGrid(out, 0.05, (0.0, 0.0))


def big_maze() -> OccupancyGrid:
    """A 1000 x 1700 cell maze (0.05 m cells, 10 x 17 maze cells of 5 m): a second import-timing map, not
    bundled."""
    return maze(n=10, cols=17, cell=5.0, seed=9, res=0.05)


MAPS = {
    "office": (office, "offices with doors: eight rooms off a corridor, 1 m doors, desks and cabinets, "
               "unknown space around"),
    "warehouse": (warehouse, "a warehouse with shelves: rows of racks, 2.4 m aisles, pallets in the loading area"),
    "maze": (maze, "a maze of 8 x 8 cells of 3 m, with loops"),
}
FAMILY_FORMAT = {"office": "yaml", "warehouse": "yaml", "maze": "map"}  # which of the two files each family reads


def write_all(folder: Path) -> list[Path]:
    """Every map file and family file into ``folder``; returns the files written."""
    written = []
    for name, (draw, description) in MAPS.items():
        grid = draw()
        save_ros(grid, folder / f"{name}.yaml")
        save_movingai(grid, folder / f"{name}.map")
        written += [folder / f"{name}.yaml", folder / f"{name}.pgm", folder / f"{name}.map"]
        suffix = FAMILY_FORMAT[name]
        params = {"map": f"{name}.{suffix}", **ROBOT}
        if suffix == "map":
            params["cell_size"] = RES
        family = {"format": "wsplan-family/1", "name": f"map_{name}_4r", "generator": "map", "params": params,
                  "seeds": {"first": 1000, "count": 100}, "tags": ["map"],
                  "description": f"4R arm, mobile base, on the {name} map ({suffix} file): {description}"}
        path = folder / f"map_{name}_4r.family.json"
        path.write_text(json.dumps(family, indent=1) + "\n")
        written.append(path)
    return written


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the committed files instead of writing")
    parser.add_argument("--big", metavar="FILE.yaml", help="also write the 1000 x 1700 cell office timing map")
    parser.add_argument("--big-maze", metavar="FILE.yaml", help="also write the 1000 x 1700 cell maze timing map")
    args = parser.parse_args(argv)
    for path, draw in ((args.big, big_office), (args.big_maze, big_maze)):
        if path:
            save_ros(draw(), path)
            print(f"wrote {path}")
    if args.check:
        with tempfile.TemporaryDirectory() as tmp:
            fresh = write_all(Path(tmp))
            stale = [p.name for p in fresh if not (OUT / p.name).is_file()
                     or (OUT / p.name).read_bytes() != p.read_bytes()]
        print("maps suite up to date" if not stale else f"differs: {', '.join(stale)}")
        return 1 if stale else 0
    OUT.mkdir(parents=True, exist_ok=True)
    for p in write_all(OUT):
        print(f"wrote {p.relative_to(SUITES_DIR.parent.parent)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
