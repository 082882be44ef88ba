"""wsplan's motion check: the judge's rule, batched.

The judge accepts a path only when every state of its δ-densified interpolation is valid *and*
every linear motion between consecutive waypoints is certified free of collision by
conservative advancement (:meth:`scenarios.World.certify_motion`).  Every stage of wsplan that
accepts a stretch decides the same way, here, in one compiled call for a batch of paths
(:func:`scenarios.kernel.check_paths`): the δ samples of each motion in order, stopping at the
first invalid one (the cheap rejection: most colliding motions fail there, at a boolean test
per state), then the certificate of each motion whose samples all pass.  A motion that passes
its samples but not its certificate grazes an obstacle, a wall or another link between two
samples; its failing state is where the certificate gave up.

Paper: the collision check of Sections 3 and 5 ("the paths are then checked for collisions").
Departs in its rule: every motion is certified free between the samples too, as the judge requires.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenarios import World, kernel
from wsplan.core.compiled import at_import


@dataclass
class PathCheck:
    """The check of one waypoint path ``Q`` ``(S+1, dof)``.

    ok: ``(S,)`` whether each motion ``Q[i] -> Q[i+1]`` is valid at its samples and certified.
    bad_q: ``(S, dof)`` for each failing motion the state where it fails (its first invalid
        sample, else where the certificate failed); rows of valid motions are undefined.
    """

    ok: np.ndarray
    bad_q: np.ndarray

    @property
    def first_bad(self) -> int | None:
        """The first failing motion, or None when the path is valid."""
        bad = np.flatnonzero(~self.ok)
        return int(bad[0]) if len(bad) else None


def check_paths(world: World, paths: list[np.ndarray]) -> list[PathCheck]:
    """Check every motion of every waypoint path as the judge does (see the module docstring),
    in one kernel call (:func:`scenarios.kernel.check_paths`): each path's δ samples in order,
    each waypoint once, a motion's samples up to its first invalid one, then the certificate of
    the motions whose samples pass."""
    if not paths:
        return []
    W, starts, n_motions = _concatenated(paths, world)
    dof = W.shape[1]
    ok = np.zeros(int(n_motions.sum()), dtype=bool)
    bad_q = np.empty((len(ok), dof))
    F, I = world.kernel_arrays()
    kernel.check_paths(W, starts, F, I, world.floor, ok, bad_q)
    split = np.cumsum(n_motions)[:-1]
    return [PathCheck(o, b) for o, b in zip(np.split(ok, split), np.split(bad_q, split))]


def motion_sweeps(world: World, paths: list[np.ndarray]) -> list[np.ndarray]:
    """Per waypoint path, the key points' summed travel along each of its motions on the judge's
    interpolation (:func:`scenarios.kernel.motion_sweeps`; a path's total is
    :func:`scenarios.sweep_length`, the paper's objective), in one kernel call."""
    if not paths:
        return []
    W, starts, n_motions = _concatenated(paths, world)
    out = np.empty(int(n_motions.sum()))
    kernel.motion_sweeps(W, starts, *world.kernel_arrays(), out)
    return np.split(out, np.cumsum(n_motions)[:-1])


def path_sweep(world: World, W: np.ndarray) -> float:
    """The paper's objective for one path ``W`` ``(N, dof)``: its key points' summed path length, motion
    by motion as :func:`motion_sweeps` measures them."""
    return float(motion_sweeps(world, [W])[0].sum())


def _concatenated(paths: list[np.ndarray], world: World) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paths' waypoints in one C-contiguous array, each path's first row, and its motions."""
    paths = [np.atleast_2d(np.asarray(Q, dtype=float)) for Q in paths]
    dof = 2 + world.chain.n
    if any(Q.shape[1] != dof for Q in paths if len(Q)):
        raise ValueError(f"expected waypoints of length {dof}, got {sorted({Q.shape[1] for Q in paths})}")
    W = np.ascontiguousarray(np.concatenate(paths), dtype=float)
    starts = np.r_[0, np.cumsum([len(Q) for Q in paths])]
    return W, starts, np.maximum(np.diff(starts) - 1, 0)


def motions_valid(world: World, Q: np.ndarray) -> np.ndarray:
    """Whether each motion ``Q[i] -> Q[i+1]`` of one waypoint path passes :func:`check_paths`."""
    return check_paths(world, [Q])[0].ok


def path_valid(world: World, Q: np.ndarray) -> bool:
    """Whether the judge accepts every motion of the waypoint path ``Q``."""
    return bool(motions_valid(world, Q).all())


def _compile() -> None:
    """Compile (or load from numba's cache) :func:`scenarios.kernel.check_paths` and
    :func:`scenarios.kernel.motion_sweeps` at import, outside ``plan()``."""
    from scenarios import Robot, Scenario

    s = Scenario("warm-up", (0, 0, 4, 4), [[(2, 2), (3, 2), (3, 3)]], Robot((1.0, 1.0), 0.2),
                 np.r_[1.0, 1.0, 0.0, 0.0], np.r_[1.0, 1.0, 0.0, 0.0])
    paths = [np.array([[1.0, 1.0, 0.0, 0.0], [1.2, 1.0, 0.1, 0.0]]), s.start]
    world = World(s)
    check_paths(world, paths)
    motion_sweeps(world, paths)


at_import(__name__, _compile)


def motion_gaps(motion_ok: np.ndarray) -> list[tuple[int, int]]:
    """The runs of invalid motions of a pool, as (first state, last state) pairs: motion i spans
    states i..i+1, and runs that touch are merged (each is bridged as one stretch)."""
    gaps: list[list[int]] = []
    for i in np.flatnonzero(~np.asarray(motion_ok, dtype=bool)).tolist():
        if gaps and i <= gaps[-1][1]:
            gaps[-1][1] = i + 1
        else:
            gaps.append([i, i + 1])
    return [(a, b) for a, b in gaps]
