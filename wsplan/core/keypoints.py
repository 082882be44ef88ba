"""The key-point tree of the robot (paper Section 3, "hierarchical order for the key points").

The paper represents the robot by key points (here the n + 1 link end points of the planar
chain, each a disc of radius width/2) tied by distance constraints (the link lengths), and
orders them hierarchically from a *primary* key point, the root of a breadth-first traversal
that FindNextState (Algorithm 1) follows.

Choice of the primary key point.  The paper takes "the key-point with most neighbors on the
robot".  On a chain every interior point has two neighbours, so that rule only says "not an
end"; we read it as the middle point (``primary="middle"``).  Dragging a chain by its middle
makes both halves trail behind it and fold onto each other in a narrow passage, so the default
is ``primary="leading"``: the chain end that leads along the path, i.e. the end whose disc path
leaves the start pointing away from the rest of the chain and arrives at the goal with the rest
of the chain behind it.  The planner falls back to the other candidates when the first one
fails.  ``bench/experiments/wsplan_targets.py --primary ...`` measures the choices.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from scenarios import Robot
from wsplan.core.polyline import unit

PRIMARY_CHOICES = ("leading", "middle", "base", "tip")


@dataclass(frozen=True)
class KeypointTree:
    """Key points, their neighbours and link lengths, and a breadth-first order from a root.

    ``edges[e] = (a, b)`` is a distance constraint ``||p_a - p_b|| = lengths[e]``;
    ``parent[k]`` is k's neighbour one step closer to the root (-1 for the root) and
    ``parent_length[k]`` the length of that link; ``order`` lists key points root first.
    ``edge_colours`` partitions the edges so that no two edges of one colour share a key point,
    which lets the coordination optimizer project each colour class in one vectorized step.
    """

    n_points: int
    edges: np.ndarray  # (E, 2) int
    lengths: np.ndarray  # (E,)
    neighbours: tuple[tuple[int, ...], ...]
    root: int
    order: np.ndarray  # (n_points,) BFS order from root
    parent: np.ndarray  # (n_points,) int, -1 for the root
    parent_length: np.ndarray  # (n_points,), 0 for the root
    edge_colours: tuple[np.ndarray, ...]

    @classmethod
    def chain(cls, robot: Robot, root: int = 0) -> "KeypointTree":
        n = robot.n_links
        edges = np.stack([np.arange(n), np.arange(1, n + 1)], axis=1)
        return cls.from_edges(n + 1, edges, np.asarray(robot.links, dtype=float), root)

    @classmethod
    def from_edges(cls, n_points: int, edges: np.ndarray, lengths: np.ndarray, root: int) -> "KeypointTree":
        if not 0 <= root < n_points:
            raise ValueError(f"root {root} is not a key point (0..{n_points - 1})")
        nb: list[list[int]] = [[] for _ in range(n_points)]
        elen: dict[tuple[int, int], float] = {}
        for (a, b), l in zip(edges, lengths):
            nb[a].append(int(b))
            nb[b].append(int(a))
            elen[(int(a), int(b))] = elen[(int(b), int(a))] = float(l)
        parent = np.full(n_points, -1)
        plen = np.zeros(n_points)
        seen = np.zeros(n_points, dtype=bool)
        order = []
        q = deque([root])
        seen[root] = True
        while q:
            c = q.popleft()
            order.append(c)
            for p in nb[c]:
                if not seen[p]:
                    seen[p] = True
                    parent[p] = c
                    plen[p] = elen[(c, p)]
                    q.append(p)
        if len(order) != n_points:
            raise ValueError("the key-point graph is not connected")
        return cls(n_points, np.asarray(edges, dtype=int), np.asarray(lengths, dtype=float),
                   tuple(tuple(x) for x in nb), int(root), np.asarray(order), parent, plen,
                   _edge_colouring(np.asarray(edges, dtype=int), n_points))

    def with_root(self, root: int) -> "KeypointTree":
        """The same tree ordered from ``root`` (kept: the subdivision asks for the same few roots
        hundreds of times per plan)."""
        if int(root) == self.root:
            return self
        rooted = self.__dict__.setdefault("_rooted", {})  # not a field: equality and repr ignore it
        if root not in rooted:
            rooted[root] = KeypointTree.from_edges(self.n_points, self.edges, self.lengths, root)
        return rooted[root]

    def most_neighbours(self) -> int:
        """The paper's primary key point: most neighbours; ties go to the most central point."""
        return self.most_neighbour_points()[0]

    def most_neighbour_points(self) -> list[int]:
        """Every key point with the most neighbours (the paper's primary candidates), most central
        (smallest eccentricity in hops) first, then by index."""
        deg = np.array([len(x) for x in self.neighbours])
        cand = [int(c) for c in np.flatnonzero(deg == deg.max())]
        return sorted(cand, key=lambda c: (int(np.max(_hops(self, c))), c))

    def ends(self) -> np.ndarray:
        """Key points with one neighbour (the two chain ends)."""
        return np.flatnonzero(np.array([len(x) for x in self.neighbours]) == 1)

    def violation(self, P: np.ndarray) -> np.ndarray:
        """``| ||p_a - p_b|| - l |`` per edge for key points ``P`` ``(..., n_points, 2)``."""
        d = np.linalg.norm(P[..., self.edges[:, 0], :] - P[..., self.edges[:, 1], :], axis=-1)
        return np.abs(d - self.lengths)


def _hops(tree: KeypointTree, src: int) -> np.ndarray:
    dist = np.full(tree.n_points, -1)
    dist[src] = 0
    q = deque([src])
    while q:
        c = q.popleft()
        for p in tree.neighbours[c]:
            if dist[p] < 0:
                dist[p] = dist[c] + 1
                q.append(p)
    return dist


def _edge_colouring(edges: np.ndarray, n_points: int) -> tuple[np.ndarray, ...]:
    """Greedy proper edge colouring (a chain gets two colours: even and odd links)."""
    colour_of_point_edges: list[set[int]] = [set() for _ in range(n_points)]
    colours: list[list[int]] = []
    for e, (a, b) in enumerate(edges):
        c = 0
        while c in colour_of_point_edges[a] or c in colour_of_point_edges[b]:
            c += 1
        if c == len(colours):
            colours.append([])
        colours[c].append(e)
        colour_of_point_edges[a].add(c)
        colour_of_point_edges[b].add(c)
    return tuple(np.asarray(c, dtype=int) for c in colours)


def leading_score(P_start: np.ndarray, P_goal: np.ndarray, end: int, other: int,
                  depart: np.ndarray, arrive: np.ndarray) -> float:
    """How well chain end ``end`` leads: cosine between the departure direction of its path and
    the chain's axis (other end -> this end) at the start, plus the same at the goal with the
    arrival direction.  2 = the chain trails behind this end all the way; -2 = it is pushed."""
    s = float(unit(P_start[end] - P_start[other]) @ unit(depart))
    g = float(unit(P_goal[end] - P_goal[other]) @ unit(arrive))
    return s + g


def primary_candidates(tree: KeypointTree, P_start: np.ndarray, P_goal: np.ndarray, rule: str,
                       leader_paths: dict[int, np.ndarray], fixed_base: bool) -> list[int]:
    """Key points to try as the primary, best first, under ``rule`` (see the module docstring).

    ``leader_paths[k]`` is the disc path polyline of key point k (only the chain ends and the
    middle point are asked for).  With a fixed base key point 0 cannot lead.
    """
    if rule not in PRIMARY_CHOICES:
        raise ValueError(f"unknown primary rule {rule!r}; known: {', '.join(PRIMARY_CHOICES)}")
    ends = [int(e) for e in tree.ends()] or [0]
    tip = tree.n_points - 1
    mid = tree.most_neighbours()
    if rule == "leading":
        scored = []
        for e in ends:
            path = leader_paths.get(e)
            other = ends[0] if e != ends[0] else ends[-1]
            if path is None or len(path) < 2:
                scored.append((-np.inf, e))
                continue
            scored.append((leading_score(P_start, P_goal, e, other, path[1] - path[0], path[-1] - path[-2]), e))
        first = [e for _, e in sorted(scored, key=lambda t: -t[0])]
    else:
        first = {"middle": [mid], "base": [0], "tip": [tip]}[rule]
    out = []
    for k in first + ends + [mid]:
        if k not in out and not (fixed_base and k == 0):
            out.append(k)
    return out
