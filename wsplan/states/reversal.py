"""Reaching the exact goal configuration, including the in-place reversal of Fig. env1.

After FindNextState has brought the primary key point to its goal, the last intermediate state
may have "the links almost parallel to the goal state, but the entire orientation for the
serial arm inverted" (paper Section 5, Fig. env1); a straight-line stretch into the goal would
then pull every link through zero length.  The paper shows an optimized reversing trajectory
but not how it is found.

What we do: the rotation that best aligns the last state's key points with the goal's (2-D
Kabsch about the centroids) measures how far the chain must turn; beyond ``min_angle`` we
insert a rigid rotation in place — states every ``step_angle`` — about a pivot (the last
state's centroid, the goal's centroid, their midpoint), in the aligning direction or the other
way round, and keep the first candidate whose whole swept motion the World accepts.  Every
stretch, reversal or not, then ends in a coordinated stretch into the exact goal.

Departs: where the goal has no room (a dead-end corridor), the turn is made in place at a roomy
spot on the way (:func:`turn_spots`, :func:`turn_in_place`), not at the goal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenarios import World
from wsplan.core.motion_check import path_valid


@dataclass
class ReversalOptions:
    """min_angle: rotation (rad) beyond which a reversal is planned; step_angle: spacing of the
    inserted rotation states (rad)."""

    min_angle: float = np.pi / 2
    step_angle: float = np.pi / 6


def alignment_angle(L: np.ndarray, G: np.ndarray) -> float:
    """Rotation angle (rad, in (-pi, pi]) that best maps key points L onto G about their centroids."""
    a = L - L.mean(axis=0)
    b = G - G.mean(axis=0)
    s = np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    c = np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])
    return float(np.arctan2(s, c))


def rotated(P: np.ndarray, pivot: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Key points P ``(K, 2)`` rotated rigidly about ``pivot`` by each angle -> ``(A, K, 2)``."""
    c, s = np.cos(angles), np.sin(angles)
    R = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (A, 2, 2)
    return pivot + np.einsum("aij,kj->aki", R, P - pivot)


def reversal_states(world: World, L: np.ndarray, G: np.ndarray, opts: ReversalOptions,
                    pinned_base: bool = False) -> tuple[np.ndarray | None, dict]:
    """Rotation states (excluding L itself) that turn L in place towards G, or None.

    ``None`` with ``info["needed"] = False`` means no reversal is needed; with True that no
    candidate rotation is collision-free (the caller then tries the direct stretch anyway).
    """
    theta = alignment_angle(L, G)
    info = {"angle": theta, "needed": abs(theta) > opts.min_angle}
    if not info["needed"] or pinned_base:
        return None, info
    chain = world.chain
    pivots = [L.mean(axis=0), G.mean(axis=0), 0.5 * (L.mean(axis=0) + G.mean(axis=0))]
    for total in (theta, theta - 2 * np.pi * np.sign(theta)):
        m = int(np.ceil(abs(total) / opts.step_angle))
        for pivot in pivots:
            # the swept motion checked by the judge's rule: rigid rotation is linear in q
            states = rotated(L, pivot, total * np.arange(1, m + 1) / m)
            Q = chain.from_keypoints(np.concatenate([L[None], states]))
            Q = chain.unwrap_path(Q)
            if path_valid(world, Q):
                info.update(pivot=pivot.tolist(), turn=float(total))
                return states, info
    return None, info


def rotation_states(world: World, L: np.ndarray, total: float, pivots: list[np.ndarray],
                    opts: ReversalOptions) -> np.ndarray | None:
    """Rigid in-place rotation of L by ``total`` (or the other way round) about the first pivot
    whose whole swept motion is valid; states every ``step_angle`` (L excluded) or None."""
    chain = world.chain
    other = total - 2 * np.pi * np.sign(total) if total else 0.0
    for tot in (total, other):
        m = max(1, int(np.ceil(abs(tot) / opts.step_angle)))
        for pivot in pivots:
            states = rotated(L, pivot, tot * np.arange(1, m + 1) / m)
            Q = chain.unwrap_path(chain.from_keypoints(np.concatenate([L[None], states])))
            # the judge's check of the rotation (rigid rotation is linear in q up to the base's chord)
            if path_valid(world, Q):
                return states
    return None


def turn_spot(world: World, near: np.ndarray, radius: float, spacing: float, obstacles=None) -> list[np.ndarray]:
    """Points with clearance >= ``radius`` to every obstacle and wall, nearest to ``near`` first
    (at most 8): where a straight chain of half-length ~radius can turn in place.  ``obstacles``:
    the union of the world's polygons when the caller has it (else computed here)."""
    import shapely

    xmin, ymin, xmax, ymax = world.bounds
    if xmax - xmin < 2 * radius or ymax - ymin < 2 * radius:
        return []
    xs = np.arange(xmin + radius, xmax - radius + 1e-9, spacing)
    ys = np.arange(ymin + radius, ymax - radius + 1e-9, spacing)
    G = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
    if not len(G):
        return []
    if world.polygons:
        obst = shapely.union_all(world.polygons) if obstacles is None else obstacles
        G = G[shapely.distance(obst, shapely.points(G)) >= radius]
    order = np.argsort(np.linalg.norm(G - near, axis=1))
    return [G[i] for i in order[:8]]


def turn_spots(world: World, chain_length: float, nears: list[np.ndarray], per_near: int,
               obstacles=None) -> tuple[list[np.ndarray], float]:
    """Where a straight chain of total length ``chain_length`` can turn in place: up to ``per_near``
    :func:`turn_spot` points nearest to each point of ``nears`` in turn, each with clearance
    half the chain plus two key-point radii (on a grid of that clearance / 8, at least 2 r);
    returns (spots, clearance)."""
    radius = 0.5 * float(chain_length) + 2 * world.r
    spacing = max(2 * world.r, radius / 8)
    return [c for near in nears for c in turn_spot(world, near, radius, spacing, obstacles)[:per_near]], radius


def turn_in_place(world: World, L: np.ndarray, total: float, spot: np.ndarray, step_angle: float) -> np.ndarray | None:
    """The one turn in place of both pipelines: chain L rotated rigidly by ``total`` (or the other way
    round) about its centroid, else about ``spot`` (:func:`rotation_states`, states every
    ``step_angle`` rad, L excluded), or None where neither rotation is valid."""
    return rotation_states(world, L, total, [L.mean(axis=0), spot], ReversalOptions(step_angle=step_angle))
