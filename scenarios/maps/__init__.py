"""Occupancy-grid maps as scenarios: map readers and obstacle covering.

:mod:`~scenarios.maps.grid` reads ROS ``map_server`` YAML + image and MovingAI ``.map`` files into
an :class:`~scenarios.maps.grid.OccupancyGrid`; :mod:`~scenarios.maps.cover` turns its blocked
cells into simple obstacle polygons whose union provably contains them.  The ``map`` scenario
generator (:mod:`scenarios.generators.maps`) puts the two together and draws a seeded start and
goal in one free component of the robot's disc.
"""

from .cover import CoverOptions, cell_polygons, cover_grid, default_tolerance, uncovered
from .grid import FREE, OCCUPIED, UNKNOWN, MapError, OccupancyGrid, crop_grid, load_grid, read_movingai, read_ros

__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "MapError", "OccupancyGrid", "load_grid", "read_ros", "read_movingai",
           "crop_grid", "CoverOptions", "cover_grid", "cell_polygons", "default_tolerance", "uncovered"]
