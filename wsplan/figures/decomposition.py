"""``wsplan decompose``: the workspace decomposition of one scenario as data and as a picture.

Paper: Section 3, steps 1-5 of "we can find workspace paths as follows", run for inspection:
triangulation and free regions (1), adjacency graph (2), the first topological path whose
corridor admits a disc path for the primary key point (3, 4), and the disc paths of every key
point from its start to its goal position (5, 6).

The primary key point is the one "with most neighbors on the robot": for a chain, an interior key
point; we take the middle one (index ``(n + 1) // 2`` of the n + 1 key points).  Key-point paths
are searched in the chosen corridor (plus the regions of their own end points) and fall back to the
global disc path when the corridor has none; ``keypoint_path_modes`` says which.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely

from scenarios.plot import draw_scenario, new_axes
from scenarios.robot import PlanarChain
from wsplan.workspace.decomposition import decompose
from wsplan.workspace.disc_paths import DiscPathFinder
from wsplan.workspace.regions import RegionGraph, build_region_graph
from wsplan.workspace.topology import topological_paths

CLASS_COLORS = {1: "#dde3ea", 2: "#cfe6c8", 3: "#f7d9ae"}  # one, two, three obstacles
CLASS_NAMES = {1: "1 obstacle", 2: "2 obstacles (corridor)", 3: "3 obstacles (junction)"}
CORRIDOR_COLOR = "#e3a600"
MAX_CANDIDATES = 25  # topological paths tried before giving up on a corridor
MAX_LABELLED = 80  # above this many regions only the corridor's regions are labelled


@dataclass
class DecompositionReport:
    graph: RegionGraph
    width: float
    primary: int
    topological_path: list[int] | None
    candidates_tried: int
    keypoint_paths: list[np.ndarray]
    keypoint_lengths: list[float]
    keypoint_modes: list[str]

    def to_json(self, scenario) -> dict[str, Any]:
        g, d = self.graph, self.graph.decomposition
        return {
            "format": "wsplan-decomposition/1",
            "scenario": scenario.name,
            "width": self.width,
            "counts": {
                "triangles": int(d.n_triangles),
                "regions": len(g.regions),
                "edges": len(g.edges),
                "triangle_classes": {str(c): int(np.sum(d.triangle_class == c)) for c in (1, 2, 3)},
            },
            "label_coding": "label = 2**k * prod(P[o + 2]) over the k adjacent obstacle ids o "
                            "(-1 = boundary), P = 2, 3, 5, 7, ...",
            "merged_obstacles": [{"id": int(i), "members": list(m)}
                                 for i, m in zip(d.solid_ids, d.groups) if len(m) > 1],
            "regions": [{"id": r.id, "label": r.label, "triangles": int(len(r.triangles)),
                         "obstacles": list(r.obstacles)} for r in g.regions],
            "edges": [{"regions": [e.a, e.b], "clearance": float(e.clearance), "segments": int(len(e.segments)),
                       "crossing": [float(v) for v in e.crossing], "passable": bool(e.clearance >= self.width)}
                      for e in g.edges],
            "primary_keypoint": self.primary,
            "topological_path": self.topological_path,
            "candidates_tried": self.candidates_tried,
            "keypoint_paths": [P.tolist() for P in self.keypoint_paths],
            "keypoint_path_lengths": [None if not math.isfinite(v) else float(v) for v in self.keypoint_lengths],
            "keypoint_path_modes": self.keypoint_modes,
        }


def analyse(scenario) -> DecompositionReport:
    """Decompose, pick the first workable topological path and find every key point's disc path."""
    graph = build_region_graph(decompose(scenario))
    finder = DiscPathFinder(scenario, graph=graph)
    chain = PlanarChain(scenario.robot)
    S, G = chain.keypoints(scenario.start)[0], chain.keypoints(scenario.goal)[0]
    primary = (len(S)) // 2
    width = scenario.robot.width
    chosen, tried = None, 0
    for candidate in topological_paths(graph, S[primary], G[primary], width):
        tried += 1
        if math.isfinite(finder.path(S[primary], G[primary], candidate)[0]):
            chosen = candidate
            break
        if tried >= MAX_CANDIDATES:
            break
    paths, lengths, modes = [], [], []
    for a, b in zip(S, G):
        length, P = finder.path(a, b, chosen) if chosen is not None else (math.inf, np.zeros((0, 2)))
        mode = "corridor"
        if not math.isfinite(length):
            length, P = finder.path(a, b, None)
            mode = "global" if math.isfinite(length) else "none"
        paths.append(P)
        lengths.append(length)
        modes.append(mode)
    return DecompositionReport(graph, width, primary, chosen, tried, paths, lengths, modes)


def draw_decomposition(scenario, report: DecompositionReport):
    """The figure of ``wsplan decompose`` (returns the matplotlib figure)."""
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    g, d = report.graph, report.graph.decomposition
    fig, ax = new_axes(scenario, width_in=10.0)
    from matplotlib.colors import to_rgb

    tri_xy = d.vertices[d.triangles]
    corridor = report.topological_path or []
    colors = np.array([to_rgb(CLASS_COLORS[c]) for c in d.triangle_class]).reshape(-1, 3)
    if corridor:  # triangles off the corridor fade towards white
        off = ~np.isin(g.triangle_region, corridor)
        colors[off] = 0.45 * colors[off] + 0.55
    ax.add_collection(PolyCollection(tri_xy, facecolors=colors, edgecolors="white", linewidths=0.6, zorder=0))
    if corridor:
        for part in shapely.get_parts(g.corridor_polygon(corridor)):
            for ring in [part.exterior, *part.interiors]:
                ax.plot(*ring.xy, color=CORRIDOR_COLOR, lw=1.4, zorder=0.6)
    for solid, members in zip(d.solids, d.groups):  # dashed: the outline of obstacles merged into one
        if len(members) > 1:
            for part in shapely.get_parts(solid):
                ax.plot(*part.exterior.xy, ls="--", color="0.2", lw=0.8, zorder=1)
    draw_scenario(ax, scenario, title=False)

    # region graph: node -> portal crossing -> node, grey if passable for the robot, red if too narrow
    node = _node_points(g)
    ok_lines, narrow_lines = [], []
    for e in g.edges:
        (ok_lines if e.clearance >= report.width else narrow_lines).append([node[e.a], e.crossing, node[e.b]])
    ax.add_collection(LineCollection(ok_lines, colors="0.25", linewidths=0.8, alpha=0.8, zorder=3))
    ax.add_collection(LineCollection(narrow_lines, colors="tab:red", linewidths=1.0, linestyles=":", zorder=3))
    if narrow_lines:
        X = np.array([ln[1] for ln in narrow_lines])
        ax.plot(X[:, 0], X[:, 1], "x", color="tab:red", ms=5, mew=1.5, zorder=4)
    ax.plot(node[:, 0], node[:, 1], "o", ms=3, color="0.15", zorder=4)
    if len(corridor) > 1:
        pts = [node[corridor[0]]]
        for a, b in zip(corridor, corridor[1:]):
            pts += [g.portal(a, b).crossing, node[b]]
        pts = np.array(pts)
        ax.plot(pts[:, 0], pts[:, 1], "-", color=CORRIDOR_COLOR, lw=3.0, alpha=0.9, zorder=3.5)
    labelled = range(len(g.regions)) if len(g.regions) <= MAX_LABELLED else corridor
    fs = 6.5 if len(g.regions) <= 30 else 5
    for rid in labelled:
        r = g.regions[rid]
        ax.annotate(_short(r.label), node[rid], xytext=(3, 3), textcoords="offset points", fontsize=fs,
                    color="0.1", zorder=6, bbox=dict(boxstyle="round,pad=0.12", fc="white", ec="none", alpha=0.7))

    cmap = plt.get_cmap("viridis")
    k = len(report.keypoint_paths)
    for i, P in enumerate(report.keypoint_paths):
        if len(P):
            c = cmap(i / max(1, k - 1))
            ax.plot(P[:, 0], P[:, 1], "-", color=c, lw=1.6, zorder=5, solid_capstyle="round")
            ax.plot(P[1:-1, 0], P[1:-1, 1], ".", color=c, ms=3, zorder=5)

    handles = [Patch(fc=CLASS_COLORS[c], ec="0.6", label=CLASS_NAMES[c]) for c in (1, 2, 3)]
    handles += [Line2D([], [], color="0.25", lw=0.8, marker="o", ms=3, label="region graph"),
                Line2D([], [], color="tab:red", ls=":", marker="x", label=f"portal < width {report.width:g}"),
                Line2D([], [], color=CORRIDOR_COLOR, lw=3, label="topological path (corridor outlined)"),
                Line2D([], [], color=cmap(0.0), lw=1.6, label="disc path of key point 0"),
                Line2D([], [], color=cmap(1.0), lw=1.6, label=f"disc path of key point {max(0, k - 1)}")]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    path_txt = "none" if report.topological_path is None else f"{len(corridor)} regions"
    ax.set_title(f"{scenario.name}: {d.n_triangles} triangles, {len(g.regions)} regions, {len(g.edges)} portals; "
                 f"topological path: {path_txt} (candidate {report.candidates_tried}); labels = Gödel numbers",
                 fontsize=9)
    return fig


def _node_points(g: RegionGraph) -> np.ndarray:
    """Where to draw each region: the centroid of its polygon, or a point on it when the centroid
    falls outside (rings, bent corridors)."""
    pts = np.zeros((len(g.regions), 2))
    for r in g.regions:
        poly = g.polygon(r.id)
        c = poly.centroid
        pts[r.id] = np.asarray((c if poly.contains(c) else poly.point_on_surface()).coords[0])
    return pts


def _short(label: int) -> str:
    text = str(label)
    return text if len(text) <= 8 else f"{text[:3]}…e{len(text) - 1}"
