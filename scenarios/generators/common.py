"""Shared helpers of the scenario generators: constants, checks, rounding, state sampling and certificates.

Everything here is used by more than one generator module: the robot and gap checks and the
provenance params (:func:`_setup`, :func:`_narrow_setup`), rounding to :data:`DECIMALS` decimals
(:func:`_rnd`) and the final pass through the file parser (:func:`_finish`), random valid states
(:func:`_sample_state`), and the certificates of the narrow generators: the chain sliding along a
polyline (:func:`follow_the_leader`, :func:`_slide`) and a fixed-base arm threading its last link
through a mouth (:func:`_threaded_fixed`).
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np
import shapely

from ..model import Robot, Scenario, from_json
from ..robot import PlanarChain, wrap_angle
from ..world import World

DECIMALS = 4
NARROW_MAX_WIDTHS = 2.5  # "narrow" = free gap at most this many link widths
DEFAULT_GAP_WIDTHS = 2.2
MAX_TRIES = 400
MAX_LINKS = 20
DEFAULT_WIDTH = 0.2  # the paper's link width, for its links of 0.9
LINK_WIDTHS = 4.5  # a default-width link is this many widths long (0.9 / 0.2)


class GeneratorError(ValueError):
    """The parameters describe no valid scenario (e.g. too many obstacles for the box)."""


def _rnd(x) -> np.ndarray:
    # + 0.0 turns -0.0 into 0.0 so that files do not depend on the sign of a rounded zero
    return np.round(np.asarray(x, dtype=float), DECIMALS) + 0.0


def default_width(width: float | None, link_length: float) -> float:
    """The link width to use.

    ``width`` if given, else the paper's 0.2 for links of 0.9 and longer, and for shorter links the
    same proportion (a link 4.5 widths long), so that long chains of short links stay thin enough
    to fold.

    Parameters
    ----------
    width : float or None
        The requested width; None for the default.
    link_length : float
        Length of one link, > 0.

    Returns
    -------
    float

    Examples
    --------
    >>> default_width(None, 0.9), default_width(None, 0.45), default_width(0.1, 0.9)
    (0.2, 0.1, 0.1)
    """
    if width is not None:
        return width
    if not isinstance(link_length, (int, float)) or isinstance(link_length, bool) or not link_length > 0:
        raise GeneratorError(f"link_length must be a positive number, got {link_length!r}")
    return min(DEFAULT_WIDTH, float(_rnd(link_length / LINK_WIDTHS)))


def _robot(links: int, width: float, base: str, link_length: float) -> Robot:
    if not isinstance(links, (int, np.integer)) or not 1 <= links <= MAX_LINKS:
        raise GeneratorError(f"links must be an integer from 1 to {MAX_LINKS}, got {links!r}")
    if not width > 0 or not link_length > 0:
        raise GeneratorError("width and link_length must be positive")
    if base not in ("mobile", "fixed"):
        raise GeneratorError(f"base must be 'mobile' or 'fixed', got {base!r}")
    if link_length <= width:
        raise GeneratorError(f"link_length {link_length} must exceed the width {width}")
    return Robot(tuple([float(link_length)] * int(links)), float(width), base)


def _narrow_gap(gap: float | None, width: float) -> float:
    gap = DEFAULT_GAP_WIDTHS * width if gap is None else float(gap)
    if not width < gap <= NARROW_MAX_WIDTHS * width + 1e-12:
        raise GeneratorError(f"gap {gap} must be wider than the width {width} and at most "
                             f"{NARROW_MAX_WIDTHS} widths ({NARROW_MAX_WIDTHS * width:g})")
    return gap


def _setup(args: dict[str, Any]) -> tuple[dict[str, Any], np.random.Generator, Robot]:
    """The common start of every generator, from its ``locals()``: the provenance params (with the
    width resolved first, so that they record the width used), the seeded RNG and the checked robot."""
    args["width"] = default_width(args["width"], args["link_length"])
    params = _params(args)
    robot = _robot(args["links"], args["width"], args["base"], args["link_length"])
    return params, np.random.default_rng(args["seed"]), robot


def _narrow_setup(kind: str, args: dict[str, Any], gap_name: str = "gap", wide_ok: bool = False):
    """:func:`_setup` of a narrow-passage generator, plus the checked gap (argument ``gap_name``).

    With ``wide_ok`` a gap wider than narrow is taken as given (an easy, open passage).  A fixed
    base needs 3 links: the arm threads the passage with its last link.
    """
    params, rng, robot = _setup(args)
    gap = args[gap_name]
    if wide_ok and gap is not None and float(gap) > NARROW_MAX_WIDTHS * robot.width:
        gap = float(gap)
    else:
        gap = _narrow_gap(gap, robot.width)
    if args["base"] == "fixed" and args["links"] < 3:
        raise GeneratorError(f"a fixed-base {kind} task needs at least 3 links (the arm must thread the passage)")
    return params, rng, robot, gap


def _chain_name(links: int) -> str:
    return "rod" if links == 1 else f"{links}r"


def _draft(name, bounds, obstacles, robot, start=None, goal=None) -> Scenario:
    """A scenario shell used for collision checks while the generator is still building it."""
    dof = robot.dof
    s = np.zeros(dof) if start is None else start
    g = np.zeros(dof) if goal is None else goal
    return Scenario(name, tuple(float(b) for b in bounds), [_rnd(p) for p in obstacles], robot, s, g)


def _finish(generator: str, seed: int, params: dict[str, Any], bounds, obstacles, robot: Robot, start: np.ndarray,
            goal: np.ndarray, tags: list[str], description: str, name: str | None = None,
            extra_tags: list[str] | None = None) -> Scenario:
    """The generated scenario, rounded and passed through the file parser.

    ``tags`` are the generator's own (``fixed_base`` is added for a fixed base), ``extra_tags``
    the caller's; ``name`` defaults to ``<generator>_<chain>_s<seed>``.
    """
    tags = list(tags) + (["fixed_base"] if robot.base == "fixed" else []) + list(extra_tags or [])
    scenario = Scenario(name or f"{generator}_{_chain_name(robot.n_links)}_s{seed}", tuple(float(b) for b in bounds),
                        [_rnd(p) for p in obstacles], robot, _rnd(start), _rnd(goal), sorted(set(tags)), description,
                        {"generator": generator, "seed": int(seed), "params": params})
    # through the file parser: polygons, bounds and both end states are validated exactly as on load
    return from_json(scenario.to_json())


def _params(locals_: dict[str, Any], drop=("seed",)) -> dict[str, Any]:
    out = {}
    for k, v in locals_.items():
        if k in drop or k.startswith("_") or (k in ("name", "tags") and v is None):
            continue
        out[k] = list(v) if isinstance(v, tuple) else v
    return out


def _headings_to_q(base: np.ndarray, headings: np.ndarray) -> np.ndarray:
    """Configuration from absolute link headings (a1 absolute, the rest relative, wrapped)."""
    h = np.asarray(headings, dtype=float)
    rel = np.r_[wrap_angle(h[0]), wrap_angle(np.diff(h))]
    return np.r_[base, rel]


def _sample_state(rng: np.random.Generator, world: World, base_box,
                  keep: Callable[[np.ndarray], np.ndarray] | None = None,
                  bend: float = 0.9, batch: int = 256, tries: int = 60) -> np.ndarray | None:
    """A random valid configuration with its base in ``base_box`` (a point for a fixed base).

    Relative joint angles are uniform in [-bend, bend] (moderately bent arms, as in the paper's
    figures); ``keep(P)`` filters by key points ``(N, n+1, 2)``.  Rounded before checking.
    """
    n = world.chain.n
    x0, y0, x1, y1 = base_box
    for _ in range(tries):
        Q = np.empty((batch, 2 + n))
        Q[:, 0] = rng.uniform(x0, x1, batch) if x1 > x0 else x0
        Q[:, 1] = rng.uniform(y0, y1, batch) if y1 > y0 else y0
        Q[:, 2] = rng.uniform(-math.pi, math.pi, batch)
        Q[:, 3:] = rng.uniform(-bend, bend, (batch, n - 1))
        Q = _rnd(Q)
        ok = np.ones(batch, dtype=bool) if keep is None else keep(world.chain.keypoints(Q))
        idx = np.flatnonzero(ok)
        if len(idx):
            valid = world.is_valid_batch(Q[idx])
            if valid.any():
                return Q[idx[np.flatnonzero(valid)[0]]]
    return None


def _norms(V: np.ndarray) -> np.ndarray:
    """Row norms of ``(N, 2)`` vectors, bit-equal to ``np.linalg.norm`` of each row on its own
    (that one is a BLAS dot product, which rounds differently from ``sqrt(x*x + y*y)``)."""
    V = np.ascontiguousarray(V)
    return np.sqrt(np.vecdot(V, V))


def _chord_points(G: np.ndarray, i: np.ndarray, origin: np.ndarray, L: float, window: int, spacing: float):
    """For leaders at grid indices ``i`` with the previous key point at ``origin`` (``(m, 2)``): the
    point of the grid polyline behind ``i`` at chord distance ``L`` from ``origin`` and the grid index
    before it, or ``ok`` False where there is none.

    The crossing is the last grid point at chord >= L within ``window`` points behind ``i`` (chord <=
    arc, so it is usually there), else within the whole prefix; it is linearly refined towards its
    successor, then put at exactly chord L.  Grid points are at most ``spacing`` apart, so the k-th
    point behind ``i`` is within ``|G[i] - origin| + k * spacing`` of the origin: the search starts
    where that bound reaches L and scans a short block of offsets at a time.
    """
    m = len(i)
    rows = np.arange(m)

    def chord(index):  # == np.linalg.norm(G[index] - origin, axis=-1), the same operations
        diff = G[np.maximum(index, 0)] - (origin if index.ndim == 1 else origin[:, None, :])
        return np.sqrt(diff[..., 0] * diff[..., 0] + diff[..., 1] * diff[..., 1])

    first = np.clip(np.floor((L - chord(i)) / spacing).astype(int) - 2, 0, window + 1)  # no hit before
    back = np.full(m, -1)
    todo = rows
    block = 32
    while len(todo):
        offsets = first[todo, None] + np.arange(block)[None, :]
        idx = i[todo, None] - offsets
        diff = G[np.maximum(idx, 0)] - origin[todo, None, :]
        d = np.sqrt(diff[..., 0] * diff[..., 0] + diff[..., 1] * diff[..., 1])
        hit = (d >= L) & (idx >= 0) & (offsets <= window)
        found = hit.any(axis=1)
        back[todo[found]] = offsets[found, hit[found].argmax(axis=1)]
        first[todo] += block
        todo = todo[~found & (first[todo] <= window) & (first[todo] <= i[todo])]
        block *= 4
    ok = back >= 0
    for k in np.flatnonzero(~ok & (i - window > 0)):  # rare: the crossing lies further back
        far = np.flatnonzero(np.linalg.norm(G[: i[k] + 1] - origin[k], axis=1)[::-1] >= L)
        if len(far):
            ok[k], back[k] = True, far[0]
    back = np.maximum(back, 0)
    j = i - back
    dj, dj1 = chord(j), chord(np.minimum(j + 1, i))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(dj == dj1, 0.0, np.clip((dj - L) / (dj - dj1), 0, 1))
    p = G[j] + t[:, None] * (G[np.minimum(j + 1, i)] - G[j])
    p = origin + (p - origin) * (L / np.maximum(_norms(p - origin), 1e-12))[:, None]
    return p, j, ok


def follow_the_leader(chain: PlanarChain, polyline: np.ndarray, step: float | None = None,
                      lead: str = "tip") -> np.ndarray:
    """States of the chain sliding along ``polyline`` with every key point on it.

    The leading key point (the tip, or key point 0 with ``lead="base"``) moves along the
    polyline in steps of ``step`` (default delta); each following key point is the point of
    the polyline behind the previous one at chord distance equal to the link length.  The first
    state has the whole chain on the polyline's start; the last has the leader at its end.

    Parameters
    ----------
    chain : PlanarChain
        The robot's kinematics.
    polyline : array (k, 2)
        The path of the key points, at least one chain length long.
    step : float, optional
        Distance the leader moves between states (default the robot's delta).
    lead : {"tip", "base"}
        Which end of the chain leads.

    Returns
    -------
    array (N, 2 + n)
        Configurations, angles unwrapped along the path.

    Examples
    --------
    >>> from scenarios.model import Robot
    >>> chain = PlanarChain(Robot((1.0, 1.0), 0.2))
    >>> Q = follow_the_leader(chain, np.array([[0.0, 0.0], [4.0, 0.0]]), step=0.5)
    >>> Q[0].round(6).tolist(), Q[-1].round(6).tolist()
    ([0.0, 0.0, 0.0, 0.0], [2.0, 0.0, 0.0, 0.0])
    """
    pts = np.asarray(polyline, dtype=float)
    seg = np.diff(pts, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    arc = np.r_[0.0, np.cumsum(seg_len)]
    h = 0.002  # fine resampling of the polyline; chords are found on this grid then refined
    s_grid = np.arange(0.0, arc[-1] + h / 2, h)
    G = np.c_[np.interp(s_grid, arc, pts[:, 0]), np.interp(s_grid, arc, pts[:, 1])]
    lengths = chain.lengths if lead == "base" else chain.lengths[::-1]
    need = float(np.sum(lengths))
    step = chain.delta if step is None else step
    window_links = 3
    lead_idx = np.unique(np.r_[np.arange(int(round(need / h)), len(G), max(1, int(step / h))), len(G) - 1])
    # the largest distance between neighbouring grid points (h up to rounding), bounding chords by arcs
    spacing = max(h, float(np.max(_norms(np.diff(G, axis=0)), initial=0.0))) * (1 + 1e-9)
    states = []
    for chunk in np.array_split(lead_idx, max(1, len(lead_idx) // 256)):  # all leaders at once, in chunks
        P = np.empty((len(chunk), len(lengths) + 1, 2))
        P[:, 0] = G[chunk]
        i, alive = chunk, np.ones(len(chunk), dtype=bool)
        for k, L in enumerate(lengths):
            P[:, k + 1], i, ok = _chord_points(G, i, P[:, k], L, int(window_links * L / h), spacing)
            alive &= ok
        states.append(P[alive])
    K = np.concatenate(states)
    if not len(K):
        return chain.unwrap_path(chain.from_keypoints(np.asarray([])))
    return chain.unwrap_path(chain.from_keypoints(K if lead == "base" else K[:, ::-1]))


def _certified(world: World, states: np.ndarray) -> bool:
    """Whether the piecewise-linear motion through ``states`` is valid at the judge's resolution."""
    return bool(np.all(world.is_valid_batch(world.chain.densify(states))))


def _slide(world: World, polyline: np.ndarray, failure: str) -> np.ndarray:
    """The follow-the-leader certificate along ``polyline``, tip first, checked densely; raises
    :class:`GeneratorError` with the message ``failure`` when the chain cannot make it."""
    states = follow_the_leader(world.chain, polyline)
    if not len(states) or not _certified(world, states):
        raise GeneratorError(failure)
    return states


def _room_states(rng: np.random.Generator, world: World, rooms) -> tuple[np.ndarray, np.ndarray]:
    """A random valid start and goal, one in each of two ``rooms`` given as ``(box, keep)``: the base
    inside the box ``(x0, y0, x1, y1)`` shrunk by a radius, every key point accepted by ``keep``."""
    m = world.chain.radius + 1e-3
    states = [_sample_state(rng, world, (x0 + m, y0 + m, x1 - m, y1 - m), keep=keep)
              for (x0, y0, x1, y1), keep in rooms]
    if any(s is None for s in states):
        raise GeneratorError("no valid start or goal in the rooms")
    return states[0], states[1]


def _two_link(a: np.ndarray, target: np.ndarray, L: float, elbow: float) -> tuple[float, float] | None:
    """Headings of two links of length L from a to target (elbow = +-1), or None if unreachable."""
    v = target - a
    d = float(np.hypot(*v))
    if d >= 2 * L - 1e-9 or d < 1e-9:
        return None
    beta = math.atan2(v[1], v[0])
    alpha = math.acos(d / (2 * L))
    return beta + elbow * alpha, beta - elbow * alpha


def _threaded_fixed(rng: np.random.Generator, world: World, mouth: np.ndarray, axis: np.ndarray,
                    far_side: Callable[[np.ndarray], np.ndarray], where: str) -> tuple[np.ndarray, np.ndarray]:
    """Fixed-base task: the goal threads the last link through a narrow mouth along ``axis``.

    The base sits on the near side.  The goal's joint n-1 lies on the axis just before the mouth
    with the last link along the axis; the certificate slides that joint back along the axis by
    a link length (first n-3 angles frozen, the last two links of the rest solved in closed form,
    same elbow) so that the last link leaves the passage.  The start is a random state with
    every key point on the near side.  Returns ``(start, goal)``; raises :class:`GeneratorError`
    naming ``where`` (e.g. "through the door") when no such reach is found.
    """
    chain = world.chain
    n, L, r = chain.n, float(chain.lengths[0]), chain.radius
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    perp = np.array([-axis[1], axis[0]])
    J = mouth - axis * (r + 0.1)
    reach = (n - 1) * L
    for _ in range(MAX_TRIES):
        d = rng.uniform(0.45, 0.8) * reach
        psi = rng.uniform(-1.0, 1.0)
        B = _rnd(J - axis * d * math.cos(psi) + perp * d * math.sin(psi))
        prefix = np.cumsum(np.r_[rng.uniform(-math.pi, math.pi), rng.uniform(-0.9, 0.9, max(n - 4, 0))])[: n - 3]
        a = B + np.sum(L * np.c_[np.cos(prefix), np.sin(prefix)], axis=0) if n > 3 else B
        elbow = rng.choice([-1.0, 1.0])
        slide = np.linspace(0.0, L + r + 0.15, 40)
        Q = []
        for s in slide:
            hs = _two_link(a, J - axis * s, L, elbow)
            if hs is None:
                break
            Q.append(_headings_to_q(B, np.r_[prefix, hs, math.atan2(axis[1], axis[0])]))
        if len(Q) < len(slide):
            continue
        Q = chain.unwrap_path(_rnd(np.asarray(Q)))
        if not _certified(world, Q):
            continue
        start = _sample_state(rng, world, (B[0], B[1], B[0], B[1]), keep=far_side, tries=20)
        if start is None:
            continue
        return start, Q[0]
    raise GeneratorError(f"no fixed-base reach {where} found")


def _polygon_pieces(shape, pocket: str) -> list[np.ndarray]:
    """The simple polygons of a shapely (multi)polygon or a list of polygons, in order, slivers dropped,
    rounded; a hole raises :class:`GeneratorError` with the message ``pocket``."""
    out = []
    for p in shapely.get_parts(shape):
        if p.area <= 1e-9:
            continue
        p = shapely.orient_polygons(shapely.simplify(p, 1e-6))
        if len(p.interiors):
            raise GeneratorError(pocket)
        out.append(_rnd(np.asarray(p.exterior.coords)[:-1]))
    return out
