"""wsplan's motion check: the judge's rule, batched.

The judge accepts a path only when every state of its δ-densified interpolation is valid *and*
every linear motion between consecutive waypoints is certified free of collision by
conservative advancement (:meth:`scenarios.World.certify_motion`).  Every stage of wsplan that
accepts a stretch decides the same way, here: the δ samples of all paths are checked in one
batch first (the cheap rejection: most colliding motions fail there, at a boolean test per
state), then the motions whose samples all pass are certified in one kernel call
(:meth:`scenarios.World.certify_motions`).  A motion that passes its samples but not its
certificate grazes an obstacle, a wall or another link between two samples; its failing state
is where the certificate gave up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenarios import World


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


def check_paths(world: World, paths: list[np.ndarray],
                dense: tuple[np.ndarray, np.ndarray] | None = None) -> list[PathCheck]:
    """Check every motion of every waypoint path as the judge does (see the module docstring).

    ``dense``: the paths' ``chain.densify_paths`` when the caller has it already.  Every motion of
    every path is handled in one set of array operations (a motion's samples are
    ``D[first : first + count + 1]``, its end sample the next motion's first).
    """
    chain = world.chain
    D, starts = dense if dense is not None else chain.densify_paths(paths)
    state_ok = world.is_valid_batch(D) if len(D) else np.zeros(0, dtype=bool)
    paths = [np.atleast_2d(Q) for Q in paths]
    moving = [k for k, Q in enumerate(paths) if len(Q) >= 2]
    checks = [PathCheck(np.zeros(0, dtype=bool), np.zeros((0, Q.shape[1]))) for Q in paths]
    if not moving:
        return checks
    QA = np.concatenate([paths[k][:-1] for k in moving])
    QB = np.concatenate([paths[k][1:] for k in moving])
    n_motions = np.array([len(paths[k]) - 1 for k in moving])
    counts = chain.steps_for(QA, QB)
    path_of = np.repeat(np.arange(len(moving)), n_motions)
    before = np.cumsum(counts) - counts  # samples before each motion, over all paths
    first = starts[np.asarray(moving)][path_of] + before - before[np.cumsum(n_motions) - n_motions][path_of]
    last = first + counts
    # minima over each motion's samples but its end one: reduceat on (first, last) pairs, every other result
    bounds = np.stack([first, last], axis=1).ravel()
    ok = np.minimum.reduceat(state_ok.astype(np.int8), bounds)[0::2].astype(bool) & state_ok[last]
    # the first invalid sample of each failing motion (its end sample when no earlier one fails)
    invalid_at = np.where(state_ok, len(D), np.arange(len(D)))
    bad_q = np.empty((len(QA), QA.shape[1]))
    failing = np.flatnonzero(~ok)
    if len(failing):
        where = np.minimum(np.minimum.reduceat(invalid_at, bounds)[0::2][failing], invalid_at[last[failing]])
        bad_q[failing] = D[where]
    survivors = np.flatnonzero(ok)  # the motions whose samples pass: certified in one call
    if len(survivors):
        certified, t = world.certify_motions(QA[survivors], QB[survivors])
        for m in np.flatnonzero(~certified).tolist():
            i = survivors[m]
            ok[i] = False
            bad_q[i] = QA[i] + t[m] * chain.motion_delta(QA[i], QB[i])
    for k, ok_k, bad_k in zip(moving, np.split(ok, np.cumsum(n_motions)[:-1]),
                              np.split(bad_q, np.cumsum(n_motions)[:-1])):
        checks[k] = PathCheck(ok_k, bad_k)
    return checks


def motions_valid(world: World, Q: np.ndarray) -> np.ndarray:
    """Whether each motion ``Q[i] -> Q[i+1]`` of one waypoint path passes :func:`check_paths`."""
    return check_paths(world, [Q])[0].ok


def path_valid(world: World, Q: np.ndarray) -> bool:
    """Whether the judge accepts every motion of the waypoint path ``Q``."""
    return bool(motions_valid(world, Q).all())
