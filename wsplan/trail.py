"""Follow the leader along a trail: FindNextState's placement rule with the previous positions on
the leader's trail (paper Algorithm 1, Section 3).

Algorithm 1 places each key point "at its link length from its placed neighbour along the
direction from its previous position".  When that previous position lies on the path the leader
has already travelled, the rule slides every follower along that path: this module applies it
exactly, with the followers *on* the trail at chord distance = link length behind their
predecessor.  The trail of one leg is

    [the current chain, tail -> leader] + [the leader's disc path] (+ [the goal chain, tail -> leader])

where the leader's disc path ends at the goal position of the *tail* when the leg ends in a goal
chain.  So the first state is exactly the current chain, the last one exactly the goal chain
(each follower's chord lands on the goal chain's own straight link), link lengths are exact in
every state, and every key point travels on the same curve.  The disc path hugs obstacle corners
at its clearance; a chord between two points of a bend cuts the corner by its sagitta, so the
planner asks for the leader's path with a larger clearance first (``TrailOptions.radii``): in a
passage a few widths wide the larger clearance puts the trail near the middle.

A follower is placed at the *largest* trail parameter before its predecessor's whose point is at
chord distance l -- the point just behind, never an earlier loop of the trail.  Everything is
vectorized over the states of a leg (a loop over the key points only: each needs its predecessor).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class TrailOptions:
    """Options of the trail-following legs.

    radii: clearances (multiples of the key-point radius r) tried for the leader's disc path,
        largest first; the first leg whose states and motions are valid is used.
    step_frac: leader advance between consecutive trail states, as a fraction of the robot width
        (the pool of states the subdivision draws from; the motions between them are checked).
    """

    radii: tuple[float, ...] = (2.0, 1.6, 1.3, 1.0)
    step_frac: float = 0.5


def clean_polyline(T: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Drop consecutive duplicate vertices (zero-length segments)."""
    T = np.asarray(T, dtype=float)
    if len(T) < 2:
        return T
    keep = np.r_[True, np.linalg.norm(np.diff(T, axis=0), axis=1) > eps]
    return T[keep]


def arclength(T: np.ndarray) -> np.ndarray:
    """Cumulative arclength at each vertex of polyline ``T`` ``(m, 2)`` -> ``(m,)``."""
    return np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(T, axis=0), axis=1))]


def point_at(T: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points of polyline T at arclength parameters ``s`` ``(M,)``."""
    i = np.clip(np.searchsorted(c, s, side="right") - 1, 0, len(T) - 2)
    seg = c[i + 1] - c[i]
    t = np.where(seg > 0, (s - c[i]) / np.where(seg > 0, seg, 1), 0.0)
    return T[i] + t[:, None] * (T[i + 1] - T[i])


def behind(T: np.ndarray, c: np.ndarray, p: np.ndarray, sp: np.ndarray, l: float) -> np.ndarray:
    """For each predecessor at ``p[m]`` (trail parameter ``sp[m]``), the largest parameter
    ``s < sp[m]`` with ``|T(s) - p[m]| = l`` (circle-segment intersections, all at once); 0 (the
    trail's start) when there is none."""
    a, d = T[:-1], np.diff(T, axis=0)  # (S, 2)
    f = a[None] - p[:, None]  # (M, S, 2)
    A = np.einsum("sj,sj->s", d, d)[None]  # (1, S)
    B = 2 * np.einsum("msj,sj->ms", f, d)
    C = np.einsum("msj,msj->ms", f, f) - l * l
    disc = B * B - 4 * A * C
    ok = disc >= 0
    sq = np.sqrt(np.where(ok, disc, 0.0))
    seglen = np.sqrt(A)
    best = np.full(len(p), -np.inf)
    for sgn in (1.0, -1.0):
        t = (-B + sgn * sq) / (2 * A)
        s = c[None, :-1] + t * seglen
        good = ok & (t >= -1e-12) & (t <= 1 + 1e-12) & (s < sp[:, None] - 1e-9 * l)
        best = np.maximum(best, np.where(good, s, -np.inf).max(axis=1))
    return np.where(np.isfinite(best), np.maximum(best, 0.0), 0.0)


def follow(T: np.ndarray, lengths: np.ndarray, s_leader: np.ndarray) -> np.ndarray:
    """States along trail T with the leader at parameters ``s_leader`` ``(M,)``.

    ``lengths[j]`` is the link between the j-th and (j+1)-th key point counted from the leader.
    Returns ``(M, len(lengths) + 1, 2)`` key points, leader first.
    """
    c = arclength(T)
    out = np.empty((len(s_leader), len(lengths) + 1, 2))
    s = np.asarray(s_leader, dtype=float)
    out[:, 0] = point_at(T, c, s)
    for j, l in enumerate(lengths):
        s = behind(T, c, out[:, j], s, float(l))
        out[:, j + 1] = point_at(T, c, s)
    return out


def leg_states(P_from: np.ndarray, leader: int, path: np.ndarray, P_to: np.ndarray | None,
               step: float) -> np.ndarray:
    """Trail states of one leg of a chain (key points ``(K, 2)``, ``leader`` one of its ends).

    ``path``: the leader's disc path from ``P_from[leader]`` to ``P_to[tail]`` (or, with
    ``P_to=None``, to wherever the leg ends).  Returns ``(M, K, 2)`` in key-point order, the first
    state equal to ``P_from``, the last to ``P_to`` when given.
    """
    K = len(P_from)
    order = np.arange(K) if leader == 0 else np.arange(K)[::-1]  # leader first
    lengths = np.linalg.norm(np.diff(P_from[order], axis=0), axis=1)
    parts = [P_from[order[::-1]], path]
    if P_to is not None:
        parts.append(P_to[order[::-1]])
    T = clean_polyline(np.vstack(parts))
    c = arclength(T)
    s0 = float(arclength(clean_polyline(P_from[order[::-1]]))[-1])
    n = max(1, int(np.ceil((c[-1] - s0) / step)))
    s = np.linspace(s0, c[-1], n + 1)
    S = follow(T, lengths, s)
    out = np.empty_like(S)
    out[:, order] = S
    out[0] = P_from
    if P_to is not None:
        out[-1] = P_to
    return out
