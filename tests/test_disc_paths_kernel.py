"""The compiled corridor search of wsplan.workspace.disc_paths (wsplan.workspace.disc_kernel) against the shapely
reference (``DiscPathOptions(kernel=False)``): the segment test against ``shapely.covers`` and
the path lengths against the reference search."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from scenarios.generators import generate
from tests.test_decomposition import C_WALL, door_world, world
from tests.test_decomposition import random_convex_world as convex_world
from wsplan.workspace import disc_kernel as dk
from wsplan.workspace.disc_paths import DiscPathFinder, DiscPathOptions
from wsplan.workspace.topology import topological_paths

WORLDS = {
    "convex": lambda: convex_world(3),
    "door": lambda: door_world(0.44),  # a narrow door: the disc passes it with 0.01 to spare
    "c_wall": lambda: world([C_WALL, [(4, 4), (5, 4), (5, 5), (4, 5)]]),
    "bugtrap": lambda: generate("bugtrap", 1000, links=4, width=0.2, link_length=0.9),
    "zigzag": lambda: generate("zigzag", 1001, links=4, width=0.2, link_length=0.9),
}


@pytest.fixture(scope="module", params=sorted(WORLDS))
def finders(request):
    s = WORLDS[request.param]()
    options = DiscPathOptions(global_search="lazy")  # corridor=None also runs the corridor search
    new = DiscPathFinder(s, options=options)
    ref = DiscPathFinder(s, graph=new.graph, options=DiscPathOptions(global_search="lazy", kernel=False))
    return request.param, new, ref


def segments(cor, rng, k):
    """Segments between reflex vertices, between ring vertices, along edges, through vertices
    (``v +- d`` with d dyadic, kept where that is exact), from reflex vertices out, and random."""
    E = cor.packed.edges
    V, N = E[:, :2], cor.nodes
    i, j = rng.integers(0, len(N), (2, k))
    out = [np.c_[N[i], N[j]]]
    i, j = rng.integers(0, len(V), (2, k))
    out.append(np.c_[V[i], V[j]])
    out.append(E[rng.integers(0, len(E), k)])
    v = V[rng.integers(0, len(V), k)]
    d = np.round(rng.normal(0, 1, (k, 2)) * 64) / 64
    exact = np.all((v + d - v == d) & (v - (v - d) == d), axis=1)
    out.append(np.c_[v + d, v - d][exact])
    x0, y0, x1, y1 = shapely.bounds(cor.space)
    lo, hi = [x0 - 0.5, y0 - 0.5], [x1 + 0.5, y1 + 0.5]
    out.append(np.c_[N[rng.integers(0, len(N), k)], rng.uniform(lo, hi, (k, 2))])
    out.append(rng.uniform(lo * 2, hi * 2, (k, 4)))
    return np.vstack(out)


def excursion(space, line) -> float:
    """How far the segment leaves ``space`` (sampled along the pieces outside it)."""
    outside = shapely.get_parts(shapely.difference(line, space))
    if not len(outside):
        return 0.0
    pts = np.concatenate([shapely.line_interpolate_point(p, np.linspace(0, 1, 11), normalized=True) for p in outside])
    return float(shapely.distance(space, pts).max())


def test_covers_agrees_with_shapely(finders):
    name, new, _ = finders
    rng = np.random.default_rng(1)
    g = new.graph
    corridors = [range(len(g.regions)), sorted({0, *g.neighbors(0)})]
    total = 0
    for corridor in corridors:
        cor = new.corridor_space(corridor)
        if cor.space.is_empty or len(cor.nodes) == 0:
            continue
        S = segments(cor, rng, 400)
        want = shapely.covers(cor.space, shapely.linestrings(S.reshape(-1, 2, 2)))
        got = dk.covers_batch(np.ascontiguousarray(S[:, :2]), np.ascontiguousarray(S[:, 2:]), *cor.packed.args())
        total += len(S)
        # GEOS decides exactly; the kernel counts contacts within tol (1e-9 of the world's size) as
        # touching, so a segment may differ only by grazing the boundary from outside within tol
        tol = cor.packed.grid[6]
        for i in np.flatnonzero(want != got):
            assert got[i] and not want[i], (name, S[i].tolist())
            assert excursion(cor.space, shapely.LineString(S[i].reshape(2, 2))) <= 2 * tol, (name, S[i].tolist())
        assert (want != got).sum() <= 1e-3 * len(S)
    assert total >= 2000


def margin_points(finder, rng, k):
    """Free points inside the conservative grown obstacles (clearance in [r, R)): loose end points."""
    ring = shapely.boundary(shapely.buffer(finder._obstacles, finder.r * 1.02))
    P = np.asarray([ring.interpolate(t, normalized=True).coords[0] for t in rng.uniform(0, 1, 4 * k)])
    return P[finder.is_free_batch(P)][:k]


def test_paths_agree_with_the_reference(finders):
    name, new, ref = finders
    rng = np.random.default_rng(2)
    g = new.graph
    x0, y0, x1, y1 = new.box_r
    P = rng.uniform([x0, y0], [x1, y1], (400, 2))
    P = P[new.is_free_batch(P)][:40]
    L = margin_points(new, rng, 8)
    pairs = [(P[i], P[i + 1]) for i in range(0, len(P) - 1, 2)] + [(L[i], P[i]) for i in range(len(L))]
    pairs += [(P[i], L[i]) for i in range(0, len(L), 2)]
    checked = 0
    for a, b in pairs:
        corridors = [None]
        for c in topological_paths(g, a, b, new.scenario.robot.width):
            corridors.append(c)
            if len(corridors) == 3:
                break
        ra = g.locate_nearest(a)
        corridors.append(sorted({ra, *g.neighbors(ra)}))
        for c in corridors:
            L0, P0 = ref.path(a, b, c)
            L1, P1 = new.path(a, b, c)
            checked += 1
            if math.isinf(L0):
                assert math.isinf(L1) and P1.shape == (0, 2)
                continue
            assert L1 == pytest.approx(L0, rel=1e-7), (name, a.tolist(), b.tolist(), c)
            assert np.array_equal(P1[0], a) and np.array_equal(P1[-1], b)
            assert np.sum(np.linalg.norm(np.diff(P1, axis=0), axis=1)) == pytest.approx(L1, rel=1e-12)
    assert checked >= 40
    assert new.segment_tests == ref.segment_tests  # the same edges tested: the same search


def test_no_path_through_a_door_narrower_than_the_disc():
    s = door_world(0.19)
    for kernel in (True, False):
        finder = DiscPathFinder(s, options=DiscPathOptions(global_search="lazy", kernel=kernel))
        length, P = finder.path([1, 4], [11, 4])
        assert length == math.inf and P.shape == (0, 2)


def test_compiled_at_import():
    for fn in (dk.covers_segment, dk.astar_run, dk.covers_batch):
        assert fn.signatures  # warmed by disc_kernel._compile() at import, not by the first query


def test_resumed_search_is_the_same(monkeypatch):
    """A search paused after every pop (deadline checks) in a pool that must grow gives the same paths."""
    from wsplan.workspace import disc_paths

    class Tiny(dk.AStarState):
        def __init__(self, pts, goal, batch):
            super().__init__(pts, goal, batch, capacity=3)

    s = WORLDS["c_wall"]()
    ref = DiscPathFinder(s, options=DiscPathOptions(global_search="lazy", kernel=False))
    new = DiscPathFinder(s, graph=ref.graph, options=DiscPathOptions(global_search="lazy"))
    monkeypatch.setattr(dk, "AStarState", Tiny)
    monkeypatch.setattr(disc_paths, "KERNEL_POPS", 1)
    rng = np.random.default_rng(5)
    P = rng.uniform(0.2, 9.8, (200, 2))
    P = P[new.is_free_batch(P)][:20]
    for a, b in zip(P[::2], P[1::2]):
        assert new.path(a, b)[0] == pytest.approx(ref.path(a, b)[0], rel=1e-7)
    assert new.segment_tests == ref.segment_tests
