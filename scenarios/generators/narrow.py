"""Narrow-passage generators: a door in a wall, the paper's dead-end corridor, an S-shaped channel.

All three share one set-up (:func:`~scenarios.generators.common._narrow_setup`: params, RNG,
robot, the checked gap) and one ending: for a mobile base the certificate through the passage
(:func:`~scenarios.generators.common._slide`) and random states in the rooms at either end
(:func:`~scenarios.generators.common._room_states`); for a fixed base the last link threaded
into the passage (:func:`~scenarios.generators.common._threaded_fixed`).
"""

from __future__ import annotations

import math

import numpy as np
import shapely

from ..model import Scenario
from ..world import World
from .common import (
    NARROW_MAX_WIDTHS,
    GeneratorError,
    _certified,
    _chain_name,
    _draft,
    _finish,
    _narrow_setup,
    _polygon_pieces,
    _rnd,
    _room_states,
    _slide,
    _threaded_fixed,
)
from .polygons import _place_polygons


def door(seed: int, links: int = 4, width: float | None = None, base: str = "mobile", *, link_length: float = 0.9,
         gap: float | None = None, thickness: float = 0.3, size: tuple[float, float] | None = None,
         name: str | None = None, tags: list[str] | None = None) -> Scenario:
    """Two rooms split by a wall across the box, joined by one door of width ``gap``.

    Mobile base: start in the left room, goal in the right room; certificate = the straight
    chain sliding through the door.  Fixed base (>= 3 links): the goal reaches through the door
    with the last link.

    Parameters
    ----------
    seed, links, width, base, link_length, name, tags
        The parameters every generator takes (:mod:`scenarios.generators`).
    gap : float, optional
        Free width of the door (default 2.2 widths; narrow: ``width < gap <= 2.5 width``).  Wider
        doors are accepted with ``gap > 2.5 width`` (tagged ``open`` instead of
        ``narrow_passage``) for easy smoke tests.
    thickness : float
        Wall thickness.
    size : (float, float), optional
        The box (default: rooms 1.3 chain lengths wide).

    Returns
    -------
    Scenario

    Examples
    --------
    >>> s = door(3, links=2)
    >>> s.name, s.tags, len(s.obstacles)
    ('door_2r_s3', ['door', 'narrow_passage'], 2)
    """
    params, rng, robot, gap = _narrow_setup("door", dict(locals()), wide_ok=True)
    width = robot.width
    C = links * link_length
    if size is None:
        room = max(4.0, 1.3 * C)
        size = (round(2 * room + thickness, 1), round(max(6.0, 1.6 * C), 1))
    W, H = (float(v) for v in size)
    bounds = (0.0, 0.0, W, H)
    xw = W / 2
    yd = float(_rnd(rng.uniform(0.3 * H, 0.7 * H)))
    x0, x1 = xw - thickness / 2, xw + thickness / 2
    obstacles = [np.array([[x0, 0.0], [x1, 0.0], [x1, yd - gap / 2], [x0, yd - gap / 2]]),
                 np.array([[x0, yd + gap / 2], [x1, yd + gap / 2], [x1, H], [x0, H]])]
    world = World(_draft("draft", bounds, obstacles, robot))
    r = robot.radius
    left = lambda P: np.all(P[..., 0] < x0 - r - 0.05, axis=-1)  # noqa: E731
    right = lambda P: np.all(P[..., 0] > x1 + r + 0.05, axis=-1)  # noqa: E731
    if base == "mobile":
        line = np.array([[x0 - C - r - 0.3, yd], [x1 + C + r + 0.3, yd]])
        _slide(world, line, "no straight motion through the door; widen the gap or the box")
        start, goal = _room_states(rng, world, [((0.0, 0.0, x0, H), left), ((x1, 0.0, W, H), right)])
    else:
        start, goal = _threaded_fixed(rng, world, np.array([x0, yd]), np.array([1.0, 0.0]), left, "through the door")
    narrow = gap <= NARROW_MAX_WIDTHS * width + 1e-12
    tags_ = ["door", "narrow_passage" if narrow else "open"]
    what = "reaches through" if base == "fixed" else "passes"
    desc = (f"{_chain_name(links)} arm, {base} base, {what} a door {gap:g} wide "
            f"({gap / width:.2g} widths) in a wall {thickness:g} thick")
    return _finish("door", seed, params, bounds, obstacles, robot, start, goal, tags_, desc, name, tags)


def _block(rng: np.random.Generator, x0: float, x1: float, y_edge: float, depth: tuple[float, float], up: bool,
           H: float) -> np.ndarray:
    """A quadrilateral with one exact horizontal edge at ``y_edge`` (the corridor side) from x0
    to x1 and a randomly slanted far edge ``depth`` away (clipped to the box)."""
    s = 1.0 if up else -1.0
    d0, d1 = rng.uniform(*depth, 2)
    far0 = float(np.clip(y_edge + s * d0, 0.0, H))
    far1 = float(np.clip(y_edge + s * d1, 0.0, H))
    pts = [[x0, y_edge], [x1, y_edge], [x1, far1], [x0, far0]]
    return _rnd(pts)


def corridor(seed: int, links: int = 4, width: float | None = None, base: str = "mobile", *, link_length: float = 0.9,
             gap: float | None = None, clutter: int = 2, clutter_gap: float | None = None,
             size: tuple[float, float] | None = None, name: str | None = None,
             tags: list[str] | None = None) -> Scenario:
    """The paper's Fig. env1: the arm starts inside a long dead-end corridor and must reach the
    lower right corner with its orientation reversed.

    Layout: a corridor of width ``gap`` along the upper left, closed by the left wall and open to
    the right; a slot of width ``gap`` along the bottom edge in the lower right, open to the
    left, closed by the right wall; ``clutter`` random polygons in between, at least
    ``clutter_gap`` (default 3 widths) from everything.  The start lies straight in the corridor
    with key point 0 at the mouth, so the arm leaves leading with key point 0; the goal lies
    straight in the slot with key point 0 at the slot's mouth, so the arm must enter tip first:
    it has to turn around in the open middle.  Certificates: sliding out of the corridor and
    into the slot; the disc roadmap connects the middle.

    Fixed base (>= 3 links): the base stands in the open middle and the goal threads the last
    link into the corridor (no reversal).

    Parameters
    ----------
    seed, links, width, base, link_length, name, tags
        The parameters every generator takes (:mod:`scenarios.generators`).
    gap : float, optional
        Width of the corridor and of the slot (default 2.2 widths, at most 2.5).
    clutter : int
        Number of random polygons in the middle.
    clutter_gap : float, optional
        Their distance from everything (default 3 widths).
    size : (float, float), optional
        The box (default: long enough for the corridor, the slot and a turn).

    Returns
    -------
    Scenario

    Examples
    --------
    >>> s = corridor(2, links=2, clutter=0)
    >>> s.tags, s.start[2:].round(4).tolist()
    (['corridor', 'narrow_passage', 'reversal'], [3.1416, 0.0])
    """
    params, rng, robot, gap = _narrow_setup("corridor", dict(locals()), "gap")
    width = robot.width
    r = robot.radius
    C = links * link_length
    Lc = C + 2 * r + 0.6  # corridor length: holds the whole chain
    Ls = C + 2 * r + 0.4  # goal slot length
    if size is None:
        size = (round(max(12.0, Lc + Ls + max(3.0, C)), 1), round(max(9.0, 2.3 * C), 1))
    W, H = (float(v) for v in size)
    bounds = (0.0, 0.0, W, H)
    yc = float(_rnd(H - rng.uniform(1.4, 2.0)))
    cg = 3 * width if clutter_gap is None else float(clutter_gap)
    obstacles = [
        _block(rng, 0.0, Lc, yc + gap / 2, (0.8, 1.4), True, H),
        _block(rng, 0.0, Lc, yc - gap / 2, (1.0, 1.6), False, H),
        _block(rng, W - Ls, W, gap, (0.8, 1.3), True, H),
    ]
    # keep the approach lanes in front of both mouths and a turning area free of clutter
    lane_out = shapely.box(Lc - 0.1, yc - gap / 2 - 0.6, Lc + C + 1.0, yc + gap / 2 + 0.6)
    lane_in = shapely.box(W - Ls - C - 1.0, 0.0, W - Ls + 0.1, gap + 0.6)
    turn = shapely.Point(W / 2, H / 2).buffer(0.55 * C + 0.3)
    middle = shapely.box(0.0, 0.0, W, H)
    blocks = [shapely.Polygon(p) for p in obstacles]
    obstacles += _place_polygons(rng, middle, int(clutter), (0.4, 0.9), 0.5, cg, avoid=[lane_out, lane_in, turn],
                                 existing=blocks)
    draft = _draft("draft", bounds, obstacles, robot)
    world = World(draft)
    chain = world.chain
    q_out = q_in = None
    if base == "mobile":
        # start: straight, heading pi (tip towards the dead end), key point 0 just inside the mouth
        start = _rnd(np.r_[Lc - r - 0.1, yc, math.pi, np.zeros(links - 1)])
        out = start.copy()
        out[0] += C + r + 0.4
        goal = _rnd(np.r_[W - r - 0.15 - C, gap / 2, 0.0, np.zeros(links - 1)])
        q_in = goal.copy()
        q_in[0] -= C + r + 0.4
        q_out = out
        if not (_certified(world, np.vstack([start, out])) and _certified(world, np.vstack([q_in, goal]))):
            raise GeneratorError("the corridor or the slot cannot be traversed; widen the gap")
        from ..geometry import disc_roadmap  # imports scipy: only when a corridor is built

        roadmap = disc_roadmap(draft, conservative=True)
        a, b = chain.keypoints(q_out)[0], chain.keypoints(q_in)[0]
        if not all(math.isfinite(roadmap.shortest_path(p, q)[0]) for p in a for q in b[:1]):
            raise GeneratorError("clutter disconnects the corridor from the goal slot")
    else:
        below = lambda P: ~np.any((P[..., 0] < Lc + r + 0.05) & (P[..., 1] > yc - gap / 2 - 0.2), axis=-1)  # noqa: E731
        start, goal = _threaded_fixed(rng, world, np.array([Lc, yc]), np.array([-1.0, 0.0]), below, "into the corridor")
    tags_ = ["corridor", "narrow_passage"] + ([] if base == "fixed" else ["reversal"])
    if base == "mobile":
        desc = (f"paper Fig. env1: {_chain_name(links)} arm, mobile base, starts in a dead-end corridor "
                f"{gap:g} wide ({gap / width:.2g} widths); the goal in the lower right slot needs the arm reversed")
    else:
        desc = f"{_chain_name(links)} arm, fixed base, reaches into a dead-end corridor {gap:g} wide"
    return _finish("corridor", seed, params, bounds, obstacles, robot, start, goal, tags_, desc, name, tags)


def _s_curve(start: np.ndarray, turns_deg: list[float], radius: float, straights: np.ndarray,
             lead: float, step_deg: float = 10.0) -> np.ndarray:
    """Centre line: a straight ``lead``, then arcs of ``radius`` turning by ``turns_deg`` (positive
    = left), separated by ``straights``, then a straight ``lead``; arcs as polylines of at most
    ``step_deg`` per vertex."""
    p = np.asarray(start, dtype=float)
    h = 0.0
    pts = [p, p + lead * np.array([1.0, 0.0])]
    for k, turn in enumerate(turns_deg):
        t = math.radians(turn)
        m = max(1, int(math.ceil(abs(turn) / step_deg)))
        c = pts[-1] + radius * np.array([-math.sin(h), math.cos(h)]) * np.sign(t)  # arc centre
        for i in range(1, m + 1):
            a = h + t * i / m
            pts.append(c - radius * np.array([-math.sin(a), math.cos(a)]) * np.sign(t))
        h += t
        length = straights[k] if k < len(straights) else lead
        pts.append(pts[-1] + length * np.array([math.cos(h), math.sin(h)]))
    return np.asarray(pts)


def zigzag(seed: int, links: int = 4, width: float | None = None, base: str = "mobile", *, link_length: float = 0.9,
           gap: float | None = None, bends: int = 3, turn: float = 60.0, bend_radius: float | None = None,
           room: float | None = None, name: str | None = None, tags: list[str] | None = None) -> Scenario:
    """An S-shaped channel of width ``gap`` between two rooms.

    Parameters
    ----------
    seed, links, width, base, link_length, name, tags
        The parameters every generator takes (:mod:`scenarios.generators`).
    gap : float, optional
        Width of the channel (default 2.2 widths, at most 2.5).
    bends : int
        Number of arcs; the first and the last turn by ``turn`` degrees, the ones between by
        ``2 * turn``, alternating left and right (the first side is random), so the channel enters
        and leaves horizontally: 2 bends make a step, 3 a zigzag.
    turn : float
        Degrees, 0 < turn <= 90.
    bend_radius : float, optional
        Radius of the arcs (default 1.5 link lengths: a link's chord must fit the channel's
        curvature); straight pieces between arcs are 1.2-2.2 link lengths (random).
    room : float, optional
        Width of each end room (default 1.2 chain lengths, at least 3).

    Returns
    -------
    Scenario

    Notes
    -----
    The channel is cut out of obstacles above and below it that touch the box edges.
    Certificate: follow-the-leader through the whole channel, tip first (a too sharp
    ``bend_radius`` for the gap raises :class:`GeneratorError`).  Fixed base (>= 3 links): the goal
    threads the last link into the channel.

    Examples
    --------
    >>> s = zigzag(4, links=2, bends=2)
    >>> s.name, len(s.obstacles), bool(s.start[0] < 3.0 < s.goal[0])
    ('zigzag_2r_s4', 2, True)
    """
    params, rng, robot, gap = _narrow_setup("zigzag", dict(locals()), "gap")
    width = robot.width
    if bends < 1 or not 0 < turn <= 90:
        raise GeneratorError("zigzag needs bends >= 1 and 0 < turn <= 90 degrees")
    r = robot.radius
    C = links * link_length
    R = 1.5 * link_length if bend_radius is None else float(bend_radius)
    room = max(3.0, 1.2 * C) if room is None else float(room)
    side = 1.0 if rng.random() < 0.5 else -1.0
    turns = [turn if k in (0, bends - 1) else 2 * turn for k in range(bends)] if bends > 1 else [turn]
    turns = [side * t * (1 if k % 2 == 0 else -1) for k, t in enumerate(turns)]
    straights = rng.uniform(1.2, 2.2, max(bends - 1, 0)) * link_length
    centre = _s_curve(np.zeros(2), turns, R, straights, lead=0.4)
    lo, hi = centre[:, 1].min(), centre[:, 1].max()
    margin = max(1.2, 0.4 * C)  # obstacle depth above and below the channel
    H = max(6.0, math.ceil(10 * (hi - lo + gap + 2 * margin)) / 10)
    W = math.ceil(10 * (2 * room + centre[-1, 0])) / 10
    bounds = (0.0, 0.0, W, H)
    y0 = float(_rnd(rng.uniform(margin + gap / 2, H - margin - gap / 2 - (hi - lo)) - lo))
    centre = _rnd(centre + np.array([room, y0]))
    # flat caps extended into both rooms, so the two obstacles end exactly at the room walls
    ext = np.vstack([centre[0] - [1.0, 0.0], centre[1:-1], centre[-1] + [1.0, 0.0]])
    channel = shapely.LineString(ext).buffer(gap / 2, cap_style="flat", join_style="mitre", mitre_limit=10.0)
    middle = shapely.box(room, 0.0, W - room, H)
    pieces = [p for p in shapely.get_parts(shapely.difference(middle, channel)) if p.area > 1e-9]
    obstacles = _polygon_pieces(sorted(pieces, key=lambda p: -p.centroid.y),
                                "the channel leaves an enclosed pocket; change turn or bends")
    draft = _draft("draft", bounds, obstacles, robot)
    world = World(draft)
    line = np.vstack([centre[0] - [C + r + 0.3, 0.0], centre[1:-1], centre[-1] + [C + r + 0.3, 0.0]])
    left = lambda P: np.all(P[..., 0] < room - r - 0.05, axis=-1)  # noqa: E731
    right = lambda P: np.all(P[..., 0] > W - room + r + 0.05, axis=-1)  # noqa: E731
    if base == "mobile":
        _slide(world, line, f"links of {link_length:g} cannot follow bends of radius {R:g} in a channel {gap:g} wide; "
               "raise bend_radius or gap")
        start, goal = _room_states(rng, world, [((0.0, 0.0, room, H), left), ((W - room, 0.0, W, H), right)])
    else:
        start, goal = _threaded_fixed(rng, world, centre[0], np.array([1.0, 0.0]), left, "into the channel")
    tags_ = ["zigzag", "narrow_passage"]
    desc = (f"{_chain_name(links)} arm, {base} base, through an S-shaped channel with {bends} bends of radius "
            f"{R:g}, {gap:g} wide ({gap / width:.2g} widths)")
    return _finish("zigzag", seed, params, bounds, obstacles, robot, start, goal, tags_, desc, name, tags)
