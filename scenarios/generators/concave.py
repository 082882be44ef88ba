"""Concave generators: a bug trap to escape, and a floor plan of rooms joined by doors.

Their obstacles are non-convex wall polygons (a C-shaped trap; L- and U-shaped room walls) built
with shapely and split into simple pieces (:func:`~scenarios.generators.common._polygon_pieces`).
They share the narrow generators' set-up and certificates (:mod:`scenarios.generators.common`).
"""

from __future__ import annotations

import numpy as np
import shapely

from ..model import Scenario
from ..world import World
from .common import (
    NARROW_MAX_WIDTHS,
    GeneratorError,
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


def _clearance(link_length: float, r: float) -> float:
    """Distance from a wall at which a chain following a polyline can turn a right angle: a link's
    chord cuts the corner by at most about a third of a link length."""
    return 0.5 * link_length + r + 0.25


def bugtrap(seed: int, links: int = 4, width: float | None = None, base: str = "mobile", *, link_length: float = 0.9,
            mouth: float | None = None, thickness: float = 0.3, name: str | None = None,
            tags: list[str] | None = None) -> Scenario:
    """The arm starts inside a C-shaped trap and must get out through its mouth and round the back.

    The trap is one non-convex polygon: a rectangular cavity of random proportions (long enough
    for the whole chain) walled ``thickness`` thick on all sides, with a mouth ``mouth`` wide
    (default 2.2 widths; narrow: ``width < mouth <= 2.5 width``) in the wall on the right.  Its
    convex hull, the outer rectangle, encloses the start.  The goal lies behind the trap, on the
    side away from the mouth, so moving straight towards it leads into the back wall.

    Mobile base: the start is the chain lying straight on a random slanted line in the cavity, and the
    certificate is the whole motion: follow-the-leader, tip first, out of the cavity, through the
    mouth, round the trap (above or below, at random) to the goal behind it, checked densely.
    Fixed base (>= 3 links): the base stands in the cavity and the goal threads the last link out
    through the mouth.

    Parameters
    ----------
    seed, links, width, base, link_length, name, tags
        The parameters every generator takes (:mod:`scenarios.generators`).
    mouth : float, optional
        Width of the trap's mouth (default 2.2 widths; narrow: ``width < mouth <= 2.5 width``).
    thickness : float
        Thickness of the trap's walls.

    Returns
    -------
    Scenario

    Examples
    --------
    >>> s = bugtrap(1, links=2)
    >>> s.name, s.tags, len(s.obstacles[0])
    ('bugtrap_2r_s1', ['bugtrap', 'narrow_passage', 'nonconvex'], 12)
    """
    params, rng, robot, mouth = _narrow_setup("bugtrap", dict(locals()), "mouth")
    width = robot.width
    if not thickness > 0:
        raise GeneratorError("thickness must be positive")
    r, L, t = robot.radius, float(link_length), float(thickness)
    C = links * L
    o = _clearance(L, r)  # route distance from the trap's outer walls
    exit_len = max(o, L + r + 0.3)  # straight out of the mouth before the route turns
    inner_w = C + 2 * r + 0.3 + 0.5 * L + rng.uniform(0.0, 0.5)
    inner_h = max(2 * (r + 0.2) + mouth, inner_w * rng.uniform(0.55, 0.9))
    X0, Y0 = 2 * o, 2 * o
    X1, Y1 = float(_rnd(X0 + inner_w + 2 * t)), float(_rnd(Y0 + inner_h + 2 * t))
    W, H = float(_rnd(X1 + exit_len + o)), float(_rnd(Y1 + 2 * o))
    ym = float(_rnd(rng.uniform(Y0 + t + r + 0.2 + mouth / 2, Y1 - t - r - 0.2 - mouth / 2)))
    lo, hi = ym - mouth / 2, ym + mouth / 2
    trap = np.array([[X1, hi], [X1, Y1], [X0, Y1], [X0, Y0], [X1, Y0], [X1, lo], [X1 - t, lo], [X1 - t, Y0 + t],
                     [X0 + t, Y0 + t], [X0 + t, Y1 - t], [X1 - t, Y1 - t], [X1 - t, hi]])
    bounds = (0.0, 0.0, W, H)
    world = World(_draft("draft", bounds, [trap], robot))
    cavity = shapely.box(X0 + t, Y0 + t, X1 - t, Y1 - t)
    inside = lambda P: shapely.contains_xy(cavity.buffer(-r - 0.02), P[..., 0], P[..., 1]).all(axis=-1)  # noqa: E731
    if base == "mobile":
        tail = np.array([X0 + t + r + 0.1, rng.uniform(Y0 + t + r + 0.15, Y1 - t - r - 0.15)])
        bend = np.array([X1 - t - 0.5 * L, ym])
        up = rng.random() < 0.5
        yr = Y1 + o if up else Y0 - o
        route = np.array([tail, bend, [X1 + exit_len, ym], [X1 + exit_len, yr], [X0 - o, yr], [X0 - o, ym]])
        states = _slide(world, _rnd(route), "the chain cannot slide out of the trap and round it; widen the mouth")
        start, goal = states[0], states[-1]
        if not inside(world.chain.keypoints(start)[None])[0]:
            raise GeneratorError("the start does not fit inside the trap")
    else:
        start, goal = _threaded_fixed(rng, world, np.array([X1 - t, ym]), np.array([1.0, 0.0]), inside,
                                      "out of the trap")
    hull = shapely.Polygon(trap).convex_hull
    if not shapely.contains_xy(hull, *world.chain.keypoints(_rnd(start)).T).all():
        raise GeneratorError("the trap's convex hull does not enclose the start")
    narrow = mouth <= NARROW_MAX_WIDTHS * width + 1e-12
    tags_ = ["bugtrap", "nonconvex", "narrow_passage" if narrow else "open"]
    what = "reaches out of" if base == "fixed" else "escapes"
    desc = (f"{_chain_name(links)} arm, {base} base, {what} a C-shaped trap through a mouth {mouth:g} wide "
            f"({mouth / width:.2g} widths)" + ("" if base == "fixed" else "; the goal is behind the trap"))
    return _finish("bugtrap", seed, params, bounds, [trap], robot, start, goal, tags_, desc, name, tags)


def rooms(seed: int, links: int = 4, width: float | None = None, base: str = "mobile", *, link_length: float = 0.9,
          gap: float | None = None, per_side: int = 3, thickness: float = 0.3, name: str | None = None,
          tags: list[str] | None = None) -> Scenario:
    """A floor plan: rooms along the bottom and the top of the box, a hall between them.

    Each side has ``per_side`` rooms (2-5) with a spacing between neighbours.  The end rooms sit in
    the box corners behind an L-shaped wall, the rooms between against the box edge behind a
    U-shaped wall; every wall polygon is separate.  A room's door, ``gap`` wide (default 2.2
    widths; narrow: ``width < gap <= 2.5 width``), is the opening between the end of one of its
    wall's arms and the box edge (which arm is random), so the L and U shapes stay whole.
    Room sizes, hall height and spacings are random.

    Mobile base: start and goal lie in two different random rooms.  Certificate: follow-the-leader,
    tip first, from the chain lying on the door line in the start room, through its door, up the
    spacing, along the hall, down to the goal room's door and into it, checked densely.  As for
    ``door``, the reconfiguration inside the two rooms (each longer than 1.3 chain lengths) is not
    certified.  Fixed base (>= 3 links): the base stands in one room and the goal threads the last
    link out through its door.

    Parameters
    ----------
    seed, links, width, base, link_length, name, tags
        The parameters every generator takes (:mod:`scenarios.generators`).
    gap : float, optional
        Width of every door (default 2.2 widths, at most 2.5).
    per_side : int
        Rooms along each of the bottom and the top, 2 to 5.
    thickness : float
        Thickness of the walls.

    Returns
    -------
    Scenario

    Examples
    --------
    >>> s = rooms(1, links=2, per_side=2)
    >>> s.name, s.tags, len(s.obstacles)
    ('rooms_2r_s1', ['narrow_passage', 'nonconvex', 'rooms'], 4)
    """
    params, rng, robot, gap = _narrow_setup("rooms", dict(locals()), "gap")
    width = robot.width
    if not (isinstance(per_side, (int, np.integer)) and 2 <= per_side <= 5):
        raise GeneratorError(f"per_side must be an integer from 2 to 5, got {per_side!r}")
    if not thickness > 0:
        raise GeneratorError("thickness must be positive")
    r, L, t = robot.radius, float(link_length), float(thickness)
    C = links * L
    o = _clearance(L, r)
    room_w = max(2.5, 1.3 * C, C + 2 * r + 0.6)
    walls: list[np.ndarray] = []
    doors = []  # per room: (interior box, door inner point, outward axis, spacing centre x, side)
    # x layout, shared by both sides: [room, arm, spacing, arm, room, arm, spacing, ...]
    widths = _rnd(room_w * rng.uniform(1.0, 1.25, per_side))
    spacings = _rnd(2 * o * rng.uniform(1.0, 1.4, per_side - 1))
    depth = {"bottom": float(_rnd(room_w * rng.uniform(0.8, 1.0))), "top": float(_rnd(room_w * rng.uniform(0.8, 1.0)))}
    hall = float(_rnd(max(2 * o, 0.5 * C) * rng.uniform(1.0, 1.3)))
    xs = []  # interior [x0, x1] of every room column
    x = 0.0
    for k in range(per_side):
        if k > 0:
            x += t  # the left arm of this room
        xs.append((x, x + widths[k]))
        x += widths[k]
        if k < per_side - 1:
            x += t + spacings[k]  # right arm, then the spacing
    W = float(_rnd(x))
    H = float(_rnd(depth["bottom"] + hall + depth["top"] + 2 * t))
    bounds = (0.0, 0.0, W, H)
    for side in ("bottom", "top"):
        d = depth[side]
        y_in0, y_in1 = (0.0, d) if side == "bottom" else (H - d, H)
        bar = (d, d + t) if side == "bottom" else (H - d - t, H - d)
        for k, (a, b) in enumerate(xs):
            arms = ([("left", a - t)] if k > 0 else []) + ([("right", b)] if k < per_side - 1 else [])
            door_arm = arms[int(rng.integers(len(arms)))][0]
            shape = shapely.box(a - t if k > 0 else 0.0, bar[0], b + t if k < per_side - 1 else W, bar[1])
            for which, ax in arms:
                short = which == door_arm  # this arm stops gap short of the box edge: the door
                if side == "bottom":
                    y0, y1 = (gap if short else 0.0), d + t
                else:
                    y0, y1 = H - d - t, (H - gap if short else H)
                shape = shape.union(shapely.box(ax, y0, ax + t, y1))
            walls += _polygon_pieces(shape, "the room wall encloses a pocket")
            y_door = gap / 2 if side == "bottom" else H - gap / 2
            inner = np.array([a if door_arm == "left" else b, y_door])
            axis = np.array([-1.0 if door_arm == "left" else 1.0, 0.0])
            spacing_x = inner[0] + axis[0] * (t + spacings[k - 1 if door_arm == "left" else k] / 2)
            doors.append((shapely.box(a, y_in0, b, y_in1), inner, axis, float(spacing_x), side))
    world = World(_draft("draft", bounds, walls, robot))
    y_hall = depth["bottom"] + t + hall / 2

    def room_filter(box: shapely.Polygon):
        shrunk = box.buffer(-r - 0.05)
        return lambda P: shapely.contains_xy(shrunk, P[..., 0], P[..., 1]).all(axis=-1)

    if base == "mobile":
        i, j = (int(v) for v in rng.choice(len(doors), 2, replace=False))
        (box_i, in_i, ax_i, sx_i, side_i), (box_j, in_j, ax_j, sx_j, side_j) = doors[i], doors[j]
        far = C + r + 0.3  # inside the room: the whole chain fits behind the door line
        route = [in_i - ax_i * far, in_i, [sx_i, in_i[1]]]
        if not (side_i == side_j and sx_i == sx_j):
            route += [[sx_i, y_hall], [sx_j, y_hall]]
        route += [[sx_j, in_j[1]], in_j, in_j - ax_j * far]
        route = _rnd(np.asarray(route, dtype=float))
        route = route[np.r_[True, np.any(np.diff(route, axis=0) != 0, axis=1)]]  # no zero-length pieces
        _slide(world, route, "the chain cannot pass from room to room along the doors and the hall")
        start, goal = _room_states(rng, world, [(box.bounds, room_filter(box)) for box in (box_i, box_j)])
    else:
        box, inner, axis, _, _ = doors[int(rng.integers(len(doors)))]
        start, goal = _threaded_fixed(rng, world, inner, axis, room_filter(box), "through a door")
    tags_ = ["rooms", "nonconvex", "narrow_passage"]
    task = "reaches through a door" if base == "fixed" else "moves to another room"
    desc = (f"{_chain_name(links)} arm, {base} base, {task} of a floor plan of {2 * per_side} rooms "
            f"(L- and U-shaped walls) joined by doors {gap:g} wide ({gap / width:.2g} widths) to a hall")
    return _finish("rooms", seed, params, bounds, walls, robot, start, goal, tags_, desc, name, tags)
