"""Certified motions: clearances of states and the bisection that certifies a whole motion free
(or finds where it is blocked), and the judge's check and measure of whole waypoint paths."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from .geometry import segment_distance2
from .layout import COUNT, N_EDGES, N_LINKS, N_PAIRS, N_POLYS, O_LENGTHS, O_PAIRS, XMAX, XMIN, YMAX, YMIN, R, _scratch
from .validity import (
    _box_occupied,
    _inside_any_polygon,
    _keypoints,
    _limits_ok,
    _link_edges_min_d2,
    _valid,
    check_motion,
    motion_steps,
)

# out[0] of certify_motion: why a motion is not certified
CERTIFIED, COLLIDES, TOUCHES, LIMITS, NOT_FINITE = 0, 1, 2, 3, 4
# out[1]: which test failed: link k (0..n-1) against obstacles and walls, or n + p for pair p
CERT_STACK = 96  # bisection depth: 2^-96 of a motion is far below any floor


@nb.njit(cache=True)
def _state_clearances(q, F, I, xs, ys, cap, row):
    """row[k], k < n: link k's clearance to the walls and obstacles (axis distance - r, capped at
    ``cap``, -r when its axis meets an obstacle); row[n + p]: pair p's distance - 2r."""
    n = I[N_LINKS]
    r = F[R]
    if not _keypoints(q, F, I, xs, ys):
        row[:] = -np.inf
        return
    # an uncapped search looks at every cell
    grow = r + min(cap, (F[XMAX] - F[XMIN]) + (F[YMAX] - F[YMIN]))
    inside = I[N_POLYS] > 0 and _inside_any_polygon(xs[0], ys[0], F, I)
    for k in range(n):
        ax, ay, bx, by = xs[k], ys[k], xs[k + 1], ys[k + 1]
        c = min(cap, ax - F[XMIN] - r, F[XMAX] - ax - r, ay - F[YMIN] - r, F[YMAX] - ay - r,
                bx - F[XMIN] - r, F[XMAX] - bx - r, by - F[YMIN] - r, F[YMAX] - by - r)
        if inside:
            c = min(c, -r)
        elif I[N_EDGES] > 0 and _box_occupied(min(ax, bx) - grow, min(ay, by) - grow,
                                              max(ax, bx) + grow, max(ay, by) + grow, F, I):
            d2 = _link_edges_min_d2(ax, ay, bx, by, grow, F, I, -1.0)
            c = min(c, math.sqrt(d2) - r)
        row[k] = c
    op = I[O_PAIRS]
    for p in range(I[N_PAIRS]):
        i, j = I[op + 2 * p], I[op + 2 * p + 1]
        row[n + p] = math.sqrt(segment_distance2(xs[i], ys[i], xs[i + 1], ys[i + 1],
                                                 xs[j], ys[j], xs[j + 1], ys[j + 1])) - 2.0 * r


@nb.njit(cache=True)
def clearance_batch(Q, F, I, cap, out):
    """Per row of ``Q``: out[s, 0] the clearance to the walls and obstacles (capsule distance, r
    subtracted; <= -r when a link axis meets an obstacle; capped at ``cap``), out[s, 1] the least
    distance between non-adjacent capsules (2r subtracted; inf without pairs).  Counts N checks."""
    xs, ys = _scratch(F, I)
    n = I[N_LINKS]
    row = np.empty(n + I[N_PAIRS])
    I[COUNT] += Q.shape[0]
    for s in range(Q.shape[0]):
        _state_clearances(Q[s], F, I, xs, ys, cap, row)
        out[s, 0] = row[:n].min()
        out[s, 1] = row[n:].min() if row.shape[0] > n else np.inf


@nb.njit(cache=True)
def _first_blocked(row, m):
    for k in range(m):
        if not row[k] > 0.0:  # NaN too
            return k
    return -1


@nb.njit(cache=True)
def certify_motion(qa, qb, F, I, floor, out):
    """Certify the linear motion qa -> qb (the judge's interpolation) free of collision, by
    conservative advancement; True when certified.

    Over a piece [t0, t1] of the motion (length h) every point of link k moves at most
    ``V[k+1] h``, with ``V[i] = |d base| + sum_{j<i} l_j |d heading_j|`` the speed bound of key
    point i (it moves on arcs of those radii), and the distance between links i < j changes
    at most ``W_ij h``, ``W_ij = sum_{m=i..j} l_m |d heading_m|`` (only the headings from i to j
    move one relative to the other).  So the piece is free of obstacles and walls for link k
    when ``c_k(t0) + c_k(t1) > V[k+1] h`` (clearances with r subtracted), and free of
    self-contact for the pair when ``s_ij(t0) + s_ij(t1) > W_ij h`` (distance - 2r).  A piece
    whose test fails is bisected; one whose travel bound ``V[n] h`` falls below ``floor``
    is not certified: the motion touches or crosses there.  Joint limits hold throughout when
    they hold at both ends (a linear motion is monotone in every angle).  The pieces are taken
    in order, so the failure reported is the first along the motion.

    ``out`` (3,) receives the outcome (:data:`CERTIFIED`, :data:`COLLIDES` -- a state of the
    motion is invalid, :data:`TOUCHES` -- the floor was reached, :data:`LIMITS`,
    :data:`NOT_FINITE`), the test that failed (link k, or n + pair index; -1 for none) and
    the motion parameter t where it failed.  Each state evaluated counts one check.
    """
    n, P = I[N_LINKS], I[N_PAIRS]
    dof = 2 + n
    m = n + P
    out[0], out[1], out[2] = CERTIFIED, -1.0, 0.0
    d = np.empty(dof)
    if qa.shape[0] != dof or qb.shape[0] != dof or motion_steps(qa, qb, F, I, d) < 0 or not (
            math.isfinite(qa[0]) and math.isfinite(qa[1])):
        out[0] = NOT_FINITE
        return False
    for end, t in ((qa, 0.0), (qb, 1.0)):
        if not _limits_ok(end, F, I):
            out[0], out[2] = LIMITS, t
            return False
    # speed bounds of the key points and of the pairs' relative motion
    ol = int(F[O_LENGTHS])
    V = np.empty(n + 1)
    arm = np.empty(n)
    V[0] = math.hypot(d[0], d[1])
    heading = 0.0
    for k in range(n):
        heading += d[2 + k]
        arm[k] = F[ol + k] * abs(heading)
        V[k + 1] = V[k] + arm[k]
    rate = np.empty(m)
    for k in range(n):
        rate[k] = V[k + 1]
    op = I[O_PAIRS]
    for p in range(P):
        i, j = I[op + 2 * p], I[op + 2 * p + 1]
        w = 0.0
        for k in range(i, j + 1):
            w += arm[k]
        rate[n + p] = w
    # a clearance above the whole motion's travel is as good as any larger one
    cap = V[n] * (1.0 + 1e-9) + 1e-12
    xs, ys = _scratch(F, I)
    q = np.empty(dof)
    left = np.empty(m)
    stack_t = np.empty(CERT_STACK)
    stack = np.empty((CERT_STACK, m))
    # the ends first with the cheap boolean test, which stops at the first violation: a motion
    # towards an invalid state fails without computing a clearance (each end counts once)
    for end, t in ((qb, 1.0), (qa, 0.0)):
        I[COUNT] += 1
        if not _valid(end, F, I, xs, ys):
            _state_clearances(end, F, I, xs, ys, cap, left)
            out[0], out[1], out[2] = COLLIDES, max(0, _first_blocked(left, m)), t
            return False
    _state_clearances(qa, F, I, xs, ys, cap, left)
    _state_clearances(qb, F, I, xs, ys, cap, stack[0])
    for row, t in ((left, 0.0), (stack[0], 1.0)):
        k = _first_blocked(row, m)
        if k >= 0:
            out[0], out[1], out[2] = COLLIDES, k, t
            return False
    t_left, top = 0.0, 0
    stack_t[0] = 1.0
    while top >= 0:
        t_right = stack_t[top]
        h = t_right - t_left
        right = stack[top]
        failed = -1
        for k in range(m):
            if left[k] + right[k] <= rate[k] * h:
                failed = k
                break
        if failed < 0:  # certified up to t_right: advance
            for k in range(m):
                left[k] = right[k]
            t_left = t_right
            top -= 1
            continue
        if V[n] * h <= floor or top + 1 >= CERT_STACK:
            out[0], out[1], out[2] = TOUCHES, failed, 0.5 * (t_left + t_right)
            return False
        t_mid = 0.5 * (t_left + t_right)
        for k in range(dof):
            q[k] = qa[k] + t_mid * d[k]
        top += 1
        stack_t[top] = t_mid
        I[COUNT] += 1
        # the midpoint only enters tests over pieces of length h / 2, which need no clearance
        # above V[n] h / 2: capping there keeps the edge search near the chain
        _state_clearances(q, F, I, xs, ys, 0.5 * V[n] * h * (1.0 + 1e-9) + 1e-12, stack[top])
        k = _first_blocked(stack[top], m)
        if k >= 0:
            out[0], out[1], out[2] = COLLIDES, k, t_mid
            return False
    return True


@nb.njit(cache=True)
def check_motion_certified(qa, qb, F, I, floor, out):
    """The planners' certified motion check: the δ samples first (:func:`check_motion`, whose
    boolean tests stop at the first invalid state, so most colliding motions are rejected
    cheaply), then the certificate (:func:`certify_motion`) of a motion whose samples pass.
    True exactly when the motion is certified."""
    if not check_motion(qa, qb, F, I):
        out[0], out[1], out[2] = COLLIDES, -1.0, 0.0
        return False
    return certify_motion(qa, qb, F, I, floor, out)


@nb.njit(cache=True)
def certify_motions(QA, QB, F, I, floor, out):
    """:func:`certify_motion` of every motion ``QA[s] -> QB[s]`` (rows of (N, 2+n) arrays) in one
    call, each outcome into ``out[s]`` ((N, 3), as ``out`` of :func:`certify_motion`); returns
    how many are certified.  Counts the states it evaluates."""
    certified = 0
    for s in range(QA.shape[0]):
        certified += certify_motion(QA[s], QB[s], F, I, floor, out[s])
    return certified


UNCHECKED, VALID, INVALID = 0, 1, 2  # what check_paths knows of a waypoint


@nb.njit(cache=True, inline="always")
def _sample(qa, qb, d, j, m, q):
    """Sample j of the m steps of the judge's interpolation qa -> qb (``d``: its step,
    :func:`motion_steps`) into ``q``: ``qa + (j / m) d``, the end exactly qb."""
    if j == m:
        q[:] = qb
    else:
        t = j / m
        for k in range(q.shape[0]):
            q[k] = qa[k] + t * d[k]


@nb.njit(cache=True)
def check_paths(W, starts, F, I, floor, ok, bad_q):
    """The judge's check of every motion of several waypoint paths: path k is
    ``W[starts[k] : starts[k + 1]]``, and its motions fill ``ok`` and ``bad_q`` (one row a
    motion, the paths' motions in order).

    A motion is ok when each of its δ samples (:func:`motion_steps`, both ends included) is valid
    and :func:`certify_motion` certifies it.  The samples are taken in order along the path, each
    waypoint once, stopping at a motion's first invalid one, which goes to ``bad_q`` (else the
    state where the certificate failed); rows of ok motions are left as they are.  Counts the
    states it evaluates."""
    dof = 2 + I[N_LINKS]
    xs, ys = _scratch(F, I)
    d = np.empty(dof)
    q = np.empty(dof)
    out = np.empty(3)
    row = 0
    for p in range(len(starts) - 1):
        start = UNCHECKED  # what is known of the motion's first waypoint (the last one's end)
        for w in range(starts[p], starts[p + 1] - 1):
            qa, qb = W[w], W[w + 1]
            m = motion_steps(qa, qb, F, I, d)
            first_bad = -1  # sample index of the first invalid one, m = the end waypoint
            if m < 0:  # a non-finite step: the non-finite end is the failing state
                first_bad = 0
                q[:] = qb if math.isfinite(qa.sum()) else qa
            elif start == INVALID:
                first_bad = 0
                q[:] = qa
            for j in range(0 if start == UNCHECKED else 1, m + 1):
                if first_bad >= 0:
                    break
                _sample(qa, qb, d, j, m, q)
                I[COUNT] += 1
                if not _valid(q, F, I, xs, ys):
                    first_bad = j
            start = VALID if first_bad < 0 else (INVALID if first_bad == m else UNCHECKED)
            if first_bad >= 0:
                ok[row] = False
                bad_q[row] = q
            elif certify_motion(qa, qb, F, I, floor, out):
                ok[row] = True
            else:
                ok[row] = False
                t = out[2]
                for k in range(dof):
                    bad_q[row, k] = qa[k] + t * d[k]
            row += 1


@nb.njit(cache=True)
def motion_sweeps(W, starts, F, I, out):
    """The key points' summed travel along each motion of several waypoint paths (path k is
    ``W[starts[k] : starts[k + 1]]``; one row of ``out`` a motion, in order): the sum over its
    δ samples (:func:`motion_steps`, both ends) of every key point's move from the sample before,
    whose total over a path is the judge's sweep length.  Not a state check: not counted."""
    n = I[N_LINKS]
    dof = 2 + n
    d = np.empty(dof)
    q = np.empty(dof)
    xs, ys = np.empty((2, n + 1)), np.empty((2, n + 1))
    row = 0
    for p in range(len(starts) - 1):
        for w in range(starts[p], starts[p + 1] - 1):
            qa, qb = W[w], W[w + 1]
            m = motion_steps(qa, qb, F, I, d)
            _keypoints(qa, F, I, xs[0], ys[0])
            total = 0.0
            for j in range(1, m + 1):
                _sample(qa, qb, d, j, m, q)
                cur, prev = j % 2, 1 - j % 2
                _keypoints(q, F, I, xs[cur], ys[cur])
                for k in range(n + 1):
                    total += math.hypot(xs[cur, k] - xs[prev, k], ys[cur, k] - ys[prev, k])
            out[row] = total if m >= 1 else np.nan
            row += 1
