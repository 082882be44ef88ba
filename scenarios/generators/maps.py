"""The ``map`` generator: a scenario on an occupancy-grid map (ROS ``map_server`` YAML or MovingAI ``.map``).

The map is read (:mod:`scenarios.maps.grid`, optionally cropped) and its blocked cells covered
by simple obstacle polygons (:mod:`scenarios.maps.cover`); the bounds are the map's extent or the
crop.  These depend on the map and the robot's width only, and are cached across seeds.

Start and goal come from the seed.  The free space of the robot's disc (radius width / 2) is
approximated conservatively on a lattice of points: a point is free when its clearance from the
blocked cells, less the most the covering can add to them, is at least the disc radius plus
half the lattice diagonal, so two neighbouring free points are joined by a free segment.  The
start is a random valid configuration (the judge's :class:`~scenarios.world.World`) with its
base in the largest lattice component that holds one; the goal is a random valid configuration
whose base (for a fixed base: whose tip) is, along the lattice, at least a third of the
component's extent (its bounding-box diagonal) away, else a sixth, else anywhere in the
component.  Both lie in one component, so the disc can travel from every start key point to the
matching goal key point.  ``provenance.map`` records the map files with their SHA-256 and the
reading parameters; ``provenance.start_goal`` the component's extent and the lattice distance.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..maps.cover import CoverOptions, cover_grid, default_tolerance
from ..maps.grid import MapError, OccupancyGrid, crop_grid, load_grid
from ..model import Scenario
from ..suites import SUITES_DIR
from ..world import World
from .common import _chain_name, _draft, _finish, _rnd, _sample_state, _setup

LATTICE_POINTS = 250_000  # at most about this many lattice points for the start/goal distances
FAR_FRACTIONS = (1 / 3, 1 / 6, 0.0)  # goal distance targets, as fractions of the component's extent, tried in turn
DEFAULT_MAP = SUITES_DIR / "maps" / "maze.yaml"  # the map of a generator call that names none
COMPONENTS_TRIED = 3  # the largest components tried for a valid start


@dataclass(frozen=True, eq=False)  # hashed by identity: the lattice cache keys on it
class PreparedMap:
    """A map read, cropped and covered: what every seed of a family on it shares."""

    grid: OccupancyGrid
    bounds: tuple[float, float, float, float]
    obstacles: tuple[np.ndarray, ...]
    tolerance: float
    provenance: dict


def _file_key(path: Path, src) -> tuple[str, int, int]:
    try:
        stat = path.stat()
    except OSError as exc:
        raise MapError(src, "", f"cannot read {path} ({exc.strerror})") from None
    return str(path.resolve()), stat.st_mtime_ns, stat.st_size


def prepare_map(path: str | os.PathLike, cell_size: float | None = None, crop=None, tolerance: float | None = None,
                width: float = 0.2) -> PreparedMap:
    """Read, crop and cover a map (cached by the file's path, modification time and size).

    Parameters
    ----------
    path : path-like
        The ROS YAML or MovingAI ``.map`` file.
    cell_size : float, optional
        Metres per cell of a MovingAI map (default 1.0).
    crop : (x0, y0, x1, y1), optional
        A box in map coordinates; default the whole map.
    tolerance : float, optional
        Simplification tolerance in map units (default :func:`~scenarios.maps.cover.default_tolerance`).
    width : float
        The robot's width, which bounds the default tolerance.

    Raises
    ------
    MapError
        Bad map file or crop.
    """
    path = Path(path)
    key = _file_key(path, path)
    crop_key = None if crop is None else tuple(float(v) for v in crop)
    return _prepare_cached(key, str(path), cell_size, crop_key, tolerance, float(width))


@lru_cache(maxsize=8)
def _prepare_cached(key, path: str, cell_size, crop, tolerance, width) -> PreparedMap:
    grid = load_grid(path, cell_size)
    if crop is not None:
        if len(crop) != 4:
            raise MapError(path, "crop", f"expected x0,y0,x1,y1, got {len(crop)} numbers")
        grid, box = crop_grid(grid, crop)
    else:
        box = grid.extent
    bounds = tuple(float(v) for v in _rnd(box))
    if tolerance is None:
        tolerance = default_tolerance(grid.resolution, width)
    elif isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)) or not 0 <= tolerance < math.inf:
        raise MapError(path, "tolerance", f"expected a number >= 0, got {tolerance!r}")
    obstacles = cover_grid(grid, bounds, CoverOptions(tolerance=float(tolerance)))
    provenance = {**grid.provenance, "bounds": list(bounds), "tolerance": float(tolerance),
                  "cells": list(grid.cells.shape)}
    return PreparedMap(grid, bounds, tuple(obstacles), float(tolerance), provenance)


@dataclass
class _Lattice:
    """Disc-free lattice points of a prepared map, their components and neighbour graph."""

    origin: np.ndarray  # world position of point (0, 0)
    step: float
    label: np.ndarray  # (h, w) component of each point, 0 = not free
    sizes: np.ndarray  # points per component (index = label)
    graph: object  # scipy csr adjacency of the free points (index = flat point index), edge length in map units

    def index(self, xy: np.ndarray) -> np.ndarray:
        """Flat index of the lattice point nearest each (N, 2) position, -1 off the lattice."""
        h, w = self.label.shape
        ij = np.floor((np.asarray(xy) - self.origin) / self.step + 0.5).astype(np.int64)
        inside = (ij[:, 0] >= 0) & (ij[:, 0] < w) & (ij[:, 1] >= 0) & (ij[:, 1] < h)
        return np.where(inside, ij[:, 1] * w + ij[:, 0], -1)

    def component_of(self, xy: np.ndarray) -> np.ndarray:
        idx = self.index(xy)
        return np.where(idx >= 0, self.label.ravel()[np.maximum(idx, 0)], 0)


@lru_cache(maxsize=8)
def _lattice(prepared: PreparedMap, radius: float) -> _Lattice:
    from scipy import ndimage
    from scipy.sparse import coo_matrix

    grid = prepared.grid
    res = grid.resolution
    x0, y0, x1, y1 = prepared.bounds
    h, w = grid.cells.shape
    k = max(1, math.ceil(math.sqrt(h * w / LATTICE_POINTS)))  # cells per lattice step
    step = k * res
    # distance from each cell centre to the nearest blocked cell's square (cell units), conservative
    blocked = grid.blocked
    centre_dist = ndimage.distance_transform_edt(~blocked) if blocked.any() else np.full(blocked.shape, np.inf)
    clearance = (centre_dist - math.sqrt(0.5)) * res - 2 * prepared.tolerance - 1e-3 * res - 4e-4
    need = radius + step * math.sqrt(0.5) + 1e-9
    cx = grid.origin[0] + (np.arange(w) + 0.5) * res
    cy = grid.origin[1] + (np.arange(h) + 0.5) * res
    sub = np.s_[k // 2::k, k // 2::k]
    px, py = cx[sub[1]], cy[sub[0]]
    wall = np.minimum.outer(np.minimum(py - y0, y1 - py), np.minimum(px - x0, x1 - px))
    free = (clearance[sub] >= need) & (wall >= need)
    label, count = ndimage.label(free, structure=np.ones((3, 3), dtype=int))
    sizes = np.bincount(label.ravel(), minlength=count + 1)
    sizes[0] = 0
    hh, ww = free.shape
    I, J = np.nonzero(free)
    rows, cols, lens = [], [], []
    for di, dj in ((0, 1), (1, 0), (1, 1), (1, -1)):  # each neighbour pair once; the matrix is made symmetric
        I2, J2 = I + di, J + dj
        ok = (I2 < hh) & (J2 >= 0) & (J2 < ww)
        ok[ok] = free[I2[ok], J2[ok]]
        rows.append(I[ok] * ww + J[ok])
        cols.append(I2[ok] * ww + J2[ok])
        lens.append(np.full(int(ok.sum()), step * math.hypot(di, dj)))
    r, c, d = np.concatenate(rows), np.concatenate(cols), np.concatenate(lens)
    graph = coo_matrix((np.r_[d, d], (np.r_[r, c], np.r_[c, r])), shape=(hh * ww, hh * ww)).tocsr()
    return _Lattice(np.array([px[0], py[0]]), step, label, sizes, graph)


def _distances(lattice: _Lattice, point: np.ndarray) -> np.ndarray:
    """Lattice path length from the point nearest ``point`` to every point (inf where unreachable)."""
    from scipy.sparse.csgraph import dijkstra

    return dijkstra(lattice.graph, indices=int(lattice.index(point[None])[0]))


def _safe_name(stem: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]", "_", stem).strip("._-") or "map"


def occupancy_map(seed: int, links: int = 4, width: float | None = None, base: str = "mobile", *,
                  map: str | None = None, cell_size: float | None = None,
                  crop: tuple[float, float, float, float] | None = None, tolerance: float | None = None,
                  link_length: float = 0.9, name: str | None = None,
                  tags: list[str] | None = None) -> Scenario:
    """A scenario on an occupancy-grid map, start and goal drawn from the seed (module docstring).

    Parameters
    ----------
    seed, links, width, base, link_length, name, tags
        The parameters every generator takes (:mod:`scenarios.generators`); the name defaults to
        ``map_<file stem>_<chain>_s<seed>``.
    map : str, optional
        The ROS ``map_server`` YAML or MovingAI ``.map`` file (a family file's relative path is
        resolved against the family file's folder); default :data:`DEFAULT_MAP`, the bundled maze.
    cell_size : float, optional
        Metres per cell of a MovingAI map (default 1.0).
    crop : (x0, y0, x1, y1), optional
        Use only this box of the map, in map coordinates; it is the scenario's bounds.
    tolerance : float, optional
        Simplification tolerance in map units (default: 0.75 cells, at most a quarter of the width).

    Returns
    -------
    Scenario

    Raises
    ------
    MapError
        A bad map file or crop, or no free component where the robot fits.

    Examples
    --------
    >>> from scenarios.suites import SUITES_DIR
    >>> s = occupancy_map(1000)
    >>> s.name, s.provenance["map"]["file"], s.bounds
    ('map_maze_4r_s1000', 'maze.yaml', (0.0, 0.0, 24.0, 24.0))
    """
    params, rng, robot = _setup(dict(locals()))
    map = str(DEFAULT_MAP) if map is None else map
    prepared = prepare_map(map, cell_size, crop, tolerance, robot.width)
    src = prepared.grid.source
    draft = _draft("draft", prepared.bounds, list(prepared.obstacles), robot)
    world = World(draft)
    lattice = _lattice(prepared, robot.radius)
    lead = 0 if base == "mobile" else -1  # the key point whose travel counts: base, or tip of a fixed arm
    order = np.argsort(-lattice.sizes, kind="stable")[:COMPONENTS_TRIED]
    order = order[lattice.sizes[order] > 0]
    if not len(order):
        raise MapError(src, "", f"no free component wide enough for the robot (width {robot.width:g})")
    for comp in order:
        ys, xs = np.nonzero(lattice.label == comp)
        pts = lattice.origin + np.c_[xs, ys] * lattice.step
        box = (*(pts.min(axis=0) - lattice.step / 2), *(pts.max(axis=0) + lattice.step / 2))
        extent = float(np.hypot(box[2] - box[0], box[3] - box[1]))
        start = _sample_state(rng, world, box, keep=lambda P, c=comp: (lattice.component_of(P[:, 0]) == c)
                              & (lattice.component_of(P[:, lead]) == c))
        if start is not None:
            break
    else:
        raise MapError(src, "", f"no valid configuration of the {robot.n_links}-link robot (links {link_length:g}, "
                       f"width {robot.width:g}) in the map's {len(order)} largest free components")
    dist = _distances(lattice, world.chain.keypoints(start)[0, lead])
    goal = None
    for fraction in FAR_FRACTIONS:
        target = fraction * extent

        def keep(P, c=comp, target=target):
            idx = lattice.index(P[:, lead])
            ok = (lattice.component_of(P[:, 0]) == c) & (idx >= 0)
            return ok & (dist[np.maximum(idx, 0)] >= max(target, 1e-9))

        goal_box = box if base == "mobile" else (start[0], start[1], start[0], start[1])
        goal = _sample_state(rng, world, goal_box, keep=keep)
        if goal is not None:
            break
    if goal is None:
        raise MapError(src, "", f"no second valid configuration of the robot in the free component of the start "
                       f"({extent:.3g} across)")
    far = float(dist[lattice.index(world.chain.keypoints(goal)[0, lead][None])[0]])
    stem = _safe_name(Path(map).stem)
    description = (f"{robot.n_links}-link chain on the map {Path(map).name}"
                   + (f" (crop {','.join(f'{v:g}' for v in prepared.bounds)})" if crop is not None else ""))
    scenario = _finish("map", seed, params, prepared.bounds, list(prepared.obstacles), robot, start, goal,
                       ["map"], description, name or f"map_{stem}_{_chain_name(robot.n_links)}_s{seed}", tags)
    scenario.provenance = {**scenario.provenance, "map": prepared.provenance,
                           "start_goal": {"extent": round(extent, 3), "lattice_distance": round(far, 3)}}
    return scenario


def check_map_params(params: dict) -> None:
    """Read and cover the map of a family's (resolved) parameters once, so that a bad map fails the
    family file rather than every seed; raises :class:`MapError`."""
    if params.get("map") is None:
        return
    width = params.get("width")
    if width is None:
        from .common import default_width

        width = default_width(None, params.get("link_length", 0.9))
    prepare_map(params["map"], params.get("cell_size"), params.get("crop"), params.get("tolerance"), width)


occupancy_map.path_params = ("map",)  # parameters naming files: a family file's relative paths resolve against it
occupancy_map.check_params = check_map_params

__all__ = ["occupancy_map", "prepare_map", "PreparedMap", "check_map_params"]
