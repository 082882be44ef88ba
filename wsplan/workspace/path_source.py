"""Disc shortest paths and topological corridors for the planner: the decomposition modules
(:mod:`wsplan.workspace.decomposition`, :mod:`wsplan.workspace.regions`, :mod:`wsplan.workspace.topology`,
:mod:`wsplan.workspace.disc_paths`), or the conservative disc roadmap of ``scenarios``.

Paper: Section 3 (topological paths and the disc paths inside them).  Departs with
``paths="roadmap"`` (the shared conservative roadmap, one corridor) and where a corridor's disc
space is cut at a third region's corner (the corridor is widened by its neighbours).
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np

from scenarios import Scenario, disc_roadmap
from wsplan.core.budget import NO_DEADLINE, Deadline


class PathSource:
    """Disc shortest paths and topological corridors for the planner.

    Codes against the decomposition API (``decompose``, ``build_region_graph``,
    ``topological_paths``, ``DiscPathFinder``); falls back to ``scenarios.disc_roadmap(...,
    conservative=True)`` (clearance >= r) with one corridor (``None``) when those modules are
    missing or ``mode="roadmap"``.
    """

    def __init__(self, scenario: Scenario, mode: str = "auto", deadline: Deadline = NO_DEADLINE):
        if mode not in ("auto", "decomposition", "roadmap"):
            raise ValueError(f"unknown paths mode {mode!r}; known: auto, decomposition, roadmap")
        self.scenario = scenario
        self.width = scenario.robot.width
        self.deadline = deadline
        self.mode = "roadmap"
        self._finders: dict[float, Any] = {}
        if mode != "roadmap":
            try:
                from wsplan.workspace.decomposition import decompose
                from wsplan.workspace.disc_paths import DiscPathFinder, DiscPathOptions
                from wsplan.workspace.regions import build_region_graph
                from wsplan.workspace.topology import topological_paths
            except ModuleNotFoundError as exc:
                if mode == "decomposition" or not (exc.name or "").startswith("wsplan."):
                    raise
            else:
                # paths without a corridor (the ends' unrestricted paths, the subdivision's via
                # points) by the lazy search over every region: the same lengths without the
                # global roadmap's O(V^2) build, which a fresh process paid on its first such
                # query (docs/tuning.md)
                self._disc_options = DiscPathOptions(global_search="lazy")

                def build():
                    graph = build_region_graph(decompose(scenario, deadline), deadline)
                    return graph, DiscPathFinder(scenario, graph=graph, options=self._disc_options, deadline=deadline)

                self.size = sum(len(p) for p in scenario.obstacles)  # polygon vertices, for Deadline.bounded
                self.graph, self.finder = deadline.bounded("decomposition", build, self.size)
                self._topological_paths = topological_paths
                self.mode = "decomposition"
        if self.mode == "roadmap":
            self.roadmap = deadline.bounded("decomposition", lambda: disc_roadmap(scenario, conservative=True))

    @property
    def solid(self):
        """The obstacles as one (Multi)Polygon, None without any."""
        import shapely

        if self.mode == "decomposition":
            solids = [g for g in self.graph.decomposition.solids if not g.is_empty]
            return self.graph.decomposition.solid if solids else None
        polygons = [shapely.Polygon(p) for p in self.scenario.obstacles]
        return shapely.union_all(polygons) if polygons else None

    def corridors(self, a: np.ndarray, b: np.ndarray) -> Iterator[list[int] | None]:
        if self.mode == "roadmap":
            yield None
            return
        any_path = False
        for corridor in self._topological_paths(self.graph, a, b, self.width, self.deadline):
            any_path = True
            yield corridor
        if not any_path:  # the region graph found no sequence: still try the unrestricted disc path
            yield None

    def path(self, a: np.ndarray, b: np.ndarray, corridor: list[int] | None = None,
             radius: float | None = None) -> tuple[float, np.ndarray]:
        """Shortest disc path (clearance ``radius``, default the robot's r) a -> b in ``corridor``."""
        r = self.width / 2 if radius is None else float(radius)
        if self.mode == "roadmap":
            rm = self.roadmap if radius is None else self.deadline.bounded(
                "topological_search", lambda: disc_roadmap(self.scenario, r, conservative=True))
            return rm.shortest_path(a, b)
        if radius is not None and r not in self._finders:
            from wsplan.workspace.disc_paths import DiscPathFinder

            self._finders[r] = self.deadline.bounded("topological_search", lambda: DiscPathFinder(
                self.scenario, r=r, graph=self.graph, options=self._disc_options, deadline=self.deadline), self.size)
        finder = self.finder if radius is None else self._finders[r]
        length, path = finder.path(a, b, corridor)
        if corridor is not None and not np.isfinite(length):
            # the disc space of a region sequence can be cut where the way from one region to the
            # next passes a corner of a third: the sequence with its neighbours, same way round
            wider = sorted(set(corridor).union(*(self.graph.neighbors(c) for c in corridor)))
            length, path = finder.path(a, b, wider)
        return length, path

    def free_path(self, a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray]:
        """A disc path ignoring corridors (subdivision's via points)."""
        return self.path(a, b, None)
