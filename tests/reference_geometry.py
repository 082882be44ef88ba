"""An independent, slow, obviously-correct geometric reference for the collision world.

Nothing here uses ``scenarios.robot`` or ``scenarios.world``: forward kinematics is written with
complex numbers, obstacle distances are plain ``shapely.distance`` between one link axis and one
polygon (no tree, no union, no ``dwithin``), walls and self-collision likewise.  The reference
returns a signed *margin*: positive means valid, and its magnitude says how far the state is from
the validity boundary, so that tests can tolerate disagreements only right at contact.

Also here: small scenario builders for tests (the suites/generators are another module's job).
"""

from __future__ import annotations

import cmath
import math

import numpy as np
import shapely

from scenarios import from_json


def ref_keypoints(links, q) -> list[complex]:
    """Key points as complex numbers: p0 = x + iy, p_{k+1} = p_k + l_k exp(i * sum_{j<=k} a_j)."""
    p = complex(q[0], q[1])
    heading = 0.0
    out = [p]
    for k, length in enumerate(links):
        heading += q[2 + k]
        p = p + length * cmath.exp(1j * heading)
        out.append(p)
    return out


def _xy(p: complex) -> tuple[float, float]:
    return (p.real, p.imag)


def ref_margin(scenario, q) -> float:
    """Signed validity margin of state q: > 0 valid, <= 0 invalid (DESIGN.md's rule).

    The minimum of: key point distance to each wall minus r (a capsule is inside a convex box iff
    both end discs are), each link axis' distance to each obstacle polygon minus r (0 inside),
    each non-adjacent link pair's axis distance minus 2r, and each joint's distance inside its
    limits.
    """
    robot = scenario.robot
    r = robot.width / 2
    pts = ref_keypoints(robot.links, q)
    xmin, ymin, xmax, ymax = scenario.bounds
    m = math.inf
    for p in pts:
        m = min(m, p.real - xmin - r, xmax - p.real - r, p.imag - ymin - r, ymax - p.imag - r)
    lines = [shapely.LineString([_xy(pts[k]), _xy(pts[k + 1])]) for k in range(len(robot.links))]
    for poly in (shapely.Polygon(o) for o in scenario.obstacles):
        for line in lines:
            m = min(m, line.distance(poly) - r)
    if robot.self_collision:
        for i in range(len(lines)):
            for j in range(i + 2, len(lines)):
                m = min(m, lines[i].distance(lines[j]) - 2 * r)
    if robot.joint_limits is not None:
        for (lo, hi), a in zip(robot.joint_limits, q[3:]):
            m = min(m, a - lo, hi - a)
    return m


def ref_disc_penetration(polygon, p, r) -> tuple[float, np.ndarray]:
    """Exact depth and push-out direction of a disc (centre p, radius r) against one polygon.

    Outside: depth r - dist, direction from the nearest polygon point to p.  Inside: depth
    r + dist to the boundary, direction from p to the nearest boundary point.
    """
    poly = shapely.Polygon(polygon)
    pt = shapely.Point(p)
    inside = poly.contains(pt)
    target = poly.exterior if inside else poly
    a, b = np.asarray(shapely.shortest_line(target, pt).coords)  # a on the polygon, b = p
    d = float(np.linalg.norm(b - a))
    direction = (a - b) / d if inside else (b - a) / d
    return (r + d if inside else r - d), direction


# ----------------------------------------------------------------------------- scenario builders


def robot_json(links, width=0.2, base="mobile", joint_limits=None, self_collision=True) -> dict:
    return {"kind": "planar_chain", "links": list(links), "width": width, "base": base,
            "joint_limits": joint_limits, "self_collision": self_collision}


def scenario_json(obstacles, robot, start, goal, bounds=(0, 0, 12, 8), name="test") -> dict:
    n = len(robot["links"])
    return {"format": "wsplan-scenario/1", "name": name, "bounds": list(bounds),
            "obstacles": [{"polygon": [list(map(float, v)) for v in p]} for p in obstacles], "robot": robot,
            "start": {"base": list(start[:2]), "angles": list(start[2 : 2 + n])},
            "goal": {"base": list(goal[:2]), "angles": list(goal[2 : 2 + n])}}


DOOR_WALL = [[[5.8, 0], [6.2, 0], [6.2, 3.78], [5.8, 3.78]], [[5.8, 4.22], [6.2, 4.22], [6.2, 8], [5.8, 8]]]


def door(n=4, link=0.9, width=0.2, **robot_kw):
    zero = [0.0] * n
    return from_json(scenario_json(DOOR_WALL, robot_json([link] * n, width, **robot_kw),
                                   [1.0, 4.0, *zero], [7.0, 4.0, *zero], name=f"door_{n}r"))


def star_polygons(count, seed, box=(0.5, 0.5, 11.5, 7.5), rmin=0.3, rmax=1.0, min_sep=0.0):
    """Random star-shaped (mostly non-convex) simple polygons; they may overlap unless min_sep."""
    rng = np.random.default_rng(seed)
    out, centres = [], []
    while len(out) < count:
        c = rng.uniform(box[:2], box[2:])
        if min_sep and any(np.linalg.norm(c - o) < min_sep for o in centres):
            continue
        k = int(rng.integers(4, 10))
        ang = (np.arange(k) + rng.uniform(-0.35, 0.35, k)) * (2 * math.pi / k)
        rad = rng.uniform(rmin, rmax, k)
        centres.append(c)
        out.append((c + np.c_[rad * np.cos(ang), rad * np.sin(ang)]).tolist())
    return out


def random_polygons(n=6, count=12, seed=0, **robot_kw):
    """A random non-convex world (with overlapping obstacles); start/goal are not validated."""
    zero = [0.0] * n
    return from_json(scenario_json(star_polygons(count, seed), robot_json([3.0 / n] * n, **robot_kw),
                                   [0.3, 0.3, *zero], [0.3, 0.3, *zero], name=f"random_{n}r"), check_states=False)
