"""The coordination optimizer (paper Section 4.1): key-point paths between consecutive
intermediate states that satisfy the link-length constraints and are short.

Every key point starts on the straight line between its positions in the two states,
discretized into S steps.  One iteration, over all stretches, steps and key points at once:

1. **Length objective**, three-point form (paper Eq. minlengthObj_alt): each free sample p(i)
   takes a step of size ``alpha`` down the gradient of
   ``||p(i) - p(i-1)|| + ||p(i+1) - p(i)|| - ||p(i+1) - p(i-1)||``, i.e. along
   ``u(i-1 -> i) - u(i -> i+1)`` (u: unit vectors), which pulls it towards the chord.
2. **Velocity limit** ``||p(i+1) - p(i)|| <= v`` treated as one more distance constraint and
   projected with the same rule; a sample fixed in an intermediate state does not move, so its
   free neighbour takes the whole correction.
3. **Distance constraints** ``||p_a - p_b|| = l``: the paper's update
   ``p^{i+1} = p^i + (l - d)/2 * Delta p`` with Delta p the constraint gradient (the unit vector
   along the link), each end moving half -- for all links of a sample jointly (:func:`_link_step`).

It stops when the largest violation (link length error, velocity excess) is below ``tol``.

Choices the paper leaves open, and what we chose (measured in tests and bench/experiments/wsplan_targets.py):

* Order of the projections.  The paper's Jacobi update ("the updates between different points
  are independent") moves a key point shared by two links twice per step and converges slowly on
  a chain; we solve the links of a sample jointly (the least-norm step onto their linearized
  constraints, which for one link is the paper's rule), and project the velocity limits of
  even, then odd, sample pairs (no two pairs of one class share a sample).
* The iterations are compiled (numba, at import): a batch of stretches runs all its iterations
  in one call (:func:`_iterate`), so many short stretches cost about as much as one long one.
* Steps per stretch: ``S = ceil(max_k ||B_k - A_k|| / step)``, at least ``min_steps``.
* ``alpha`` is relative to the key point's mean step length (the gradient is a difference of
  unit vectors, so it needs a length scale); ``v`` is ``v_factor`` times the largest key-point
  straight-line step of the stretch, so no key point may bunch its motion into a few steps.
* ``tol`` is relative to the motion-check resolution delta = width/4: configurations are
  rebuilt from link *directions*, so a length error of e moves the chain's far end by at most
  (n links) * e; tol = 0.05 delta keeps that well below one check step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numba as nb
import numpy as np

from wsplan.core.compiled import at_import
from wsplan.core.keypoints import KeypointTree


@dataclass
class CoordinationOptions:
    """Options of the coordination optimizer.

    step: largest straight-line key-point move per step (world units); None = the resolution
        delta times 4 (= the robot width).
    min_steps: fewest steps per stretch.
    alpha: objective step size relative to the mean step length of each key point.
    alpha_decay: the step size is multiplied by this each iteration, so the objective cannot keep
        fighting the constraint projection (without it 6R folds stall; docs/tuning.md).
    v_factor: velocity limit relative to the largest straight-line step of the stretch.
    tol_frac: stopping tolerance on the largest violation, relative to delta.
    max_iter: iteration cap.
    push_keypoints: push key points out of obstacles after every projection (the planner passes
        FindNextState's push-out); off by default: it costs more time (per-point penetration
        queries) than the subdivisions it saves (docs/tuning.md).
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

    def rows(self, b: int) -> slice:
        """The samples of stretch b (rows of ``P``, and of anything computed per sample)."""
        return slice(int(self.start[b]), int(self.start[b] + self.steps[b] + 1))

    def stretch(self, b: int) -> np.ndarray:
        return self.P[self.rows(b)]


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


@nb.njit(cache=True)
def _speed_limits(P, pairs, b_of, steps, v_factor):
    """v_factor * the largest key-point path length of each stretch / its steps: always feasible."""
    K = P.shape[1]
    length = np.zeros((len(steps), K))
    for i in pairs:
        for k in range(K):
            length[b_of[i], k] += math.hypot(P[i + 1, k, 0] - P[i, k, 0], P[i + 1, k, 1] - P[i, k, 1])
    v = np.empty(len(steps))
    for b in range(len(steps)):
        v[b] = v_factor * length[b].max() / steps[b]
    return v


@nb.njit(cache=True)
def _objective_step(P, interior, alpha, scale):
    """Three-point length objective: every interior sample steps along ``-(u(i-1 -> i) - u(i -> i+1))``,
    all from the same positions (a Jacobi step)."""
    K = P.shape[1]
    g = np.zeros((len(interior), K, 2))
    for j in range(len(interior)):
        i = interior[j]
        for k in range(K):
            d1x, d1y = P[i, k, 0] - P[i - 1, k, 0], P[i, k, 1] - P[i - 1, k, 1]
            d2x, d2y = P[i + 1, k, 0] - P[i, k, 0], P[i + 1, k, 1] - P[i, k, 1]
            n1, n2 = math.hypot(d1x, d1y), math.hypot(d2x, d2y)
            if n1 > 1e-12:
                g[j, k, 0] += d1x / n1
                g[j, k, 1] += d1y / n1
            if n2 > 1e-12:
                g[j, k, 0] -= d2x / n2
                g[j, k, 1] -= d2y / n2
    for j in range(len(interior)):
        i = interior[j]
        for k in range(K):
            a = scale * alpha[j, k]
            P[i, k, 0] -= a * g[j, k, 0]
            P[i, k, 1] -= a * g[j, k, 1]


@nb.njit(cache=True)
def _velocity_step(P, w, idx, vmax, b_of):
    """Project ``||P[i+1] - P[i]|| <= vmax`` for the pairs (i, i+1) of ``idx`` (no two share a
    sample); weights 1 = free, 0 = fixed, the paper's rule: both ends free, each moves half."""
    K = P.shape[1]
    for i in idx:
        v = vmax[b_of[i]]
        for k in range(K):
            dx, dy = P[i, k, 0] - P[i + 1, k, 0], P[i, k, 1] - P[i + 1, k, 1]
            d = math.hypot(dx, dy)
            wsum = w[i, k] + w[i + 1, k]
            if d <= v or d <= 1e-12 or wsum <= 0:
                continue
            s = (v - d) / wsum / d
            P[i, k, 0] += w[i, k] * s * dx
            P[i, k, 1] += w[i, k] * s * dy
            P[i + 1, k, 0] -= w[i + 1, k] * s * dx
            P[i + 1, k, 1] -= w[i + 1, k] * s * dy


@nb.njit(cache=True, inline="always")
def _worse(worst, x):
    """max(worst, x) that keeps a NaN (Python's max would drop it): a NaN sample never converges."""
    return x if not x <= worst else worst


@nb.njit(cache=True)
def _worst_link_error(X, ea, eb, lengths):
    worst = 0.0
    for e in range(len(ea)):
        a, b = ea[e], eb[e]
        worst = _worse(worst, abs(math.hypot(X[a, 0] - X[b, 0], X[a, 1] - X[b, 1]) - lengths[e]))
    return worst


@nb.njit(cache=True)
def _link_step(P, w, ea, eb, lengths, rows):
    """Least-norm step onto the linearized link constraints of every sample in ``rows``, in place.

    Per sample: ``Delta p = W J^T (J W J^T)^{-1} (l - d)``, J the Jacobian of the link lengths
    (row e: +u_e at key point a_e, -u_e at b_e, u_e the unit link vector), W the free/fixed
    weights.  For one link this is exactly the paper's ``p + (l - d)/2 * Delta p``; for a chain
    it solves all links jointly (a tridiagonal, positive-definite system), where applying the
    single-link rule link by link only diffuses the error along the chain (a compressed, collinear
    middle state takes many sweeps of it, and two or three joint steps).
    """
    E, K = len(ea), P.shape[1]
    u = np.empty((E, 2))
    err = np.empty(E)
    M = np.empty((E, E))
    step = np.empty((K, 2))
    trial = np.empty((K, 2))
    for r in rows:
        X, wr = P[r], w[r]
        before = 0.0
        for e in range(E):
            dx, dy = X[ea[e], 0] - X[eb[e], 0], X[ea[e], 1] - X[eb[e], 1]
            d = math.hypot(dx, dy)
            dm = max(d, 1e-12)
            u[e, 0], u[e, 1] = dx / dm, dy / dm
            err[e] = lengths[e] - d
            before = max(before, abs(err[e]))
        # M = J W J^T: links e and f meet where they share a key point, with the signs of their ends
        for e in range(E):
            for f in range(E):
                c = 0.0
                if ea[e] == ea[f]:
                    c += wr[ea[e]]
                if eb[e] == eb[f]:
                    c += wr[eb[e]]
                if ea[e] == eb[f]:
                    c -= wr[ea[e]]
                if eb[e] == ea[f]:
                    c -= wr[eb[e]]
                M[e, f] = c * (u[e, 0] * u[f, 0] + u[e, 1] * u[f, 1])
            M[e, e] += 1e-12
        lam = _solve(M, err)
        step[:] = 0.0
        for e in range(E):
            a, b = ea[e], eb[e]
            step[a, 0] += wr[a] * lam[e] * u[e, 0]
            step[a, 1] += wr[a] * lam[e] * u[e, 1]
            step[b, 0] -= wr[b] * lam[e] * u[e, 0]
            step[b, 1] -= wr[b] * lam[e] * u[e, 1]
        # Backtracking: far from the constraint manifold (a nearly folded link) the linearized
        # step can overshoot; halve it until the sample's worst link error does not grow.
        scale = 1.0
        for _ in range(4):
            for k in range(K):
                trial[k, 0] = X[k, 0] + scale * step[k, 0]
                trial[k, 1] = X[k, 1] + scale * step[k, 1]
            if _worst_link_error(trial, ea, eb, lengths) <= before:
                break
            scale *= 0.5
        for k in range(K):
            X[k, 0] += scale * step[k, 0]
            X[k, 1] += scale * step[k, 1]


@nb.njit(cache=True)
def _solve(M, rhs):
    """``M x = rhs`` by Gaussian elimination with partial pivoting (M is overwritten)."""
    n = len(rhs)
    x = rhs.copy()
    for c in range(n):
        p = c
        for i in range(c + 1, n):
            if abs(M[i, c]) > abs(M[p, c]):
                p = i
        if p != c:
            for j in range(n):
                M[c, j], M[p, j] = M[p, j], M[c, j]
            x[c], x[p] = x[p], x[c]
        for i in range(c + 1, n):
            f = M[i, c] / M[c, c]
            if f != 0.0:
                for j in range(c, n):
                    M[i, j] -= f * M[c, j]
                x[i] -= f * x[c]
    for c in range(n - 1, -1, -1):
        s = x[c]
        for j in range(c + 1, n):
            s -= M[c, j] * x[j]
        x[c] = s / M[c, c]
    return x


@nb.njit(cache=True)
def _violations(P, ea, eb, lengths, start, steps, pairs, b_of, vmax):
    """The largest violation (link length error, velocity excess) of each stretch."""
    K = P.shape[1]
    per = np.zeros(len(steps))
    for b in range(len(steps)):
        for i in range(start[b], start[b] + steps[b] + 1):
            per[b] = _worse(per[b], _worst_link_error(P[i], ea, eb, lengths))
    for i in pairs:
        b = b_of[i]
        lim = vmax[b] * (1 + 1e-9)
        for k in range(K):
            d = math.hypot(P[i + 1, k, 0] - P[i, k, 0], P[i + 1, k, 1] - P[i, k, 1])
            per[b] = _worse(per[b], d - lim)
    return per


@nb.njit(cache=True)
def _project(P, w, it, interior, alpha, decay, pairs, b_of, steps, v_factor, even, odd, ea, eb, lengths, rows):
    """Steps 1-3 of iteration ``it`` (module docstring), in place; returns the velocity limits
    of step 2, which the iteration's violations are measured against."""
    # 1. three-point length objective (gradient step towards the chord)
    if len(interior) and alpha.size:
        _objective_step(P, interior, alpha, math.pow(decay, float(it)))
    # 2. velocity limit as a distance constraint between consecutive samples (<= v)
    vmax = _speed_limits(P, pairs, b_of, steps, v_factor)
    _velocity_step(P, w, even, vmax, b_of)
    _velocity_step(P, w, odd, vmax, b_of)
    # 3. link-length constraints: one constraint-Jacobian projection per sample
    if len(ea):
        _link_step(P, w, ea, eb, lengths, rows)
    return vmax


@nb.njit(cache=True)
def _measure(P, it, ea, eb, lengths, start, steps, pairs, b_of, vmax, tol, s_iter, s_conv):
    """The largest violation after iteration ``it`` (NaN when a stretch's is); a stretch whose
    own violation first falls below ``tol`` records ``it`` as its iteration count."""
    per = _violations(P, ea, eb, lengths, start, steps, pairs, b_of, vmax)
    worst = 0.0
    for b in range(len(per)):
        if per[b] < tol and not s_conv[b]:
            s_iter[b], s_conv[b] = it, True
        if not per[b] <= worst and not math.isnan(worst):  # a NaN stays the worst
            worst = per[b]
    return worst


@nb.njit(cache=True)
def _iterate(P, w, max_iter, interior, alpha, decay, pairs, b_of, steps, v_factor, even, odd, ea, eb, lengths,
             rows, start, tol, s_iter, s_conv, history):
    """Iterations until the largest violation falls below ``tol`` (at most ``max_iter``), each
    one's violation into ``history``; returns how many ran."""
    for it in range(max_iter):
        vmax = _project(P, w, it, interior, alpha, decay, pairs, b_of, steps, v_factor, even, odd, ea, eb, lengths,
                        rows)
        history[it] = _measure(P, it + 1, ea, eb, lengths, start, steps, pairs, b_of, vmax, tol, s_iter, s_conv)
        if history[it] < tol:
            return it + 1
    return max_iter


def coordinate(S: Stretches, tree: KeypointTree, delta: float, opts: CoordinationOptions,
               push_out: Callable[[np.ndarray], np.ndarray] | None = None) -> Stretches:
    """Run the optimizer on the flattened stretches ``S`` in place; returns ``S``.

    ``push_out`` (optional, points ``(m, 2)`` -> pushed points) is applied to the free samples
    after each link projection: the key-point collision constraint the paper says is "easy to
    integrate" but leaves out.  Without it the symmetric link projection can push a key point
    that slides along a wall into the wall.  Without ``push_out`` the iterations run in one
    compiled call (:func:`_iterate`).
    """
    P = S.P = np.ascontiguousarray(S.P, dtype=float)
    T, K, _ = P.shape
    w = (~S.fixed).astype(float)  # inverse "mass": 0 for fixed samples
    tol = opts.tol_frac * delta
    start, steps = np.asarray(S.start, dtype=np.int64), np.asarray(S.steps, dtype=np.int64)
    # sample index pairs (i, i+1) inside one stretch, split by parity for a Gauss-Seidel sweep
    b_of = np.repeat(np.arange(len(steps)), steps + 1)
    i0 = np.arange(T - 1)
    pairs = i0[b_of[i0] == b_of[i0 + 1]]
    parity = (pairs - start[b_of[pairs]]) % 2
    even, odd = pairs[parity == 0], pairs[parity == 1]
    A, B = P[start], P[start + steps]
    v_factor, decay = float(opts.v_factor), float(opts.alpha_decay)  # an int option would compile another kernel
    vmax = _speed_limits(P, pairs, b_of, steps, v_factor)
    # interior samples for the objective; mean straight step per key point and stretch sets alpha's scale
    interior = np.flatnonzero(~S.fixed.all(axis=1))
    interior = interior[(interior > 0) & (interior < T - 1)]
    hstep = (np.linalg.norm(B - A, axis=-1) / steps[:, None])[b_of[interior]]  # (I, K)
    alpha = opts.alpha * np.maximum(hstep, 1e-3 * delta) * w[interior]
    if not opts.alpha > 0:
        alpha = np.zeros((0, K))  # no objective step (_project skips an empty alpha)
    ea, eb = tree.edges[:, 0].astype(np.int64), tree.edges[:, 1].astype(np.int64)
    lengths = np.asarray(tree.lengths, dtype=float)
    rows = np.flatnonzero(~S.fixed.all(axis=1))  # samples with something free
    S.stretch_iterations = np.zeros(len(steps), dtype=np.int64)
    S.stretch_converged = np.zeros(len(steps), dtype=bool)
    measured = (ea, eb, lengths, start, steps, pairs, b_of)
    S.initial_violation = float(_measure(P, 0, *measured, vmax, tol, S.stretch_iterations, S.stretch_converged))
    S.violations = []
    if S.initial_violation < tol:
        S.converged = True
        return S
    projected = (interior, alpha, decay, pairs, b_of, steps, v_factor, even, odd, ea, eb, lengths, rows)
    history = np.empty(opts.max_iter)
    if push_out is None:
        S.iterations = int(_iterate(P, w, opts.max_iter, *projected, start, tol, S.stretch_iterations,
                                    S.stretch_converged, history))
    else:
        free = ~S.fixed
        for it in range(opts.max_iter):
            vmax = _project(P, w, it, *projected)
            P[free] = push_out(P[free])
            history[it] = _measure(P, it + 1, *measured, vmax, tol, S.stretch_iterations, S.stretch_converged)
            S.iterations = it + 1
            if history[it] < tol:
                break
    S.violations = history[: S.iterations].tolist()
    S.converged = bool(S.violations and S.violations[-1] < tol)
    S.stretch_iterations[~S.stretch_converged] = S.iterations
    return S


def coordinate_stretches(A: np.ndarray, B: np.ndarray, tree: KeypointTree, delta: float, opts: CoordinationOptions,
                         pinned: np.ndarray | None = None,
                         push_out: Callable[[np.ndarray], np.ndarray] | None = None) -> Stretches:
    """Straight-line initial paths A[b] -> B[b] and the optimizer, in one call."""
    step = opts.step if opts.step is not None else 4.0 * delta
    S = initial_paths(A, B, steps_for(np.asarray(A), np.asarray(B), step, opts.min_steps), pinned)
    return coordinate(S, tree, delta, opts, push_out)


def _compile() -> None:
    """Compile (or load from numba's cache) the optimizer's kernels at import, outside ``plan()``."""
    tree = KeypointTree.from_edges(3, np.array([[0, 1], [1, 2]]), np.array([1.0, 1.0]), 0)
    A = np.array([[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]])
    for push_out in (None, lambda X: X):  # the compiled loop, and the step-by-step one
        coordinate_stretches(A, A[:, ::-1] + [[0.0, 1.0]], tree, 0.05, CoordinationOptions(max_iter=1), None, push_out)


at_import(__name__, _compile)
