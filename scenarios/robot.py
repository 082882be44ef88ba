"""Planar-chain kinematics: batched forward kinematics, the inverse from key points, joint limits,
and motion interpolation under the shared resolution rule.

Configuration ``q = [x, y, a1, ..., an]``: ``(x, y)`` is key point 0, ``a1`` the absolute heading
of link 1, ``a2..an`` relative joint angles.  Everything works on batches ``(N, 2 + n)`` with
no Python loop over states.
"""

from __future__ import annotations

import numpy as np

from .model import Robot


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Map angles to [-pi, pi).

    Examples
    --------
    >>> wrap_angle(np.array([0.0, np.pi, 1.5 * np.pi])).round(4)
    array([ 0.    , -3.1416, -1.5708])
    """
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


class PlanarChain:
    """Kinematics of a :class:`~scenarios.model.Robot` of kind ``planar_chain``.

    Examples
    --------
    >>> from scenarios import Robot
    >>> chain = PlanarChain(Robot((1.0, 1.0), 0.2))
    >>> chain.keypoints(np.r_[0.0, 0.0, 0.0, np.pi / 2]).round(9).tolist()  # base, elbow, tip
    [[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]]
    >>> len(chain.densify(np.array([[0, 0, 0, 0], [1, 0, 0, 0]])))  # key points move <= width / 4 per step
    21
    >>> chain.angle_weights.round(9).tolist()  # a1 swings the elbow by 1 and the tip by 2: mean (0 + 1 + 2) / 3
    [1.0, 0.333333333]
    """

    def __init__(self, robot: Robot):
        self.robot = robot
        self.n = robot.n_links
        self.lengths = np.asarray(robot.links, dtype=float)
        self.radius = robot.radius
        self.delta = robot.delta
        if robot.joint_limits is None:
            self.limits = None
        else:
            self.limits = np.asarray(robot.joint_limits, dtype=float)  # (n-1, 2)
        # Which angles wrap (the short way round): a1 always, a2..an when unlimited.
        self.wraps = np.ones(self.n, dtype=bool)
        if self.limits is not None:
            self.wraps[1:] = False
        # Weight of each angle a1..an in the joint metric (OMPL's compound distance, the
        # joint-space search's nearest neighbour): the mean over the n + 1 key points of the arm
        # that angle swings, so that the weighted sum of the angles' steps bounds the mean
        # key-point travel.
        # (angle j swings key point k > j on an arm of links j..k-1)
        self.angle_weights = np.array([sum(self.lengths[j : k + 1].sum() for k in range(j, self.n)) / (self.n + 1)
                                       for j in range(self.n)])

    # ------------------------------------------------------------------ forward / inverse
    def headings(self, Q: np.ndarray) -> np.ndarray:
        """Absolute heading of every link, ``(N, n)``."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        return np.cumsum(Q[:, 2 : 2 + self.n], axis=1)

    def keypoints(self, Q: np.ndarray) -> np.ndarray:
        """Forward kinematics: ``(N, 2+n)`` configurations -> ``(N, n+1, 2)`` key points."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        th = self.headings(Q)
        with np.errstate(invalid="ignore"):  # an infinite angle gives NaN key points, judged invalid
            steps = np.stack([np.cos(th), np.sin(th)], axis=-1) * self.lengths[None, :, None]
        pts = np.empty((Q.shape[0], self.n + 1, 2))
        pts[:, 0] = Q[:, :2]
        pts[:, 1:] = Q[:, None, :2] + np.cumsum(steps, axis=1)
        return pts

    def segments(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Link capsule axes: start and end points, each ``(N, n, 2)``."""
        P = self.keypoints(Q)
        return P[:, :-1], P[:, 1:]

    def from_keypoints(self, P: np.ndarray, reference: np.ndarray | None = None) -> np.ndarray:
        """Inverse: key points ``(N, n+1, 2)`` -> configurations ``(N, 2+n)``.

        Angles come from link directions (link lengths are not checked; a stretched link keeps
        its direction).  Relative angles are wrapped to [-pi, pi); with ``reference`` (a
        configuration or an ``(N, 2+n)`` batch) every angle is unwrapped to the value nearest
        the reference, so that a path stays continuous across +-pi.
        """
        P = np.asarray(P, dtype=float)
        if P.ndim == 2:
            P = P[None]
        d = np.diff(P, axis=1)
        th = np.arctan2(d[..., 1], d[..., 0])
        rel = th.copy()
        rel[:, 1:] = wrap_angle(np.diff(th, axis=1))
        rel[:, 0] = wrap_angle(th[:, 0])
        Q = np.concatenate([P[:, 0], rel], axis=1)
        if reference is not None:
            ref = np.broadcast_to(np.atleast_2d(reference), Q.shape)
            Q[:, 2:] = ref[:, 2:] + wrap_angle(Q[:, 2:] - ref[:, 2:])
        return Q

    def unwrap_path(self, Q: np.ndarray) -> np.ndarray:
        """Make a path's wrapping angles continuous (each step the short way round)."""
        Q = np.array(Q, dtype=float)
        if len(Q) < 2:
            return Q
        ang = Q[:, 2:]
        steps = np.diff(ang, axis=0)
        steps[:, self.wraps] = wrap_angle(steps[:, self.wraps])
        ang[1:] = ang[0] + np.cumsum(steps, axis=0)
        return Q

    # ------------------------------------------------------------------ limits
    def within_limits(self, Q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        if self.limits is None or self.n < 2:
            return np.ones(len(Q), dtype=bool)
        a = Q[:, 3 : 2 + self.n]
        return np.all((a >= self.limits[:, 0] - tol) & (a <= self.limits[:, 1] + tol), axis=1)

    # ------------------------------------------------------------------ motions
    def motion_delta(self, qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
        """The configuration step from ``qa`` to ``qb``: angles the short way round where they wrap."""
        d = np.asarray(qb, dtype=float) - np.asarray(qa, dtype=float)
        ang = d[..., 2:]
        ang[..., self.wraps] = wrap_angle(ang[..., self.wraps])
        return d

    def sweep_bound(self, qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
        """An upper bound on how far any key point travels along the linear motion qa -> qb.

        Key point k moves at most ``|d base| + sum_{j<k} l_j |d heading_j|`` (each link end
        moves on an arc of that radius), which is what the resolution rule is applied to.
        Works on batches of motion pairs (``(..., 2+n)``).
        """
        d = self.motion_delta(qa, qb)
        dth = np.abs(np.cumsum(d[..., 2:], axis=-1))
        arcs = np.cumsum(dth * self.lengths, axis=-1)
        return np.hypot(d[..., 0], d[..., 1]) + arcs[..., -1]

    def steps_for(self, qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
        """Number of equal sub-steps so that no key point moves more than delta in one."""
        return np.maximum(1, np.ceil(self.sweep_bound(qa, qb) / self.delta - 1e-12)).astype(int)

    def interpolate(self, qa: np.ndarray, qb: np.ndarray, steps: int | None = None) -> np.ndarray:
        """States along the motion qa -> qb, both ends included, spaced by the resolution rule."""
        qa = np.asarray(qa, dtype=float)
        m = int(self.steps_for(qa, qb)) if steps is None else int(steps)
        t = np.linspace(0.0, 1.0, m + 1)[:, None]
        return qa[None, :] + t * self.motion_delta(qa, qb)[None, :]

    def densify(self, waypoints: np.ndarray) -> np.ndarray:
        """Every state the judge checks along a waypoint path (waypoints included, in order)."""
        return self.densify_paths([waypoints])[0]

    def densify_paths(self, paths: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`densify` of several waypoint paths at once (one set of numpy calls for all of
        them): their dense states concatenated, and ``starts`` ``(len(paths) + 1,)`` such that
        path k's dense states are ``dense[starts[k]:starts[k + 1]]``."""
        Ws = [np.atleast_2d(np.asarray(W, dtype=float)) for W in paths]
        if not Ws:
            return np.zeros((0, 2 + self.n)), np.zeros(1, dtype=int)
        W = np.concatenate(Ws)
        ends = np.cumsum([len(w) for w in Ws]) - 1  # the last waypoint of each path
        counts = self.steps_for(W[:-1], W[1:]) if len(W) > 1 else np.zeros(0, dtype=int)
        deltas = self.motion_delta(W[:-1], W[1:])
        # the "motion" from a path's last waypoint to the next path's first yields that last
        # waypoint alone (one step, no movement)
        counts[ends[:-1]] = 1
        deltas[ends[:-1]] = 0.0
        seg = np.repeat(np.arange(len(counts)), counts)
        offs = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        t = (offs / np.repeat(counts, counts))[:, None]
        dense = np.vstack([W[seg] + t * deltas[seg], W[-1:]])
        starts = np.r_[0, np.cumsum(counts)[ends[:-1]], len(dense)]
        return dense, starts
