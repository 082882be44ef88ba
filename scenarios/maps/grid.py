"""Occupancy grids read from map files: ROS ``map_server`` YAML + image, and MovingAI ``.map`` text grids.

Both readers return an :class:`OccupancyGrid`: a cell state per cell (free, occupied, unknown) with
row 0 at the *bottom* (y grows upward, as in the scenario), the cell size and the world position of
the lower-left corner of cell (0, 0), and a ``provenance`` record naming the files and their SHA-256.

ROS ``map_server`` (the YAML fields as its documentation defines them):

* ``image`` (required): PGM or PNG file, relative to the YAML file's folder; its top row is the
  map's top.  Colour pixels are averaged over their channels.
* ``resolution`` (required): metres per cell.
* ``origin``: ``[x, y, yaw]`` of the lower-left pixel (default ``[0, 0, 0]``); a yaw other than 0
  is refused rather than silently ignored.
* ``negate`` (default 0): swap the white = free / black = occupied semantics.
* ``occupied_thresh`` (default 0.65), ``free_thresh`` (default 0.196): both in [0, 1].
* ``mode`` (default ``trinary``): with ``p = (255 - x) / 255`` (``x / 255`` when negated), in
  ``trinary`` and ``scale`` a cell is occupied if ``p > occupied_thresh``, free if
  ``p < free_thresh``, else unknown; ``scale`` also makes every pixel that is not fully opaque
  unknown, while ``trinary`` averages the alpha channel in with the colour (as map_server does).
  In ``raw`` the pixel value is the occupancy in percent: 0..100 compared with the thresholds as
  ``x / 100``, any other value (255 = -1) unknown; ``negate`` does not apply.

MovingAI ``.map``: the header ``type octile``, ``height H``, ``width W``, ``map``, then H rows of W
characters, row 0 the top; ``.``, ``G`` and ``S`` are free, every other character an obstacle.
The cell size is given by the caller (``cell_size``), the origin is (0, 0).

Every problem is a :class:`MapError` (a :class:`~scenarios.model.ScenarioError`) naming the file
and the field or line, so the command line prints one line and exits with status 2.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..model import ScenarioError

FREE, OCCUPIED, UNKNOWN = 0, 1, 2  # cell states
ROS_DEFAULTS = {"origin": [0.0, 0.0, 0.0], "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196,
                "mode": "trinary"}
ROS_MODES = ("trinary", "scale", "raw")
ROS_FIELDS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode")
MOVINGAI_FREE = ".GS"
MAP_SUFFIXES = (".yaml", ".yml", ".map")


class MapError(ScenarioError):
    """A map file is missing, unreadable or describes no usable grid: ``"<file>: <field>: <problem>"``."""


@dataclass
class OccupancyGrid:
    """Cell states of a map, row 0 at the bottom, with the cells' placement in the world.

    ``cells[i, j]`` is the cell whose square is ``[x0 + j * res, x0 + (j + 1) * res] x
    [y0 + i * res, y0 + (i + 1) * res]`` with ``(x0, y0) = origin``.
    """

    cells: np.ndarray  # (H, W) int8 of FREE / OCCUPIED / UNKNOWN, row 0 at the bottom
    resolution: float  # map units (metres) per cell
    origin: tuple[float, float]  # lower-left corner of cell (0, 0)
    provenance: dict[str, Any] = field(default_factory=dict)  # files, SHA-256 and reading parameters
    source: str = ""  # the map file, for messages

    @property
    def blocked(self) -> np.ndarray:
        """Cells that are not free (occupied or unknown): what the obstacles must cover."""
        return self.cells != FREE

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the whole grid."""
        h, w = self.cells.shape
        x0, y0 = self.origin
        return (x0, y0, x0 + w * self.resolution, y0 + h * self.resolution)

    def cell_edges(self) -> tuple[np.ndarray, np.ndarray]:
        """World x of the W + 1 column edges and y of the H + 1 row edges (the cells' squares)."""
        h, w = self.cells.shape
        x0, y0 = self.origin
        return x0 + np.arange(w + 1) * self.resolution, y0 + np.arange(h + 1) * self.resolution


def sha256_of(path: Path) -> str:
    """SHA-256 hex digest of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _read_bytes(path: Path, src, fld: str = "") -> bytes:
    try:
        return path.read_bytes()
    except OSError as exc:
        raise MapError(src, fld, f"cannot read {path} ({exc.strerror})") from None


def load_grid(path: str | os.PathLike, cell_size: float | None = None) -> OccupancyGrid:
    """Read a ROS ``map_server`` YAML (``.yaml``/``.yml``) or a MovingAI ``.map`` file.

    Parameters
    ----------
    path : path-like
        The map file; the suffix decides the reader.
    cell_size : float, optional
        Map units per cell of a MovingAI map (default 1.0); a ROS map has its own ``resolution``
        and refuses this option.

    Returns
    -------
    OccupancyGrid

    Raises
    ------
    MapError
        For any problem, naming the file and field.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in MAP_SUFFIXES:
        raise MapError(path, "", f"unknown map format {suffix or '(no suffix)'!r}: expected a ROS map_server "
                       "YAML (.yaml, .yml) or a MovingAI .map file")
    if suffix == ".map":
        size = 1.0 if cell_size is None else cell_size
        if isinstance(size, bool) or not isinstance(size, (int, float)) or not math.isfinite(size) or size <= 0:
            raise MapError(path, "cell_size", f"expected a positive number, got {cell_size!r}")
        return read_movingai(path, float(size))
    if cell_size is not None:
        raise MapError(path, "cell_size", "a ROS map has its own resolution; cell_size is for MovingAI maps")
    return read_ros(path)


# ----------------------------------------------------------------------------- ROS map_server


def _yaml_number(data: dict, key: str, src) -> float:
    value = data.get(key, ROS_DEFAULTS.get(key))
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MapError(src, key, f"expected a number, got {value!r}")
    return float(value)


def read_ros(path: str | os.PathLike) -> OccupancyGrid:
    r"""Read a ROS ``map_server`` map (YAML and its image) into an :class:`OccupancyGrid`.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from PIL import Image
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> Image.fromarray(np.array([[0, 255], [205, 255]], dtype=np.uint8)).save(folder / "m.pgm")
    >>> _ = (folder / "m.yaml").write_text("image: m.pgm\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\n")
    >>> grid = read_ros(folder / "m.yaml")
    >>> grid.cells.tolist(), grid.extent  # row 0 is the image's bottom row: unknown (205), free
    ([[2, 0], [1, 0]], (1.0, 2.0, 2.0, 3.0))
    """
    import yaml

    path = Path(path)
    raw = _read_bytes(path, path)
    try:
        data = yaml.safe_load(raw.decode("utf-8"))
    except (UnicodeDecodeError, yaml.YAMLError) as exc:
        raise MapError(path, "", f"not a YAML file ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict):
        raise MapError(path, "", "expected a YAML mapping with image, resolution, origin, ...")
    for key in ("image", "resolution"):
        if key not in data:
            raise MapError(path, key, "missing (a map_server YAML needs image and resolution)")
    image = data["image"]
    if not isinstance(image, str) or not image:
        raise MapError(path, "image", f"expected a file name, got {image!r}")
    resolution = _yaml_number(data, "resolution", path)
    if resolution <= 0:
        raise MapError(path, "resolution", f"must be positive, got {resolution}")
    origin = data.get("origin", ROS_DEFAULTS["origin"])
    if (not isinstance(origin, list) or len(origin) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in origin)):
        raise MapError(path, "origin", f"expected [x, y, yaw], got {origin!r}")
    if origin[2] != 0:
        raise MapError(path, "origin", f"a rotated map (yaw {origin[2]}) is not supported: use yaw 0")
    negate = data.get("negate", ROS_DEFAULTS["negate"])
    if negate not in (0, 1):  # also True/False
        raise MapError(path, "negate", f"expected 0 or 1, got {negate!r}")
    thresholds = {}
    for key in ("occupied_thresh", "free_thresh"):
        thresholds[key] = _yaml_number(data, key, path)
        if not 0.0 <= thresholds[key] <= 1.0:
            raise MapError(path, key, f"must lie in [0, 1], got {thresholds[key]}")
    if thresholds["free_thresh"] > thresholds["occupied_thresh"]:
        raise MapError(path, "free_thresh", f"{thresholds['free_thresh']} exceeds occupied_thresh "
                       f"{thresholds['occupied_thresh']}")
    mode = data.get("mode", ROS_DEFAULTS["mode"])
    if mode not in ROS_MODES:
        raise MapError(path, "mode", f"expected one of {', '.join(ROS_MODES)}, got {mode!r}")
    image_path = path.parent / image
    pixels, alpha = _read_image(image_path, path, mode)
    cells = classify_ros(pixels, alpha, bool(negate), thresholds["occupied_thresh"], thresholds["free_thresh"], mode)
    provenance = {"format": "ros_map_server", "file": path.name, "sha256": hashlib.sha256(raw).hexdigest(),
                  "image": image, "image_sha256": sha256_of(image_path), "resolution": resolution,
                  "origin": [float(v) for v in origin], "negate": int(negate), **thresholds, "mode": mode}
    return OccupancyGrid(cells[::-1].copy(), resolution, (float(origin[0]), float(origin[1])), provenance, str(path))


def _read_image(image_path: Path, src, mode: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Grey values (H, W) float in 0..255, image row 0 at the top, and the alpha channel if any.

    In trinary mode alpha is averaged in with the colour channels (map_server's rule), so it is
    folded into the grey value and not returned.
    """
    from PIL import Image, UnidentifiedImageError

    data = _read_bytes(image_path, src, "image")
    import io

    try:
        with Image.open(io.BytesIO(data)) as img:
            img.load()
            if img.mode == "P":
                img = img.convert("RGBA" if "transparency" in img.info else "RGB")
            elif img.mode == "1":
                img = img.convert("L")
            if img.mode not in ("L", "LA", "RGB", "RGBA"):
                raise MapError(src, "image", f"{image_path.name}: unsupported pixel format {img.mode} "
                               "(expected 8-bit grey or colour)")
            has_alpha = img.mode in ("LA", "RGBA")
            arr = np.asarray(img, dtype=np.float64)
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        if isinstance(exc, MapError):
            raise
        raise MapError(src, "image", f"{image_path.name}: not a readable image ({exc})") from None
    if arr.ndim == 2:
        return arr, None
    if not has_alpha:
        return arr.mean(axis=2), None
    if mode == "trinary":  # alpha averaged in as opacity (255 = opaque)
        return arr.mean(axis=2), None
    return arr[..., :-1].mean(axis=2), arr[..., -1]


def classify_ros(pixels: np.ndarray, alpha: np.ndarray | None, negate: bool, occupied_thresh: float,
                 free_thresh: float, mode: str) -> np.ndarray:
    """Cell states of map_server's rules (module docstring) for grey values (row 0 = image top).

    Examples
    --------
    >>> px = np.array([[0.0, 100.0, 254.0, 255.0]])
    >>> classify_ros(px, None, False, 0.65, 0.196, "trinary").tolist()
    [[1, 2, 0, 0]]
    >>> classify_ros(px, None, True, 0.65, 0.196, "trinary").tolist()
    [[0, 2, 1, 1]]
    >>> classify_ros(np.array([[0.0, 19.0, 50.0, 100.0, 255.0]]), None, False, 0.65, 0.196, "raw").tolist()
    [[0, 0, 2, 1, 2]]
    """
    if mode == "raw":
        value = np.rint(pixels)
        p = value / 100.0
        cells = np.where(p > occupied_thresh, OCCUPIED, np.where(p < free_thresh, FREE, UNKNOWN))
        cells[value > 100] = UNKNOWN
        return cells.astype(np.int8)
    p = pixels / 255.0 if negate else (255.0 - pixels) / 255.0
    cells = np.where(p > occupied_thresh, OCCUPIED, np.where(p < free_thresh, FREE, UNKNOWN))
    if mode == "scale" and alpha is not None:
        cells[alpha < 255] = UNKNOWN
    return cells.astype(np.int8)


# ----------------------------------------------------------------------------- MovingAI


def read_movingai(path: str | os.PathLike, cell_size: float = 1.0) -> OccupancyGrid:
    r"""Read a MovingAI ``.map`` grid into an :class:`OccupancyGrid` (origin (0, 0)).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "tiny.map"
    >>> _ = f.write_text("type octile\nheight 2\nwidth 3\nmap\n.@G\nTS.\n")
    >>> grid = read_movingai(f, cell_size=2.0)
    >>> grid.cells.tolist(), grid.extent  # row 0 is the file's last row
    ([[1, 0, 0], [0, 1, 0]], (0.0, 0.0, 6.0, 4.0))
    """
    path = Path(path)
    raw = _read_bytes(path, path)
    try:
        lines = raw.decode("ascii").splitlines()
    except UnicodeDecodeError as exc:
        raise MapError(path, "", f"not an ASCII .map file (byte {exc.start})") from None
    header: dict[str, str] = {}
    body_at = None
    for number, line in enumerate(lines, 1):
        words = line.split()
        if not words:
            continue
        if words[0] == "map" and len(words) == 1:
            body_at = number
            break
        if len(words) != 2 or words[0] not in ("type", "height", "width"):
            raise MapError(path, f"line {number}", f"expected 'type octile', 'height H', 'width W' or 'map', got "
                           f"{line.strip()[:40]!r}")
        header[words[0]] = words[1]
    if body_at is None:
        raise MapError(path, "map", "missing the 'map' line before the grid")
    size = {}
    for key in ("height", "width"):
        text = header.get(key)
        if text is None:
            raise MapError(path, key, "missing")
        if not text.isdigit() or int(text) < 1:
            raise MapError(path, key, f"expected a positive integer, got {text!r}")
        size[key] = int(text)
    h, w = size["height"], size["width"]
    rows = lines[body_at:]
    while rows and not rows[-1].strip():
        rows.pop()
    if len(rows) != h:
        raise MapError(path, "height", f"{h} in the header, but the grid has {len(rows)} rows")
    for i, row in enumerate(rows):
        if len(row) != w:
            raise MapError(path, f"line {body_at + 1 + i}", f"row {i} has {len(row)} cells, width is {w}")
    chars = np.frombuffer("".join(rows).encode("ascii"), dtype=np.uint8).reshape(h, w)
    free = np.isin(chars, np.frombuffer(MOVINGAI_FREE.encode("ascii"), dtype=np.uint8))
    cells = np.where(free, FREE, OCCUPIED).astype(np.int8)
    provenance = {"format": "movingai", "file": path.name, "sha256": hashlib.sha256(raw).hexdigest(),
                  "type": header.get("type", ""), "cell_size": float(cell_size)}
    return OccupancyGrid(cells[::-1].copy(), float(cell_size), (0.0, 0.0), provenance, str(path))


# ----------------------------------------------------------------------------- writing

ROS_PIXELS = {FREE: 254, OCCUPIED: 0, UNKNOWN: 205}  # what map_server's map_saver writes
MOVINGAI_CHARS = {FREE: ".", OCCUPIED: "@", UNKNOWN: "O"}


def save_ros(grid: OccupancyGrid, yaml_path: str | os.PathLike, image_name: str | None = None) -> None:
    """Write a grid as a ROS ``map_server`` map: a trinary PGM (254 free, 0 occupied, 205 unknown) and its
    YAML (default thresholds), both atomically; the image is named after the YAML unless given.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "m.yaml"
    >>> grid = OccupancyGrid(np.array([[0, 1], [2, 0]], dtype=np.int8), 0.25, (-1.0, 0.5))
    >>> save_ros(grid, f)
    >>> back = read_ros(f)
    >>> back.cells.tolist(), back.resolution, back.origin
    ([[0, 1], [2, 0]], 0.25, (-1.0, 0.5))
    """
    import io as _io

    from PIL import Image

    from ..io import atomic_write_bytes, atomic_write_text

    yaml_path = Path(yaml_path)
    image_name = image_name or yaml_path.with_suffix(".pgm").name
    pixels = np.vectorize(ROS_PIXELS.get, otypes=[np.uint8])(grid.cells[::-1])
    buf = _io.BytesIO()
    Image.fromarray(pixels, mode="L").save(buf, format="PPM")  # 8-bit grey: binary PGM (P5)
    atomic_write_bytes(yaml_path.parent / image_name, buf.getvalue())
    x0, y0 = grid.origin
    atomic_write_text(yaml_path, f"image: {image_name}\nresolution: {grid.resolution!r}\n"
                      f"origin: [{x0!r}, {y0!r}, 0.0]\nnegate: 0\noccupied_thresh: {ROS_DEFAULTS['occupied_thresh']}\n"
                      f"free_thresh: {ROS_DEFAULTS['free_thresh']}\nmode: trinary\n")


def save_movingai(grid: OccupancyGrid, path: str | os.PathLike) -> None:
    """Write a grid as a MovingAI ``.map`` (``.`` free, ``@`` occupied, ``O`` unknown), atomically.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "m.map"
    >>> save_movingai(OccupancyGrid(np.array([[0, 1], [2, 0]], dtype=np.int8), 1.0, (0.0, 0.0)), f)
    >>> f.read_text().splitlines()[-2:], read_movingai(f).cells.tolist()
    (['O.', '.@'], [[0, 1], [1, 0]])
    """
    from ..io import atomic_write_text

    h, w = grid.cells.shape
    chars = np.array([MOVINGAI_CHARS[k] for k in (FREE, OCCUPIED, UNKNOWN)])
    rows = ["".join(row) for row in chars[grid.cells[::-1]]]
    atomic_write_text(path, f"type octile\nheight {h}\nwidth {w}\nmap\n" + "\n".join(rows) + "\n")


# ----------------------------------------------------------------------------- cropping


def crop_grid(grid: OccupancyGrid, crop) -> tuple[OccupancyGrid, tuple[float, float, float, float]]:
    """The cells meeting the box ``crop = (x0, y0, x1, y1)`` (map coordinates), and that box.

    Cells cut by the box's edge are kept whole (the scenario's bounds clip them); a box that is
    empty or reaches outside the map is a :class:`MapError` naming ``crop``.

    Examples
    --------
    >>> grid = OccupancyGrid(np.zeros((4, 6), dtype=np.int8), 0.5, (0.0, 0.0))
    >>> sub, box = crop_grid(grid, (0.75, 0.5, 2.0, 1.5))
    >>> sub.cells.shape, sub.origin, box
    ((2, 3), (0.5, 0.5), (0.75, 0.5, 2.0, 1.5))
    """
    x0, y0, x1, y1 = (float(v) for v in crop)
    ex0, ey0, ex1, ey1 = grid.extent
    if not (x0 < x1 and y0 < y1):
        raise MapError(grid.source, "crop", f"expected x0,y0,x1,y1 with x0 < x1 and y0 < y1, got {x0},{y0},{x1},{y1}")
    slack = 1e-9 * max(1.0, abs(ex0), abs(ex1), abs(ey0), abs(ey1))
    if x0 < ex0 - slack or y0 < ey0 - slack or x1 > ex1 + slack or y1 > ey1 + slack:
        raise MapError(grid.source, "crop", f"{x0},{y0},{x1},{y1} reaches outside the map "
                       f"({ex0:g},{ey0:g},{ex1:g},{ey1:g})")
    res = grid.resolution
    h, w = grid.cells.shape
    j0 = max(0, int(math.floor((x0 - grid.origin[0]) / res + 1e-9)))
    j1 = min(w, int(math.ceil((x1 - grid.origin[0]) / res - 1e-9)))
    i0 = max(0, int(math.floor((y0 - grid.origin[1]) / res + 1e-9)))
    i1 = min(h, int(math.ceil((y1 - grid.origin[1]) / res - 1e-9)))
    origin = (grid.origin[0] + j0 * res, grid.origin[1] + i0 * res)
    sub = OccupancyGrid(grid.cells[i0:i1, j0:j1].copy(), res, origin, dict(grid.provenance), grid.source)
    return sub, (x0, y0, x1, y1)


__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "MapError", "OccupancyGrid", "load_grid", "read_ros", "read_movingai",
           "classify_ros", "crop_grid", "sha256_of", "save_ros", "save_movingai", "MAP_SUFFIXES"]
