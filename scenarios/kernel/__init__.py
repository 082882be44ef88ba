"""The compiled collision kernel of the planar-chain world (numba, ``@njit(cache=True)``).

One world is packed into two flat arrays, ``F`` (float64) and ``I`` (int64), so that a call
from Python passes three arrays and nothing else: numba's dispatcher costs ~0.1 us per
argument, more than the check itself on an open world.  :func:`pack` builds them;
:class:`scenarios.World` (backend ``"kernel"``, the default) holds them and calls
:func:`valid_one`, :func:`valid_batch`, :func:`check_motion` and :func:`clearance_batch`;
:func:`link_distances` serves planners that measure gaps between a chain's own links, and
:func:`nearest_obstacle_points` those that measure (and push along) the way to the nearest obstacle,
:func:`disc_contact` and :func:`obstacle_nearest` those that push key-point discs out of contact,
:func:`segment_clear` those that place discs and link capsules with a clearance of their own,
:func:`step_toward` those that grow trees of states, and :func:`check_paths` and
:func:`motion_sweeps` those that check and measure whole waypoint paths by the judge's rule.

The predicate is exactly the one of DESIGN.md and of the shapely backend:

* joint limits (``lo - 1e-9 <= a <= hi + 1e-9``; NaN fails);
* every key point strictly inside the bounds shrunk by r (a capsule is the hull of its end
  discs; NaN and infinite coordinates fail);
* no two non-adjacent links within 2r (exact segment distance);
* no link axis within r of an obstacle: within r of one of its edges, or -- when no edge is
  near -- key point 0 inside a polygon (a connected chain that meets no edge is inside an
  obstacle entirely or not at all).

Broad phase: a uniform grid over the bounds; each cell lists the edges whose box meets it and
the polygons whose box meets it (CSR arrays), and a summed-area table of the cells some polygon
box meets clears a box in four look-ups.  A chain whose box grown by r meets no such cell
touches no obstacle; otherwise each link whose grown box meets one looks at the edges of the
cells it covers (grown by r + cap for capped clearances).

Inlining: the small helpers of the validity test are ``inline="always"`` (numba does not inline
across its functions by itself; this halves the cost of a valid state on an open world with no
compile-time cost).  ``_valid`` and the edge query are not: inlined at their seven call sites they
would make a cold compile three to six times longer.

Every state checked adds one to the packed world's count, which :attr:`World.checks` reads
(:func:`checks`), so counting costs nothing on the Python side.

The packing layout (:mod:`scenarios.kernel.layout`: the offsets into ``F`` and ``I``) stays inside
this package; callers use :func:`pack` and the accessors :func:`checks`, :func:`reset_checks`,
:func:`n_links` and :func:`wraps`, and compiled callers the kernels' own functions.

Compilation happens at import, from numba's on-disk cache when it is there and fresh (numba
recompiles a stale entry by itself; a corrupt one is deleted and recompiled);
:func:`compile_seconds` is the one-off cost the benchmark records in ``environment.json``.
"""

from __future__ import annotations

import os
import time

_T0 = time.perf_counter()

import numba as nb  # noqa: E402 -- after _T0, so that compile_seconds() counts numba's import
import numpy as np  # noqa: E402

from . import certified, geometry, layout, services, validity  # noqa: E402
from .certified import (  # noqa: E402
    CERT_STACK,
    CERTIFIED,
    COLLIDES,
    INVALID,
    LIMITS,
    NOT_FINITE,
    TOUCHES,
    UNCHECKED,
    VALID,
    certify_motion,
    certify_motions,
    check_motion_certified,
    check_paths,
    clearance_batch,
    motion_sweeps,
)
from .geometry import segment_distance2  # noqa: E402
from .layout import checks, n_links, pack, reset_checks, wraps  # noqa: E402 -- the packed layout's accessors
from .services import (  # noqa: E402
    disc_contact,
    link_distances,
    nearest_obstacle_points,
    obstacle_nearest,
    segment_clear,
    segments_clear,
)
from .validity import (  # noqa: E402
    _keypoints,
    _limits_ok,
    _motion_sweep,
    check_motion,
    motion_steps,
    step_toward,
    valid_batch,
    valid_one,
    wrap,
)

# The inlined helpers that compiled callers in other modules build on (wsplan's unfolding of
# self-crossings): the joint-limit test, forward kinematics into x and y arrays, and the sweep
# bound of a motion (with its step into ``d``).
limits_ok, keypoints_xy, motion_sweep = _limits_ok, _keypoints, _motion_sweep


VALID_ONE_SIGNATURE = (nb.float64[::1], nb.float64[::1], nb.int64[::1])


def warm_up() -> float:
    """Compile (or load from the cache) every kernel on a tiny world; returns the seconds taken."""
    t0 = time.perf_counter()
    if not valid_one.signatures:  # a second warm-up (after a corrupt cache) finds it compiled
        valid_one.compile(VALID_ONE_SIGNATURE)
    F, I = pack(np.array([1.0, 1.0]), 0.1, 0.05, np.array([0.0, 0.0, 4.0, 4.0]),
                [np.array([[3.0, 3.0], [3.5, 3.0], [3.5, 3.5]])], np.zeros((0, 2)), np.array([True, True]), None)
    q = np.array([1.0, 1.0, 0.0, 0.5])
    valid_one(q, F, I)
    valid_batch(q[None], F, I, np.empty(1, dtype=np.bool_))
    check_motion(q, q + 0.1, F, I)
    clearance_batch(q[None], F, I, np.inf, np.empty((1, 2)))
    certify_motion(q, q + 0.1, F, I, 1e-9, np.empty(3))
    check_motion_certified(q, q + 0.1, F, I, 1e-9, np.empty(3))
    certify_motions(q[None], q[None] + 0.1, F, I, 1e-9, np.empty((1, 3)))
    link_distances(np.zeros((1, 3, 2)), np.zeros(1, dtype=np.int64), np.ones(1, dtype=np.int64), np.empty((1, 1)))
    nearest_obstacle_points(np.ones((1, 2)), np.ones((1, 2)), 1.0, F, I, np.empty((1, 5)))
    segments_clear(np.ones((1, 2)), np.ones((1, 2)), 0.1, F, I, np.empty(1, dtype=np.bool_))
    segment_clear(1.0, 1.0, 1.0, 1.0, 0.1, F, I)
    disc_contact(3.2, 3.1, F, I)
    obstacle_nearest(2.9, 3.1, 0.5, F, I)
    step_toward(q, q + 1.0, 0.5, F, I, np.empty_like(q), np.empty(2 * (len(q) - 1)))
    return time.perf_counter() - t0


_MODULES = (layout, geometry, validity, certified, services)


def _dispatchers() -> list:
    return [v for m in _MODULES for v in vars(m).values() if isinstance(v, nb.core.registry.CPUDispatcher)]


def _drop_cache() -> None:
    """Forget the on-disk cache of every kernel: delete its files, else stop using it."""
    from numba.core.caching import NullCache

    for d in _dispatchers():
        path = getattr(getattr(d, "_cache", None), "_cache_path", None)
        try:
            for f in os.listdir(path) if path else ():
                if f.startswith(tuple(f"{m.__name__.rsplit('.', 1)[1]}." for m in _MODULES)) and f.endswith(
                        (".nbi", ".nbc")):
                    os.remove(os.path.join(path, f))
        except OSError:
            d._cache = NullCache()


try:
    warm_up()
except Exception:  # noqa: BLE001 -- a corrupt cache entry: numba raises while loading it
    _drop_cache()
    warm_up()
valid_one.disable_compile()  # its one signature only, as an eager one would (see valid_one)
_COMPILE_S = time.perf_counter() - _T0


def compile_seconds() -> float:
    """One-off cost of importing numba and compiling or loading the kernels in this process."""
    return _COMPILE_S


__all__ = [
    "CERTIFIED", "CERT_STACK", "COLLIDES", "INVALID", "LIMITS", "NOT_FINITE", "TOUCHES", "UNCHECKED", "VALID",
    "certify_motion", "certify_motions", "check_motion", "check_motion_certified", "check_paths", "checks",
    "clearance_batch", "disc_contact", "link_distances", "motion_steps", "motion_sweeps", "n_links",
    "nearest_obstacle_points", "obstacle_nearest", "pack", "reset_checks", "segment_clear", "segment_distance2",
    "segments_clear", "step_toward", "valid_batch", "valid_one", "wrap", "wraps", "compile_seconds",
    "limits_ok", "keypoints_xy", "motion_sweep", "warm_up", "VALID_ONE_SIGNATURE",
]
