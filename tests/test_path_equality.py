"""wsplan's and wsplan_paper's paths on a few development instances (generator seeds below 1000 of
bundled families) are the stored ones, to 1e-9: a refactoring that changes what the pipelines do
shows here first (the full check over about 200 instances: ``bench.experiments.path_equality``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from scenarios.family import build_instance, load_family
from scenarios.planning import get_planner
from scenarios.suites import family_paths

EXPECTED = Path(__file__).parent / "data" / "expected_paths.npz"
BUDGET_S, SEED = 5.0, 0  # as bench.experiments.path_equality plans them


def _instance(name: str):
    family_name, seed = name.rsplit("_", 1)
    path = next(p for p in family_paths("families") if p.name == f"{family_name}.family.json")
    return build_instance(load_family(path), int(seed)).scenario


with np.load(EXPECTED) as data:
    CASES = {key: data[key] for key in data.files}


@pytest.mark.parametrize("key", sorted(CASES))
def test_path_is_the_stored_one(key):
    planner, name = key.split("/")
    res = get_planner(planner)(_instance(name), BUDGET_S, SEED)
    assert res.solved, res.reason
    W, expected = np.asarray(res.waypoints, float), CASES[key]
    assert W.shape == expected.shape
    assert np.abs(W - expected).max() <= 1e-9
