"""Obstacle polygons that cover an occupancy grid's blocked cells: trace, simplify, grow back, split, verify.

The one rule (DESIGN.md, map import): the union of the obstacles contains every cell that is not
free, exactly.  Simplification may add obstacle, never remove it.  The steps:

1. **Trace.** rasterio's ``features.shapes`` (GDAL's polygonize) turns the blocked cells into
   polygons whose edges are the cells' own boundaries, in cell units (4-connected regions, so
   two regions meet at most in a corner point).
2. **Simplify and grow back.** Each polygon is simplified (Douglas-Peucker, topology kept) within
   a tolerance ``t`` and buffered outward by ``t`` plus a small ``margin`` with mitred joins.  Every
   dropped boundary stretch lies within ``t`` of the chord that replaced it, so the grown polygon
   contains the original; the margin keeps that true after the coordinates are rounded.
3. **Split.** The scenario format holds simple polygons only: a polygon with holes (the walls
   around a room) is cut by a vertical line through one of its holes, into two overlapping pieces,
   until no piece has a hole.  Holes smaller than ``fill_below`` square cells are filled (more
   obstacle, never less).
4. **Place and verify.** Pieces go to world coordinates, are clipped to the bounds and put on the
   grid of :data:`~scenarios.generators.common.DECIMALS` decimals with GEOS' valid-output snap
   rounding.  Then every blocked cell's square (within the bounds) is checked to lie in the
   union; a polygon that fails is replaced by its own cells grown by the margin (no
   simplification), and a second failure is an error, never a silent gap.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely

from .grid import MapError, OccupancyGrid

GRID_SIZE = 1e-4  # coordinates are multiples of this (the generators' 4 decimals)
MARGIN = 2 * GRID_SIZE  # map units each polygon is grown by beyond the tolerance: outlasts the rounding
DEFAULT_TOLERANCE_CELLS = 0.75  # simplification tolerance in cells: removes single-cell staircase steps


@dataclass(frozen=True)
class CoverOptions:
    """How the blocked cells are turned into obstacle polygons.

    Attributes
    ----------
    tolerance : float
        Simplification tolerance in map units; each obstacle grows by up to twice this beyond its
        cells.  Default 0 (no simplification); :func:`default_tolerance` gives the map generator's.
    margin : float
        Map units added to the growth so that rounding to :data:`GRID_SIZE` cannot uncover a cell
        (default :data:`MARGIN`).
    fill_below : float
        Holes of the obstacles smaller than this many square cells are filled rather than cut
        open (default 4: no planar chain fits in them).
    """

    tolerance: float = 0.0
    margin: float = MARGIN
    fill_below: float = 4.0


def default_tolerance(resolution: float, width: float) -> float:
    """The map generator's simplification tolerance: 0.75 cells, but at most a quarter of the robot's
    width, so that a door narrows by at most a width (twice the growth on each side).

    Examples
    --------
    >>> default_tolerance(0.05, 0.2), default_tolerance(1.0, 0.2)
    (0.0375, 0.05)
    """
    return round(min(DEFAULT_TOLERANCE_CELLS * resolution, width / 4.0), 12)


def trace_cells(blocked: np.ndarray) -> list[shapely.Polygon]:
    """Polygons (cell units, row 0 at y = 0) of the 4-connected regions of ``blocked`` cells, exactly on
    the cells' boundaries.

    Examples
    --------
    >>> polys = trace_cells(np.array([[1, 1, 0], [0, 1, 0], [0, 0, 1]], dtype=bool))
    >>> sorted((p.area, len(p.interiors)) for p in polys)
    [(1.0, 0), (3.0, 0)]
    """
    from rasterio import features

    grid = np.ascontiguousarray(blocked, dtype=np.uint8)
    if not grid.any():
        return []
    # identity transform: column j, row i -> square [j, j + 1] x [i, i + 1]
    shapes = features.shapes(grid, mask=grid.astype(bool), connectivity=4)
    return [shapely.geometry.shape(geom) for geom, _ in shapes]


def split_holes(poly: shapely.Polygon, overlap: float, fill_area: float) -> list[shapely.Polygon]:
    """Simple pieces (no holes) whose union contains ``poly``.

    A polygon with holes is cut by the vertical line through the middle hole (by x) into a left
    and a right piece that overlap by ``2 * overlap`` (so the cut cannot open a gap), recursively;
    holes of area below ``fill_area`` are filled.

    Examples
    --------
    >>> ring = shapely.box(0, 0, 10, 10).difference(shapely.box(2, 2, 8, 8))
    >>> pieces = split_holes(ring, 1e-3, 1.0)
    >>> len(pieces), all(not p.interiors for p in pieces), shapely.union_all(pieces).covers(ring)
    (2, True, True)
    """
    holes = [h for h in poly.interiors if shapely.Polygon(h).area >= fill_area]
    if len(holes) != len(poly.interiors):
        poly = shapely.Polygon(poly.exterior, holes)
    if not holes:
        return [poly]
    xs = sorted(shapely.Polygon(h).point_on_surface().x for h in holes)
    x = xs[len(xs) // 2]
    xmin, ymin, xmax, ymax = poly.bounds
    out = []
    for box in (shapely.box(xmin - 1, ymin - 1, x + overlap, ymax + 1), shapely.box(x - overlap, ymin - 1, xmax + 1,
                                                                                      ymax + 1)):
        for part in shapely.get_parts(shapely.intersection(poly, box)):
            if isinstance(part, shapely.Polygon) and not part.is_empty:
                if len(part.interiors) >= len(holes):  # the cut opened nothing (a degenerate hole): fill
                    part = shapely.Polygon(part.exterior)
                out.extend(split_holes(part, overlap, fill_area))
    return out


def _pieces(geoms, grid: OccupancyGrid, box: shapely.Polygon, opts: CoverOptions) -> list[list[np.ndarray]]:
    """Per input geometry (cell units): its simple, rounded, clipped world pieces as (k, 2) arrays."""
    clipped = shapely.intersection(_to_world(geoms, grid), box)
    out = []
    fill_area = opts.fill_below * grid.resolution ** 2
    for geom in clipped:
        pieces = []
        for part in shapely.get_parts(shapely.set_precision(geom, GRID_SIZE)):
            if not isinstance(part, shapely.Polygon) or part.area <= 0:
                continue
            for piece in split_holes(part, GRID_SIZE, fill_area):
                for simple in shapely.get_parts(shapely.set_precision(piece, GRID_SIZE)):
                    if isinstance(simple, shapely.Polygon) and simple.area > 1e-12 and not simple.interiors:
                        simple = shapely.orient_polygons(simple)
                        pieces.append(np.asarray(simple.exterior.coords)[:-1])
        out.append(pieces)
    return out


def _to_world(geoms, grid: OccupancyGrid) -> np.ndarray:
    """Geometries in cell units moved to map units: ``x0 + j * res``, as :meth:`OccupancyGrid.cell_edges`."""
    res = grid.resolution
    x0, y0 = grid.origin
    return shapely.transform(np.asarray(geoms, dtype=object), lambda c: np.c_[x0 + c[:, 0] * res, y0 + c[:, 1] * res])


def cell_polygons(grid: OccupancyGrid) -> list[shapely.Polygon]:
    """The blocked cells as world polygons (each a traced region), the squares the obstacles must cover."""
    traced = trace_cells(grid.blocked)
    return list(_to_world(traced, grid)) if traced else []


def uncovered(polygons: list[np.ndarray], required: list[shapely.Geometry]) -> np.ndarray:
    """Indices of the ``required`` geometries not covered by the union of ``polygons`` (exact GEOS predicates).

    Examples
    --------
    >>> square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    >>> uncovered([square, square + [1, 0]], [shapely.box(0, 0, 2, 1), shapely.box(0, 0, 2, 2)]).tolist()
    [1]
    """
    if not required:
        return np.zeros(0, dtype=int)
    if not polygons:
        return np.arange(len(required))
    shapes = np.asarray([shapely.Polygon(p) for p in polygons], dtype=object)
    tree = shapely.STRtree(shapes)
    return np.asarray([k for k, need in enumerate(required)
                       if not shapely.union_all(shapes[tree.query(need)]).covers(need)], dtype=int)


def _uncovered_groups(groups: list[list[np.ndarray]], required: np.ndarray) -> np.ndarray:
    """:func:`uncovered` for ``required[k]`` expected to be covered by its own pieces ``groups[k]``: the
    own pieces are tried first (one covers() per single-piece region, all at once), the rest only for
    the regions they leave uncovered."""
    single = np.asarray([len(g) == 1 for g in groups], dtype=bool)
    ok = np.zeros(len(groups), dtype=bool)
    if single.any():
        own = np.asarray([shapely.Polygon(groups[k][0]) for k in np.flatnonzero(single)], dtype=object)
        ok[single] = shapely.covers(own, required[single])
    for k in np.flatnonzero(~single):
        ok[k] = bool(groups[k]) and shapely.union_all([shapely.Polygon(p) for p in groups[k]]).covers(required[k])
    if ok.all():
        return np.zeros(0, dtype=int)
    rest = np.flatnonzero(~ok)
    flat = [p for g in groups for p in g]
    return rest[uncovered(flat, list(required[rest]))]


def cover_grid(grid: OccupancyGrid, bounds, opts: CoverOptions = CoverOptions()) -> list[np.ndarray]:
    """Simple obstacle polygons (world units, on the 4-decimal grid, inside ``bounds``) whose union
    contains every blocked cell's square within ``bounds``.

    Parameters
    ----------
    grid : OccupancyGrid
        The map (or a crop of it).
    bounds : (xmin, ymin, xmax, ymax)
        The scenario's box, rounded here to the 4-decimal grid; cells beyond it need no cover (the box
        edge is a wall).
    opts : CoverOptions
        Tolerance, margin and hole filling.

    Returns
    -------
    list of (k, 2) arrays
        Counter-clockwise simple polygons, in the order of the traced regions.

    Raises
    ------
    MapError
        If a region cannot be covered even without simplification (not expected).

    Examples
    --------
    >>> cells = np.zeros((8, 8), dtype=np.int8)
    >>> cells[1:7, 1:7] = 1
    >>> cells[2:6, 2:6] = 0  # a ring of walls around a 4 x 4 room
    >>> grid = OccupancyGrid(cells, 0.5, (0.0, 0.0))
    >>> polys = cover_grid(grid, (0.0, 0.0, 4.0, 4.0))
    >>> len(polys), len(uncovered(polys, cell_polygons(grid)))
    (2, 0)
    """
    box = shapely.box(*np.round(np.asarray(bounds, dtype=float), 4))
    traced = trace_cells(grid.blocked)
    if not traced:
        return []
    res = grid.resolution
    t, m = opts.tolerance / res, opts.margin / res  # in cells
    cells = np.asarray(traced, dtype=object)
    if t > 0:
        grown = shapely.buffer(shapely.simplify(cells, t, preserve_topology=True), t + m, join_style="mitre")
    else:
        grown = shapely.buffer(cells, m, join_style="mitre")
    lost = ~shapely.covers(grown, cells)
    if lost.any():  # the simplification went wrong somewhere: that region unsimplified
        grown[lost] = shapely.buffer(cells[lost], m, join_style="mitre")
    pieces = _pieces(grown, grid, box, opts)
    required = shapely.intersection(_to_world(cells, grid), box)
    bad = _uncovered_groups(pieces, required)
    if len(bad):
        repaired = _pieces(shapely.buffer(cells[bad], m, join_style="mitre"), grid, box, opts)
        for k, group in zip(bad, repaired):
            pieces[k] = group
        still = uncovered([p for group in pieces for p in group], list(required[bad]))
        if len(still):
            k = bad[still[0]]
            raise MapError(grid.source, "", f"cannot cover the blocked cells near {required[k].bounds} with "
                           "simple polygons")
    return [p for group in pieces for p in group]


__all__ = ["CoverOptions", "GRID_SIZE", "MARGIN", "default_tolerance", "trace_cells", "split_holes", "cell_polygons",
           "uncovered", "cover_grid"]
