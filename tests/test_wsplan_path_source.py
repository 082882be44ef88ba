"""Where the region graph's corridors hold no disc path, the planner still gets one; attempts
that fail forwards are tried planned backwards.  Instances are tuning seeds (< 1000)."""

from __future__ import annotations

import math

import pytest

from scenarios import World, validate_path
from scenarios.family import build_instance, load_family
from scenarios.suites import family_paths
from wsplan.core.keypoints import KeypointTree
from wsplan.pipelines.attempts import attempt_order
from wsplan.pipelines.default import PlannerOptions, plan
from wsplan.workspace.path_source import PathSource


def _instance(family: str, seed: int):
    path = next(p for p in family_paths("families") if p.name == f"{family}.family.json")
    return build_instance(load_family(path), seed).scenario


def test_a_corridor_cut_at_a_corner_of_a_third_region_still_yields_its_disc_path():
    # rooms_4r seed 11: the one region sequence between the ends of key point 2 holds no disc
    # path by itself (its disc space falls apart in two), which ended the plan with "no disc path"
    sc = _instance("rooms_4r", 11)
    world = World(sc)
    a, b = world.chain.keypoints(sc.start)[0][2], world.chain.keypoints(sc.goal)[0][2]
    source = PathSource(sc)
    corridors = list(source.corridors(a, b))
    assert corridors and None not in corridors
    free, _ = source.path(a, b)
    for corridor in corridors:
        length, path = source.path(a, b, corridor)
        assert math.isfinite(length) and length >= free - 1e-9 and len(path) >= 2


def test_every_attempt_is_also_tried_backwards_after_the_forward_ones():
    sc = _instance("chain16_fixed", 20)
    world = World(sc)
    Ps, Pg = world.chain.keypoints(sc.start)[0], world.chain.keypoints(sc.goal)[0]
    order = attempt_order(KeypointTree.chain(sc.robot), Ps, Pg, PlannerOptions(), {}, True)
    half = len(order) // 2
    assert len(order) == 2 * half and [rev for _, _, rev in order] == [False] * half + [True] * half
    assert [(k, e) for k, e, _ in order[:half]] == [(k, e) for k, e, _ in order[half:]]


@pytest.mark.slow
def test_a_fixed_base_chain_whose_subdivision_fails_forwards_is_solved_backwards():
    # chain16_fixed seed 20: both forward leads end with "no collision-free intermediate state (self)"
    sc = _instance("chain16_fixed", 20)
    res = plan(sc, 30.0, 1)
    assert res.status == "ok", res.reason
    assert validate_path(sc, res.waypoints).valid
