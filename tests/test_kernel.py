"""The compiled kernel's motion check, its counting, its OMPL callbacks and its cache.

Its state predicate is held to the exact reference and to the other backends in
tests/test_world.py; here: the motion check visits exactly the judge's states (so it never
skips more than δ), the OMPL callbacks that go straight to the kernel agree with the world, and
a corrupt JIT cache recompiles.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from reference_geometry import random_polygons, robot_json, scenario_json, star_polygons

from scenarios import World, from_json, kernel
from scenarios.kernel import layout

ROOT = Path(__file__).resolve().parents[1]


def _worlds():
    fixed = from_json(scenario_json(star_polygons(8, 7, rmin=0.3, rmax=0.8), robot_json([0.8] * 5, base="fixed"),
                                    [6.0, 4.0, 0, 0, 0, 0, 0], [6.0, 4.0, 0, 0, 0, 0, 0]), check_states=False)
    limits = random_polygons(4, 6, seed=2, joint_limits=[[-1.0, 1.5], [-0.5, 0.5], [-2.0, 0.3]])
    return {"random_6r": random_polygons(6, 10, seed=1), "fixed_5r": fixed, "limits_4r": limits}


WORLDS = _worlds()


def _motions(sc, count, rng, scale=0.6):
    """``count`` motions, half of them from valid states (a random state is mostly invalid)."""
    n = sc.robot.n_links
    xmin, ymin, xmax, ymax = sc.bounds
    N = 20 * count
    qa = np.c_[rng.uniform(xmin, xmax, N), rng.uniform(ymin, ymax, N), rng.uniform(-3.2, 3.2, (N, n))]
    if sc.robot.base == "fixed":
        qa[:, :2] = sc.start[:2]
    ok = World(sc, backend="shapely").is_valid_batch(qa)
    qa = np.vstack([qa[ok][: count // 2], qa[~ok][: count - min(ok.sum(), count // 2)]])
    qb = qa + rng.normal(0, scale, qa.shape)
    qb[:, 2] += rng.choice([0.0, 6.0], count)  # some heading steps that wrap the long way numerically
    if sc.robot.base == "fixed":
        qa[:, :2] = qb[:, :2] = sc.start[:2]
    if sc.robot.joint_limits is not None:  # mostly inside the limits, as a planner's states are
        lo, hi = np.asarray(sc.robot.joint_limits).T
        qb[: count // 2, 3:] = np.clip(qb[: count // 2, 3:], lo, hi)
    return qa, qb


@pytest.mark.parametrize("name", list(WORLDS))
def test_step_toward_moves_at_most_its_sweep_along_the_judges_motion(name):
    sc = WORLDS[name]
    world = World(sc)
    F, I = world.kernel_arrays()
    chain = world.chain
    qa, qb = _motions(sc, 200, np.random.default_rng(3), scale=1.0)
    q, pts = np.empty(sc.robot.dof), np.empty(2 * (chain.n + 1))
    for a, b in zip(qa, qb):
        sweep = float(chain.sweep_bound(a, b))
        for cap in (0.5 * sweep, 2.0 * sweep):
            reached = kernel.step_toward(a, b, cap, F, I, q, pts)
            assert reached == (sweep <= cap)
            if reached:
                assert np.array_equal(q, b)
            else:  # on the judge's interpolation a -> b, the bound of its own travel at most cap
                assert np.allclose(q, a + 0.5 * chain.motion_delta(a, b), atol=1e-9)
                assert float(chain.sweep_bound(a, q)) <= cap * (1 + 1e-9)
            P = chain.keypoints(q)[0]
            assert np.allclose(pts, np.r_[P[:, 0], P[:, 1]], atol=1e-9)


@pytest.mark.parametrize("name", list(WORLDS))
def test_motion_check_visits_exactly_the_judges_states(name):
    """Steps equal PlanarChain.steps_for, no key point moves more than δ between two consecutive
    states, and a valid motion counts each of its m + 1 states once."""
    sc = WORLDS[name]
    world = World(sc, motions="sampled")
    F, I = world.kernel_arrays()
    chain = world.chain
    rng = np.random.default_rng(7)
    qa, qb = _motions(sc, 300, rng, scale=0.25)
    d = np.empty(sc.robot.dof)
    valid_motions = 0
    for a, b in zip(qa, qb):
        m = kernel.motion_steps(a, b, F, I, d)
        assert m == int(chain.steps_for(a, b))
        assert np.allclose(d, chain.motion_delta(a, b), atol=1e-12)
        states = a + (np.arange(m + 1) / m)[:, None] * d
        assert np.allclose(states, chain.interpolate(a, b), atol=1e-12)
        P = chain.keypoints(states)
        assert np.max(np.linalg.norm(np.diff(P, axis=0), axis=-1)) <= world.delta * (1 + 1e-9)
        before = world.checks
        ok = world.check_motion(a, b)
        assert ok == bool(np.all(World(sc, backend="shapely").is_valid_batch(chain.interpolate(a, b))))
        if ok:
            valid_motions += 1
            assert world.checks - before == m + 1
        else:
            assert 1 <= world.checks - before <= m + 1
    assert valid_motions >= 20


@pytest.mark.parametrize("motions", ["certified", "sampled"])
@pytest.mark.parametrize("name", list(WORLDS))
def test_ompl_callbacks_go_to_the_kernel_and_agree_with_the_world(name, motions):
    """OMPL's callbacks (state serialized into a buffer, kernel called directly) give what the
    world gives: the shapely backend for states and sampled motions, the certificate for
    certified motions."""
    from baselines.ompl_problem import OmplProblem

    sc = WORLDS[name]
    problem = OmplProblem(sc, World(sc, motions=motions))
    world = problem.world
    assert world.backend == "kernel" and problem.motion_validator._kernel is not None
    reference = World(sc, backend="shapely")
    certifier = World(sc)
    checker = problem.si.getStateValidityChecker()
    rng = np.random.default_rng(3)
    qa, qb = _motions(sc, 200, rng, scale=0.3)
    if sc.robot.joint_limits is not None:  # OMPL's bounded joints stay inside their bounds
        lo, hi = np.asarray(sc.robot.joint_limits).T
        qa[:, 3:], qb[:, 3:] = np.clip(qa[:, 3:], lo, hi), np.clip(qb[:, 3:], lo, hi)
    for a, b in zip(qa, qb):
        sa, sb = problem.state(a), problem.state(b)
        a_ompl, b_ompl = problem.layout.to_q(sa), problem.layout.to_q(sb)  # SO2 wrapped to [-pi, pi)
        before = world.checks
        assert checker.isValid(sa) == reference.is_valid(a_ompl)
        assert world.checks == before + 1
        expected = reference.check_motion(a_ompl, b_ompl)
        if motions == "certified":
            expected = expected and certifier.certify_motion(a_ompl, b_ompl).certified
        assert problem.si.checkMotion(sa, sb) == expected
    assert problem.counters.errors == 0 and problem.counters.motions == len(qa)


def test_non_finite_and_wrong_length_inputs():
    world = World(WORLDS["random_6r"])
    q = world.scenario.start.copy()
    with pytest.raises(ValueError):
        world.is_valid(q[:-1])
    with pytest.raises(ValueError):
        world.check_motion(q, q[:-1])
    q[3] = np.nan
    F, I = world.kernel_arrays()
    assert not kernel.valid_one(q, F, I) and not kernel.check_motion(world.scenario.start, q, F, I)


@pytest.mark.slow
@pytest.mark.parametrize("spare", ["", "valid_one"])
def test_a_corrupt_jit_cache_recompiles(tmp_path, spare):
    """Every cache file overwritten with garbage (or every one but valid_one's, so that the first
    warm-up fails after valid_one is compiled): the next import recompiles and works."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path), "PYTHONPATH": str(ROOT)}
    code = ("from scenarios import kernel, World, load;"
            "w = World(load('scenarios/suites/smoke/smoke_door_4r.json'));"
            "print(w.is_valid(w.scenario.start))")
    first = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True)
    assert first.returncode == 0 and first.stdout.strip() == "True", first.stderr
    files = [p for p in tmp_path.rglob("*") if p.suffix in (".nbi", ".nbc")
             and not (spare and p.name.startswith(f"kernel.{spare}-"))]
    assert files
    for p in files:
        p.write_bytes(b"garbage")
    again = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True)
    assert again.returncode == 0 and again.stdout.strip() == "True", again.stderr


def test_pack_takes_each_ring_as_its_edges_whatever_the_vertex_repeats():
    # a ring given closed (last vertex = first) or with a repeated vertex has the same edges as the
    # plain ring: zero-length edges carry no geometry; a ring with no vertices is an error
    square = np.array([[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]])
    tri = np.array([[3.0, 3.0], [4.0, 3.0], [3.5, 4.0]])
    args = (np.array([1.0]), 0.1, 0.05, np.array([0.0, 0.0, 5.0, 5.0]))
    rest = (np.zeros((0, 2), dtype=np.int64), np.ones(1, dtype=np.int64), None)

    def edges(rings):
        F, I = kernel.pack(*args, rings, *rest)
        o, n = int(F[layout.O_EDGES]), int(I[layout.N_EDGES])
        starts = I[I[layout.O_POLY_EDGE_START] : I[layout.O_POLY_EDGE_START] + len(rings) + 1]
        return F[o : o + 4 * n].reshape(-1, 4), starts

    E, starts = edges([square, tri])
    assert len(E) == 7 and starts.tolist() == [0, 4, 7]
    assert np.array_equal(E[:4, 2:], np.roll(square, -1, axis=0)) and np.array_equal(E[4:, :2], tri)
    for variant in ([np.vstack([square, square[:1]]), tri], [np.insert(square, 2, square[2], axis=0), tri]):
        E2, starts2 = edges(variant)
        assert np.array_equal(E2, E) and starts2.tolist() == [0, 4, 7]
    with pytest.raises(ValueError, match="no vertices"):
        edges([square, np.zeros((0, 2))])
