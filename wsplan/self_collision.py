"""Self-crossing links along a coordinated stretch and the unfolded intermediate state that removes
them (paper Section 4.1, Fig. self-crossing / Fig. intermediate).

Straight-line initial paths between two folded states can make links cross (the first and last
link of a folded arm pass through each other near the parallel configuration).  The paper finds
the crossing by collision detection and adds an intermediate configuration following the
carpenter's-rule unfolding (Abbott et al.), "similar to an unfolded state for the colliding
links".

What we do: crossing = two non-adjacent link capsules closer than the width (exact segment
distances, vectorized over the stretch).  The intermediate state takes the coordinated state at
the first crossing and *unfolds the sub-chain spanning the crossing links*: the joint angles
between them are scaled towards zero (straight), the rest of the chain moving rigidly with its
end of the sub-chain.  The carpenter's-rule theorem guarantees a strictly expansive unfolding
exists; computing one (Connelly-Demaine-Rote) is far more machinery than a 4-6 link arm needs,
so we try the straightened sub-chain and half-straightened variants, anchored on either side,
and keep the first one the World accepts.  The stretches into and out of it are re-coordinated
and checked like any other, so a poor choice costs a further subdivision, never a wrong path.
"""

from __future__ import annotations

import numpy as np

from scenarios import PlanarChain, World, segment_distances


def crossing_pairs(P: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Self-collisions along key-point samples ``P`` ``(T, K, 2)`` of a chain.

    Returns (hit ``(T,)`` bool, i ``(T,)``, j ``(T,)``): whether sample t has two non-adjacent
    links closer than 2r, and the closest such pair (link indices, i < j).
    """
    n = P.shape[1] - 1
    ii, jj = np.triu_indices(n, k=2)
    if not len(ii):
        z = np.zeros(len(P), dtype=int)
        return np.zeros(len(P), dtype=bool), z, z
    d = segment_distances(P[:, ii], P[:, ii + 1], P[:, jj], P[:, jj + 1])  # (T, pairs)
    k = np.argmin(d, axis=1)
    hit = d[np.arange(len(P)), k] <= 2 * r
    return hit, ii[k], jj[k]


def unfold_candidates(chain: PlanarChain, q: np.ndarray, i: int, j: int,
                      scales: tuple[float, ...] = (0.0, 0.5)) -> np.ndarray:
    """Configurations with the joints between links i..j scaled by each of ``scales``, anchored at
    the base side and at the tip side; ``(2 * len(scales), 2 + n)``."""
    q = np.asarray(q, dtype=float)
    n = chain.n
    out = []
    P = chain.keypoints(q)[0]
    # joint angles a_{k+1} (index 2 + k) between link k-1 and link k, for k = i+1 .. j
    joints = np.arange(i + 1, j + 1)
    for s in scales:
        qa = q.copy()
        qa[2 + joints] *= s
        out.append(qa)  # base side anchored (kp 0 and links before i unchanged)
        # tip side anchored: unfold in the reversed chain, then map back
        rev = P[::-1]
        qr = chain.from_keypoints(rev)[0]
        rjoints = np.arange(n - j, n - i)  # the same joints seen from the tip
        qr[2 + rjoints] *= s
        out.append(chain.from_keypoints(chain.keypoints(qr)[0][::-1], reference=q)[0])
    return np.stack(out)


def unfolded_state(world: World, q_bad: np.ndarray, i: int, j: int, pinned_base: bool) -> np.ndarray | None:
    """The first valid unfolded variant of ``q_bad`` (key points ``(K, 2)``), or None."""
    chain = world.chain
    cand = unfold_candidates(chain, q_bad, i, j)
    if pinned_base:
        cand = cand[np.all(np.abs(cand[:, :2] - q_bad[:2]) < 1e-9, axis=1)]
    if not len(cand):
        return None
    ok = world.is_valid_batch(cand)
    if not ok.any():
        return None
    return chain.keypoints(cand[int(np.argmax(ok))])[0]
