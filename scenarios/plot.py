"""Drawing of scenarios, robots and paths with matplotlib (shared by every figure of the project).

Import cost matters for worker processes, so matplotlib is imported inside the functions.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from .io import atomic_write_bytes
from .model import Scenario
from .robot import PlanarChain

START_COLOR = "tab:green"
GOAL_COLOR = "tab:red"
OBSTACLE_COLOR = "0.35"


def new_axes(scenario: Scenario, width_in: float = 7.0):
    r"""A figure and axes sized to the scenario's bounds (Agg backend unless one is chosen).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from scenarios import load, suite_paths
    >>> s, folder = load(suite_paths("smoke")[2]), pathlib.Path(tempfile.mkdtemp())
    >>> fig, ax = new_axes(s)
    >>> draw_scenario(ax, s)
    >>> save_figure(fig, folder / "scene.png")
    >>> (folder / "scene.png").read_bytes()[:4]
    b'\x89PNG'
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    xmin, ymin, xmax, ymax = scenario.bounds
    aspect = (ymax - ymin) / (xmax - xmin)
    fig, ax = plt.subplots(figsize=(width_in, max(2.5, width_in * aspect) + 0.4))
    return fig, ax


def draw_scenario(ax, scenario: Scenario, title: bool = True, obstacle_alpha: float = 0.9,
                  obstacle_color: Any = OBSTACLE_COLOR) -> None:
    """Bounds, obstacles (in ``obstacle_color`` with ``obstacle_alpha``), start (green) and goal (red) robots.

    Examples
    --------
    >>> from scenarios import load, suite_paths
    >>> s = load(suite_paths("smoke")[2])
    >>> fig, ax = new_axes(s)
    >>> draw_scenario(ax, s, title=False)
    >>> len(ax.patches) >= 1 + len(s.obstacles)  # the bounds, then every obstacle
    True
    """
    from matplotlib.patches import Polygon as MplPolygon
    from matplotlib.patches import Rectangle

    xmin, ymin, xmax, ymax = scenario.bounds
    ax.add_patch(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False, lw=2, ec="k"))
    for poly in scenario.obstacles:
        ax.add_patch(MplPolygon(poly, closed=True, fc=obstacle_color, ec="k", lw=0.6,
                                alpha=obstacle_alpha))
    pad = 0.02 * max(xmax - xmin, ymax - ymin)
    ax.set_xlim(xmin - pad, xmax + pad)
    ax.set_ylim(ymin - pad, ymax + pad)
    ax.set_aspect("equal")
    chain = PlanarChain(scenario.robot)
    draw_robot(ax, chain, scenario.start, START_COLOR, label="start")
    draw_robot(ax, chain, scenario.goal, GOAL_COLOR, label="goal")
    if title:
        ax.set_title(scenario.name)


MAP_SHADES = (1.0, 0.0, 0.6)  # grey level of free, occupied and unknown cells under a map's obstacles
MAP_OBSTACLE_COLOR = "tab:orange"  # obstacles drawn over a map: translucent, so the cells show through


def draw_map(ax, grid, bounds) -> None:
    """An occupancy grid (:class:`~scenarios.maps.grid.OccupancyGrid`) as an image beneath the obstacles:
    free cells white, occupied black, unknown grey, clipped to ``bounds``.

    Examples
    --------
    >>> from scenarios.maps import OccupancyGrid
    >>> from scenarios import load, suite_paths
    >>> s = load(suite_paths("smoke")[2])
    >>> fig, ax = new_axes(s)
    >>> draw_map(ax, OccupancyGrid(np.array([[0, 1], [2, 0]], dtype=np.int8), 4.0, (0.0, 0.0)), s.bounds)
    >>> len(ax.images)
    1
    """
    from matplotlib.patches import Rectangle

    x0, y0, x1, y1 = grid.extent
    shade = np.asarray(MAP_SHADES)[grid.cells]
    image = ax.imshow(shade, cmap="gray", vmin=0.0, vmax=1.0, origin="lower", extent=(x0, x1, y0, y1),
                      interpolation="nearest", zorder=0)
    xmin, ymin, xmax, ymax = bounds
    image.set_clip_path(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, transform=ax.transData))


def draw_scene(ax, scenario: Scenario, scenario_path=None, map_path=None, title: bool = True) -> str:
    """:func:`draw_scenario`, over the map's image for a scenario made from a map (or given ``map_path``):
    the obstacles translucent then, so that the cells they cover show through.

    Returns
    -------
    str
        Empty, or why a map scenario was drawn without its map (:func:`find_map_grid`).

    Examples
    --------
    >>> from scenarios import load, suite_paths
    >>> s = load(suite_paths("smoke")[2])
    >>> fig, ax = new_axes(s)
    >>> draw_scene(ax, s), len(ax.images)  # not a map scenario: no image, nothing to say
    ('', 0)
    """
    grid, note = None, ""
    if scenario.provenance.get("generator") == "map" or map_path:
        grid, note = find_map_grid(scenario, scenario_path, map_path)
    if grid is None:
        draw_scenario(ax, scenario, title=title)
    else:
        draw_map(ax, grid, scenario.bounds)
        draw_scenario(ax, scenario, title=title, obstacle_alpha=0.45, obstacle_color=MAP_OBSTACLE_COLOR)
    return note


def find_map_grid(scenario: Scenario, scenario_path=None, map_path=None):
    """The occupancy grid a map scenario was made from, cropped as it was, and a note on failure.

    Looked for at ``map_path`` if given, else at the map path of its provenance (as given, and
    beside the scenario file), then by file name beside the scenario and in the bundled suites;
    a file is taken only if its SHA-256 is the one the provenance records.

    Returns
    -------
    (OccupancyGrid or None, str)
        The grid (None if not found) and what was wrong.
    """
    from pathlib import Path

    from .maps.grid import MapError, crop_grid, load_grid, sha256_of
    from .suites import SUITES_DIR

    prov = scenario.provenance
    params, info = prov.get("params", {}), prov.get("map", {})
    given, name = params.get("map"), info.get("file")
    here = Path(scenario_path).parent if scenario_path else Path(".")
    if map_path:
        candidates = [Path(map_path)]
    else:
        candidates = [Path(given), here / given] if isinstance(given, str) else []
        if isinstance(name, str):
            candidates += [here / name, *sorted(SUITES_DIR.glob(f"*/{name}"))]
    for path in candidates:
        if not path.is_file():
            continue
        if info.get("sha256") and sha256_of(path) != info["sha256"]:
            if map_path:
                return None, f"{path}: not the map file of the scenario (SHA-256 differs)"
            continue
        try:
            grid = load_grid(path, params.get("cell_size"))
            if params.get("crop") is not None:
                grid = crop_grid(grid, params["crop"])[0]
        except MapError as exc:
            return None, str(exc)
        return grid, ""
    return None, f"map file {given or name} not found (use --map)"


def draw_robot(ax, chain: PlanarChain, q, color: Any, alpha: float = 1.0, label: str | None = None,
               lw_scale: float = 1.0) -> None:
    """One robot state: links as thick lines of the true width (in data units), joints as dots.

    Examples
    --------
    >>> from scenarios import load, suite_paths
    >>> s = load(suite_paths("smoke")[2])
    >>> from scenarios import PlanarChain
    >>> fig, ax = new_axes(s)
    >>> draw_robot(ax, PlanarChain(s.robot), s.start, "tab:green", label="start")
    >>> [line.get_label() for line in ax.lines][:1]
    ['start']
    """
    P = chain.keypoints(q)[0]
    width_pts = _data_to_points(ax, chain.robot.width) * lw_scale
    ax.plot(P[:, 0], P[:, 1], "-", color=color, lw=max(width_pts, 1.0), alpha=alpha * 0.6, solid_capstyle="round",
            label=label)
    ax.plot(P[:, 0], P[:, 1], "o", color=color, ms=2.5, alpha=alpha)
    ax.plot(P[0, 0], P[0, 1], "s", color=color, ms=4, alpha=alpha)


def draw_path(ax, scenario: Scenario, waypoints, poses: int = 6, keypoint_trails: bool = True, color="tab:blue",
              cmap: str = "viridis", label_trails: bool = False) -> None:
    """Trails of every key point along the densely interpolated path (one colour per key point,
    labelled "key point k" with ``label_trails``), plus ``poses`` robot poses along it.

    Examples
    --------
    >>> from scenarios import load, suite_paths
    >>> s = load(suite_paths("smoke")[2])
    >>> fig, ax = new_axes(s)
    >>> draw_path(ax, s, [s.start, s.goal], poses=2)  # an illustration: the straight path need not be valid
    >>> len(ax.lines) > 2  # key-point trails and poses
    True
    """
    import matplotlib.pyplot as plt

    W = np.atleast_2d(np.asarray(waypoints, dtype=float))
    if W.size == 0:
        return
    chain = PlanarChain(scenario.robot)
    dense = chain.densify(W)
    P = chain.keypoints(dense)
    if keypoint_trails:
        colors = plt.get_cmap(cmap)
        for k in range(P.shape[1]):
            ax.plot(P[:, k, 0], P[:, k, 1], "-", lw=1.2, color=colors(0.05 + 0.9 * k / max(1, P.shape[1] - 1)),
                    alpha=0.9, label=f"key point {k}" if label_trails else None)
    for i in np.linspace(0, len(dense) - 1, poses + 2)[1:-1].astype(int):
        draw_robot(ax, chain, dense[i], color, alpha=0.35)


def animate_path(scenario: Scenario, waypoints, out, frames: int = 80, fps: int = 15) -> None:
    """A GIF of the robot moving along the densely interpolated path (Pillow writer), written atomically.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from scenarios import load, suite_paths
    >>> s, folder = load(suite_paths("smoke")[2]), pathlib.Path(tempfile.mkdtemp())
    >>> animate_path(s, [s.start, s.goal], folder / "path.gif", frames=3)
    >>> (folder / "path.gif").read_bytes()[:6]
    b'GIF89a'
    """
    import os
    import tempfile

    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    W = np.atleast_2d(np.asarray(waypoints, dtype=float))
    if W.size == 0:
        raise ValueError("no waypoints to animate")
    chain = PlanarChain(scenario.robot)
    dense = chain.densify(W)
    idx = np.unique(np.linspace(0, len(dense) - 1, min(frames, len(dense))).astype(int))
    P = chain.keypoints(dense[idx])
    fig, ax = new_axes(scenario, width_in=6.0)
    draw_scenario(ax, scenario, title=False)
    draw_path(ax, scenario, W, poses=0)
    (line,) = ax.plot([], [], "-o", color="tab:blue", lw=3, ms=3, solid_capstyle="round")

    def update(i):
        line.set_data(P[i, :, 0], P[i, :, 1])
        return (line,)

    anim = FuncAnimation(fig, update, frames=len(idx), blit=True)
    fd, tmp = tempfile.mkstemp(suffix=".gif")  # the writer wants a file name
    os.close(fd)
    try:
        anim.save(tmp, writer=PillowWriter(fps=fps))
        with open(tmp, "rb") as fh:
            atomic_write_bytes(out, fh.read())
    finally:
        plt.close(fig)
        os.unlink(tmp)


def _data_to_points(ax, length: float) -> float:
    fig = ax.figure
    x0, x1 = ax.get_xlim()
    if x1 - x0 <= 1.0 + 1e-9 and x0 == 0.0:  # limits not set yet: assume a typical scene
        return 3.0
    bbox = ax.get_window_extent().transformed(fig.dpi_scale_trans.inverted())
    return length / (x1 - x0) * bbox.width * 72.0


def save_figure(fig, path, dpi: int = 130) -> None:
    """Save a figure atomically (PNG by the file's suffix).

    Examples
    --------
    >>> import matplotlib.pyplot as plt, pathlib, tempfile
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> save_figure(plt.figure(figsize=(1, 1)), folder / "empty.png")
    >>> sorted(p.name for p in folder.iterdir())  # written atomically: no temp file is left
    ['empty.png']
    """
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, bbox_inches="tight", format=str(path).rsplit(".", 1)[-1] if "." in str(path) else "png")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
