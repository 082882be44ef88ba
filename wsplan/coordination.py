"""The coordination optimizer (paper Section 4.1): key-point paths between consecutive
intermediate states that satisfy the link-length constraints and are short.

Every key point starts on the straight line between its positions in the two states,
discretized into S steps.  One iteration, vectorized over all stretches, steps and key points:

1. **Length objective**, three-point form (paper Eq. minlengthObj_alt): each free sample p(i)
   takes a step of size ``alpha`` down the gradient of
   ``||p(i) - p(i-1)|| + ||p(i+1) - p(i)|| - ||p(i+1) - p(i-1)||``, i.e. along
   ``u(i-1 -> i) - u(i -> i+1)`` (u: unit vectors), which pulls it towards the chord.
2. **Velocity limit** ``||p(i+1) - p(i)|| <= v`` treated as one more distance constraint and
   projected with the same rule; a sample fixed in an intermediate state does not move, so its
   free neighbour takes the whole correction.
3. **Distance constraints** ``||p_a - p_b|| = l``: the paper's update
   ``p^{i+1} = p^i + (l - d)/2 * Delta p`` with Delta p the constraint gradient (the unit vector
   along the link), each end moving half.

It stops when the largest violation (link length error, velocity excess) is below ``tol``.

Choices the paper leaves open, and what we chose (measured in tests and bench/experiments/wsplan_targets.py):

* Order of the projections.  The paper's Jacobi update ("the updates between different points
  are independent") moves a key point shared by two links twice per step and converges slowly on
  a chain; we project the links in colour classes (no two links of one class share a key point:
  even and odd links on a chain), forward then backward, i.e. a symmetric Gauss-Seidel sweep.
  Each class is still the paper's symmetric (l - d)/2 update, vectorized.
* Steps per stretch: ``S = ceil(max_k ||B_k - A_k|| / step)``, at least ``min_steps``.
* ``alpha`` is relative to the key point's mean step length (the gradient is a difference of
  unit vectors, so it needs a length scale); ``v`` is ``v_factor`` times the largest key-point
  straight-line step of the stretch, so no key point may bunch its motion into a few steps.
* ``tol`` is relative to the motion-check resolution delta = width/4: configurations are
  rebuilt from link *directions*, so a length error of e moves the chain's far end by at most
  (n links) * e; tol = 0.05 delta keeps that well below one check step.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .keypoints import KeypointTree


@dataclass
class CoordinationOptions:
    """Options of the coordination optimizer.

    step: largest straight-line key-point move per step (world units); None = the resolution
        delta times 4 (= the robot width).
    min_steps: fewest steps per stretch.
    alpha: objective step size relative to the mean step length of each key point.
    alpha_decay: the step size is multiplied by this each iteration, so the objective cannot keep
        fighting the constraint projection (without it, measured, 6R folds stall at 0.05 delta).
    v_factor: velocity limit relative to the largest straight-line step of the stretch.
    tol_frac: stopping tolerance on the largest violation, relative to delta.
    max_iter: iteration cap.
    push_keypoints: push key points out of obstacles after every projection (the planner passes
        FindNextState's push-out); off by default: measured on the quick suite it costs more time
        (per-point penetration queries) than the subdivisions it saves.
    """

    step: float | None = None
    min_steps: int = 2
    alpha: float = 0.25
    alpha_decay: float = 0.5
    v_factor: float = 3.0
    tol_frac: float = 0.05
    max_iter: int = 50
    push_keypoints: bool = False


@dataclass
class Stretches:
    """A batch of stretches flattened into one array of samples.

    ``P[s]`` is sample s of all key points ``(K, 2)``; stretch b owns samples
    ``start[b] .. start[b] + steps[b]`` (both end states included, so ``steps[b] + 1`` samples).
    """

    P: np.ndarray  # (T, K, 2)
    start: np.ndarray  # (B,)
    steps: np.ndarray  # (B,)
    fixed: np.ndarray  # (T, K) bool: sample cannot move (end states, pinned key points)
    iterations: int = 0
    violations: list[float] = field(default_factory=list)  # largest violation after each iteration
    initial_violation: float = 0.0
    converged: bool = False
    # per stretch: the iteration after which its own violation first fell below tol (0 = born
    # converged; the stretches of a batch never interact, so it is the count the stretch would
    # take alone), and whether it did at all (an unconverged stretch reports ``iterations``)
    stretch_iterations: np.ndarray | None = None
    stretch_converged: np.ndarray | None = None

    def stretch(self, b: int) -> np.ndarray:
        s = self.start[b]
        return self.P[s : s + self.steps[b] + 1]


def steps_for(A: np.ndarray, B: np.ndarray, step: float, min_steps: int) -> np.ndarray:
    """Steps of each stretch A[b] -> B[b] (``(Bn, K, 2)`` each)."""
    move = np.linalg.norm(B - A, axis=-1).max(axis=-1)
    return np.maximum(min_steps, np.ceil(move / step - 1e-9)).astype(int)


def initial_paths(A: np.ndarray, B: np.ndarray, steps: np.ndarray, pinned: np.ndarray | None = None) -> Stretches:
    """Straight-line paths for every key point of every stretch, discretized into ``steps``."""
    A, B = np.asarray(A, float), np.asarray(B, float)
    counts = steps + 1
    T = int(counts.sum())
    start = np.cumsum(counts) - counts
    b = np.repeat(np.arange(len(steps)), counts)
    t = (np.arange(T) - start[b]) / steps[b]
    P = A[b] + t[:, None, None] * (B[b] - A[b])
    fixed = np.zeros(P.shape[:2], dtype=bool)
    fixed[start] = True
    fixed[start + steps] = True
    if pinned is not None:
        fixed[:, pinned] = True
    return Stretches(P, start, steps, fixed)


def _project_pairs(P: np.ndarray, wa: np.ndarray, wb: np.ndarray, ia, ib, target: np.ndarray,
                   upper_only: bool) -> None:
    """Project ``||P[ia] - P[ib]|| = target`` (or ``<= target``) in place; weights 1 = free, 0 = fixed.

    With both ends free each moves (l - d)/2 along the constraint gradient: the paper's rule.
    """
    d_vec = P[ia] - P[ib]
    d = np.linalg.norm(d_vec, axis=-1)
    err = target - d
    if upper_only:
        err = np.minimum(err, 0.0)
    wsum = wa + wb
    with np.errstate(invalid="ignore", divide="ignore"):
        u = np.where(d[..., None] > 1e-12, d_vec / d[..., None], 0.0)
        s = np.where(wsum > 0, err / np.where(wsum > 0, wsum, 1), 0.0)
    corr = s[..., None] * u
    P[ia] += (wa[..., None]) * corr
    P[ib] -= (wb[..., None]) * corr


def _project_links(P: np.ndarray, w: np.ndarray, tree: KeypointTree, rows: np.ndarray) -> None:
    """Least-norm step onto the linearized link constraints of every sample in ``rows``, in place.

    Per sample: ``Delta p = W J^T (J W J^T)^{-1} (l - d)``, J the Jacobian of the link lengths
    (row e: +u_e at key point a_e, -u_e at b_e, u_e the unit link vector), W the free/fixed
    weights.  For one link this is exactly the paper's ``p + (l - d)/2 * Delta p``; for a chain
    it solves all links jointly (a tridiagonal, positive-definite system), where applying the
    single-link rule link by link only diffuses the error along the chain (measured: 4R with a
    collinear, compressed middle state needs > 14 sweeps, the joint step 2-3).
    """
    ea, eb = tree.edges[:, 0], tree.edges[:, 1]
    E, K = len(ea), P.shape[1]
    Pr = P[rows]
    wr = w[rows]
    dv = Pr[:, ea] - Pr[:, eb]  # (R, E, 2)
    d = np.linalg.norm(dv, axis=-1)
    u = dv / np.maximum(d, 1e-12)[..., None]
    err = tree.lengths[None, :] - d
    J = np.zeros((len(rows), E, K, 2))
    e_idx = np.arange(E)
    J[:, e_idx, ea] = u
    J[:, e_idx, eb] = -u
    M = np.einsum("reki,rfki,rk->ref", J, J, wr)
    M[:, e_idx, e_idx] += 1e-12
    lam = np.linalg.solve(M, err[..., None])[..., 0]  # (R, E)
    step = wr[..., None] * np.einsum("re,reki->rki", lam, J)
    # Backtracking per sample: far from the constraint manifold (a nearly folded link) the
    # linearized step can overshoot; halve it until the sample's worst link error does not grow.
    before = np.abs(err).max(axis=1)
    scale = np.ones(len(rows))
    for _ in range(4):
        trial = Pr + scale[:, None, None] * step
        after = np.abs(np.linalg.norm(trial[:, ea] - trial[:, eb], axis=-1) - tree.lengths).max(axis=1)
        worse = after > before
        if not worse.any():
            break
        scale[worse] *= 0.5
    P[rows] = Pr + scale[:, None, None] * step


def coordinate(S: Stretches, tree: KeypointTree, delta: float, opts: CoordinationOptions,
               push_out: Callable[[np.ndarray], np.ndarray] | None = None) -> Stretches:
    """Run the optimizer on the flattened stretches ``S`` in place; returns ``S``.

    ``push_out`` (optional, points ``(m, 2)`` -> pushed points) is applied to the free samples
    after each link projection: the key-point collision constraint the paper says is "easy to
    integrate" but leaves out.  Without it the symmetric link projection can push a key point
    that slides along a wall into the wall.
    """
    P = S.P
    T, K, _ = P.shape
    w = (~S.fixed).astype(float)  # inverse "mass": 0 for fixed samples
    tol = opts.tol_frac * delta
    # sample index pairs (i, i+1) inside one stretch, split by parity for a Gauss-Seidel sweep
    b_of = np.repeat(np.arange(len(S.steps)), S.steps + 1)
    i0 = np.arange(T - 1)
    inside = b_of[i0] == b_of[i0 + 1]
    pairs = i0[inside]
    even, odd = pairs[(pairs - S.start[b_of[pairs]]) % 2 == 0], pairs[(pairs - S.start[b_of[pairs]]) % 2 == 1]
    # velocity limit per stretch: v_factor * the largest straight-line key-point step
    A, B = P[S.start], P[S.start + S.steps]
    nb = len(S.steps)

    def speed_limit() -> np.ndarray:
        # v_factor * the largest key-point path length of the stretch / its steps: always feasible
        seg = np.linalg.norm(P[pairs + 1] - P[pairs], axis=-1)  # (pairs, K)
        length = np.zeros((nb, K))
        np.add.at(length, b_of[pairs], seg)
        return opts.v_factor * length.max(axis=1) / S.steps  # (Bn,)

    vmax = speed_limit()
    # interior samples for the objective; mean straight step per key point and stretch sets alpha's scale
    interior = np.flatnonzero(~S.fixed.all(axis=1))
    interior = interior[(interior > 0) & (interior < T - 1)]
    hstep = (np.linalg.norm(B - A, axis=-1) / S.steps[:, None])[b_of[interior]]  # (I, K)
    alpha = opts.alpha * np.maximum(hstep, 1e-3 * delta) * w[interior]
    ea, eb = tree.edges[:, 0], tree.edges[:, 1]
    solve_rows = np.flatnonzero(~S.fixed.all(axis=1))  # samples with something free

    def violation() -> np.ndarray:
        """The largest violation (link length error, velocity excess) of each stretch."""
        per = np.zeros(nb)
        if len(ea):
            dl = np.abs(np.linalg.norm(P[:, ea] - P[:, eb], axis=-1) - tree.lengths).max(axis=1)
            per = np.maximum.reduceat(dl, S.start)
        if len(pairs):
            dv = np.linalg.norm(P[pairs + 1] - P[pairs], axis=-1)
            ve = np.maximum(dv - vmax[b_of[pairs]][:, None] * (1 + 1e-9), 0).max(axis=1)
            np.maximum.at(per, b_of[pairs], ve)
        return per

    def record(v: np.ndarray, it: int) -> float:
        newly = (v < tol) & ~S.stretch_converged
        S.stretch_iterations[newly] = it
        S.stretch_converged |= newly
        return float(v.max()) if len(v) else 0.0

    S.stretch_iterations = np.zeros(nb, dtype=int)
    S.stretch_converged = np.zeros(nb, dtype=bool)
    S.initial_violation = record(violation(), 0)
    S.violations = []
    if S.initial_violation < tol:
        S.converged = True
        return S
    for it in range(opts.max_iter):
        # 1. three-point length objective (gradient step towards the chord)
        if len(interior) and opts.alpha > 0:
            d1 = P[interior] - P[interior - 1]
            d2 = P[interior + 1] - P[interior]
            n1 = np.linalg.norm(d1, axis=-1, keepdims=True)
            n2 = np.linalg.norm(d2, axis=-1, keepdims=True)
            g = (np.where(n1 > 1e-12, d1 / np.maximum(n1, 1e-12), 0)
                 - np.where(n2 > 1e-12, d2 / np.maximum(n2, 1e-12), 0))
            P[interior] -= (opts.alpha_decay ** it) * alpha[..., None] * g
        # 2. velocity limit as a distance constraint between consecutive samples (<= v)
        vmax = speed_limit()
        for idx in (even, odd):
            if len(idx):
                lim = np.repeat(vmax[b_of[idx]][:, None], K, axis=1)
                _project_pairs(P, w[idx], w[idx + 1], idx, idx + 1, lim, upper_only=True)
        # 3. link-length constraints: one constraint-Jacobian projection per sample, all samples at once
        if len(ea):
            _project_links(P, w, tree, solve_rows)
        if push_out is not None:
            free = ~S.fixed
            P[free] = push_out(P[free])
        S.violations.append(record(violation(), it + 1))
        S.iterations = it + 1
        if S.violations[-1] < tol:
            S.converged = True
            break
    S.stretch_iterations[~S.stretch_converged] = S.iterations
    return S


def coordinate_stretches(A: np.ndarray, B: np.ndarray, tree: KeypointTree, delta: float, opts: CoordinationOptions,
                         pinned: np.ndarray | None = None,
                         push_out: Callable[[np.ndarray], np.ndarray] | None = None) -> Stretches:
    """Straight-line initial paths A[b] -> B[b] and the optimizer, in one call."""
    step = opts.step if opts.step is not None else 4.0 * delta
    S = initial_paths(A, B, steps_for(np.asarray(A), np.asarray(B), step, opts.min_steps), pinned)
    return coordinate(S, tree, delta, opts, push_out)
