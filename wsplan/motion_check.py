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

    ``dense``: the paths' ``chain.densify_paths`` when the caller has it already.
    """
    chain = world.chain
    D, starts = dense if dense is not None else chain.densify_paths(paths)
    state_ok = world.is_valid_batch(D) if len(D) else np.zeros(0, dtype=bool)
    checks: list[PathCheck] = []
    QA, QB, where = [], [], []  # the motions whose samples pass: certified below, in one call
    for k, Q in enumerate(paths):
        Q = np.atleast_2d(Q)
        if len(Q) < 2:
            checks.append(PathCheck(np.zeros(0, dtype=bool), np.zeros((0, Q.shape[1]))))
            continue
        seg = state_ok[starts[k] : starts[k + 1]]
        counts = chain.steps_for(Q[:-1], Q[1:])
        first = np.cumsum(counts) - counts  # each motion's first sample in seg; its last is first + count
        ok = np.minimum.reduceat(seg[:-1].astype(np.int8), first).astype(bool) & seg[first + counts]
        bad_q = np.empty((len(Q) - 1, Q.shape[1]))
        for i in np.flatnonzero(~ok).tolist():
            bad_q[i] = D[starts[k] + first[i] + int(np.argmin(seg[first[i] : first[i] + counts[i] + 1]))]
        checks.append(PathCheck(ok, bad_q))
        survivors = np.flatnonzero(ok)
        QA.append(Q[:-1][survivors])
        QB.append(Q[1:][survivors])
        where += [(k, i) for i in survivors.tolist()]
    if where:
        QA, QB = np.concatenate(QA), np.concatenate(QB)
        certified, t = world.certify_motions(QA, QB)
        for m in np.flatnonzero(~certified).tolist():
            k, i = where[m]
            checks[k].ok[i] = False
            checks[k].bad_q[i] = QA[m] + t[m] * chain.motion_delta(QA[m], QB[m])
    return checks


def motions_valid(world: World, Q: np.ndarray) -> np.ndarray:
    """Whether each motion ``Q[i] -> Q[i+1]`` of one waypoint path passes :func:`check_paths`."""
    return check_paths(world, [Q])[0].ok


def path_valid(world: World, Q: np.ndarray) -> bool:
    """Whether the judge accepts every motion of the waypoint path ``Q``."""
    return bool(motions_valid(world, Q).all())
