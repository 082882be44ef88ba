"""wsplan's anytime record (``PlanResult.progress``): its first certified path, each shortening that
improves it, and the returned path last; judged after the run by ``bench.progress``."""

from __future__ import annotations

import numpy as np
import pytest

import scenarios as sc
from bench.metrics import judged_progress
from scenarios import World, lower_bound, sweep_length
from scenarios.planning import get_planner
from wsplan.pipelines.run import PathProgress
from wsplan.realize.subdivision import Realized

QUICK = sorted(sc.suite_paths("quick"))
BUDGET_S = 5.0


@pytest.fixture(scope="module", params=["wsplan", "wsplan_paper"])
def runs(request):
    """(planner, scenario, result) of one plan of every bundled quick scene."""
    planner = get_planner(request.param)
    return request.param, [(s, planner(s, BUDGET_S, 0)) for s in map(sc.load, QUICK)]


def test_progress_is_in_time_within_the_call_and_ends_with_the_returned_path(runs):
    name, results = runs
    for s, res in results:
        if not res.solved:
            assert name == "wsplan_paper", (s.name, res.reason)  # the default pipeline solves every quick scene
            continue
        assert len(res.progress) >= 2, s.name  # the first certified path, then the returned one
        t = np.array([t_s for t_s, _ in res.progress])
        assert np.all(np.diff(t) >= 0) and t[0] >= 0 and t[-1] <= res.time_s, (s.name, t, res.time_s)
        assert np.array_equal(res.progress[-1][1], res.waypoints), s.name
        assert all(W is not res.waypoints for _, W in res.progress)  # copies, never the path itself


def test_judged_progress_only_improves_and_ends_at_the_returned_paths_quality(runs):
    name, results = runs
    for s, res in results:
        if not res.solved:
            continue
        world, lb = World(s), lower_bound(s)
        quality = sweep_length(s, res.waypoints, world) / lb
        points, info = judged_progress(s, res.progress, res.time_s, quality, lb, world)
        q = np.array([p[1] for p in points])
        assert info["progress_rejected"] == 0, s.name  # every snapshot is a path the judge accepts
        assert np.all(np.diff(q) <= 0) and q[-1] == pytest.approx(quality, rel=1e-12), (s.name, points)
        first = sweep_length(s, res.progress[0][1], world) / lb
        assert first >= quality - 1e-9  # the first certified path is never better than the returned one


def test_the_default_pipeline_records_its_shortenings():
    s = sc.load(next(p for p in QUICK if p.stem == "quick_door_4r"))
    res = get_planner("wsplan")(s, BUDGET_S, 0)
    world = World(s)
    sweeps = [sweep_length(s, W, world) for _, W in res.progress[:-1]]
    assert len(sweeps) >= 2 and np.all(np.diff(sweeps) < 0)  # realized, then shorter after a shortening


def _realized(W, ok=True):
    W = np.asarray(W, dtype=float)
    return Realized(ok, W, np.zeros((len(W), 1, 2)), np.zeros((0, 1, 2)))


def test_path_progress_keeps_only_certified_paths_shorter_than_every_one_before():
    s = sc.load(next(p for p in QUICK if p.stem == "quick_door_4r"))
    world = World(s)
    aside = np.zeros(s.robot.dof)
    aside[1] = 0.5  # the base half a unit to the side
    detour = np.array([s.start, s.start + aside, s.goal])
    straight = np.array([s.start, s.goal])
    progress = PathProgress(t_start=0.0)
    progress.offer(world, _realized(straight, ok=False))  # not certified: not recorded
    progress.offer(world, _realized(detour))
    progress.offer(world, _realized(detour * 1.0))  # no shorter: not recorded
    progress.offer(world, _realized(straight[::-1]), reverse=True)  # planned backwards: recorded start to goal
    assert len(progress.snapshots) == 2
    assert np.array_equal(progress.snapshots[0][1], detour) and np.array_equal(progress.snapshots[1][1], straight)
    closed = progress.closed(straight, 9.0)
    assert len(closed) == 3 and closed[-1][0] == 9.0 and progress.closed(None, 9.0) == progress.snapshots
    assert closed[-1][1] is not straight
