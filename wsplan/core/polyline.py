"""Polyline helpers shared by the stages: arclength, points at arclength parameters, resampling,
duplicate-vertex removal and the unit vector (compiled with numba where the trail relaxation calls them
in its loops).

Paper: no step of it (helpers of Section 3's disc paths and of the trails along them).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from wsplan.core.compiled import at_import


def unit(v: np.ndarray) -> np.ndarray:
    """``v`` scaled to length 1; the zero vector where ``v`` is shorter than 1e-12.

    Examples
    --------
    >>> unit(np.array([3.0, 4.0])).tolist(), unit(np.zeros(2)).tolist()
    ([0.6, 0.8], [0.0, 0.0])
    """
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else np.zeros_like(v)


def end_cosines(leaving: np.ndarray, path: np.ndarray, joining: np.ndarray) -> np.ndarray:
    """How smoothly polyline ``path`` (at least two vertices) carries on from direction ``leaving``
    at its start and into direction ``joining`` at its end: the two cosines ``(2,)``, 1 for a smooth
    way on, -1 for a cusp (a chain end's departure and arrival as a leader).

    Examples
    --------
    >>> end_cosines(np.array([1.0, 0.0]), np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]),
    ...             np.array([0.0, -1.0])).tolist()
    [1.0, -1.0]
    """
    return np.array([unit(leaving) @ unit(path[1] - path[0]), unit(path[-1] - path[-2]) @ unit(joining)])


def clean_polyline(T: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Drop consecutive duplicate vertices (zero-length segments)."""
    T = np.asarray(T, dtype=float)
    if len(T) < 2:
        return T
    keep = np.r_[True, np.linalg.norm(np.diff(T, axis=0), axis=1) > eps]
    return T[keep]


def arclength(T: np.ndarray) -> np.ndarray:
    """Cumulative arclength at each vertex of polyline ``T`` ``(m, 2)`` -> ``(m,)`` (compiled:
    :func:`_arclength`)."""
    return _arclength(np.ascontiguousarray(T, dtype=float))


def point_at(T: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points of polyline T at arclength parameters ``s`` ``(M,)`` (compiled: :func:`_point_at1`)."""
    return _points_at(np.ascontiguousarray(T, dtype=float), np.ascontiguousarray(c, dtype=float),
                      np.ascontiguousarray(np.atleast_1d(s), dtype=float))


def resample(T: np.ndarray, h: float) -> np.ndarray:
    """Polyline T resampled at (about) spacing h, both ends kept (compiled: :func:`_resample`).

    Examples
    --------
    >>> resample(np.array([[0.0, 0.0], [1.0, 0.0]]), 0.3).round(2).tolist()
    [[0.0, 0.0], [0.25, 0.0], [0.5, 0.0], [0.75, 0.0], [1.0, 0.0]]
    """
    return _resample(np.ascontiguousarray(T, dtype=float), float(h))


@nb.njit(cache=True, inline="always")
def _point_at1(T, c, s):
    """The point of polyline T at arclength parameter ``s``: ``(x, y)``."""
    i = min(max(np.searchsorted(c, s, side="right") - 1, 0), len(T) - 2)
    seg = c[i + 1] - c[i]
    t = (s - c[i]) / seg if seg > 0 else 0.0
    return T[i, 0] + t * (T[i + 1, 0] - T[i, 0]), T[i, 1] + t * (T[i + 1, 1] - T[i, 1])


@nb.njit(cache=True)
def _points_at(T, c, s):
    out = np.empty((len(s), 2))
    for k in range(len(s)):
        out[k, 0], out[k, 1] = _point_at1(T, c, s[k])
    return out


@nb.njit(cache=True)
def _arclength(T):
    """:func:`arclength`: each segment's length the square root of its summed squared sides,
    accumulated from the first vertex (numpy's norm and cumsum order, the same floats)."""
    c = np.zeros(len(T))
    for k in range(len(T) - 1):
        dx, dy = T[k + 1, 0] - T[k, 0], T[k + 1, 1] - T[k, 1]
        c[k + 1] = c[k] + math.sqrt(dx * dx + dy * dy)
    return c


@nb.njit(cache=True)
def _resample(T, h):
    """:func:`resample`: points at ``i * step`` along the arclength as numpy's linspace places
    them, the last one exactly at the end."""
    c = _arclength(T)
    n = max(1, int(math.ceil(c[-1] / h)))
    out = np.empty((n + 1, 2))
    step = c[-1] / n
    for k in range(n + 1):
        out[k, 0], out[k, 1] = _point_at1(T, c, c[-1] if k == n else k * step)
    return out


def _compile() -> None:
    """Compile (or load from numba's cache) the polyline kernels at import, outside ``plan()``."""
    T = np.array([[0.5, 1.0], [1.0, 1.0], [2.5, 1.8], [3.5, 3.5]])
    point_at(T, arclength(T), np.array([0.5]))
    resample(T, 0.3)


at_import(__name__, _compile)
