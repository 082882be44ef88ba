"""The wsplan planner behind the shared interface; every path it reports as solved passes the judge."""

from pathlib import Path

import numpy as np
import pytest

import scenarios as sc
from scenarios.suites import suite_paths
from wsplan.pipelines.default import PlannerOptions, plan

DOOR = Path(__file__).with_name("door_4r.json")


def test_door_is_solved_and_judged():
    s = sc.load(DOOR)
    res = plan(s, 10.0, 0)
    assert res.solved and res.status == "ok", res.reason
    assert np.array_equal(res.waypoints[0], s.start) and np.array_equal(res.waypoints[-1], s.goal)
    assert sc.validate_path(s, res.waypoints).valid
    st = res.stats
    for key in ("stage_s", "intermediate_states", "optimizer_iterations", "subdivisions", "topological_paths_tried"):
        assert key in st
    assert set(st["stage_s"]) == {"decomposition", "topological_search", "intermediate_states", "coordination",
                                  "checking", "joint_search", "joint_shortcut"}
    cut = st["joint_shortcut"]
    assert 0 < cut["tries"] <= PlannerOptions().joint_shortcut.tries and cut["sweep_after"] <= cut["sweep_before"]
    assert cut["sweep_after"] == pytest.approx(sc.sweep_length(s, res.waypoints))
    assert res.collision_checks > 0
    assert sc.get_planner("wsplan") is plan


def test_deterministic_for_any_seed():
    s = sc.load(DOOR)
    a, b = plan(s, 10.0, 0), plan(s, 10.0, 5)
    assert np.array_equal(a.waypoints, b.waypoints)


def test_unknown_option_is_rejected():
    with pytest.raises(ValueError, match="unknown wsplan option"):
        PlannerOptions.from_kwargs(bogus=1)


def test_tiny_budget_is_not_solved_silently():
    s = sc.load(DOOR)
    res = plan(s, 0.0, 0)
    assert not res.solved and res.status == "no_solution" and "time budget" in res.reason


def _suite(name):
    return suite_paths(name)  # a missing bundled suite is an error, not an empty test


@pytest.mark.parametrize("path", _suite("smoke") + _suite("quick"), ids=lambda p: p.stem)
def test_every_solved_path_on_smoke_and_quick_passes_the_judge(path):
    s = sc.load(path)
    res = plan(s, 10.0, 0)
    assert res.solved, res.reason  # every bundled smoke and quick scenario is solved ...
    assert sc.validate_path(s, res.waypoints).valid  # ... and the judge agrees


def _narrow(name):
    return [p for p in _suite(name) if "narrow_passage" in sc.load(p).tags]


@pytest.mark.parametrize("path", _narrow("quick"), ids=lambda p: p.stem)
def test_narrow_passages_of_quick_are_solved(path):
    s = sc.load(path)
    res = plan(s, 10.0, 0)
    assert res.solved and res.status == "ok", res.reason
    assert np.array_equal(res.waypoints[0], s.start) and np.array_equal(res.waypoints[-1], s.goal)
    assert sc.validate_path(s, res.waypoints).valid


_NO_COMPILE_SCRIPT = """
import sys
from numba.core.registry import CPUDispatcher
import scenarios
from scenarios.suites import suite_paths

def overloads():
    return {f"{name}.{attr}": len(obj.overloads) for name, mod in list(sys.modules.items())
            if name.split(".")[0] in ("wsplan", "scenarios") for attr, obj in vars(mod).items()
            if isinstance(obj, CPUDispatcher)}

planners = [scenarios.get_planner(n) for n in ("wsplan", "wsplan_paper")]  # imports: the warm-ups run
before = overloads()
for path in suite_paths("quick"):
    s = scenarios.load(path)
    for p in planners:
        p(s, 2.0, 1)
after = overloads()
print({k: n - before.get(k, 0) for k, n in after.items() if n != before.get(k, 0)})
"""


def test_nothing_compiles_inside_plan():
    # every compiled function wsplan calls from Python is compiled (or loaded from numba's cache)
    # when its module is imported, so no timed plan() pays for it; a fresh process, as a
    # benchmark worker is
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _NO_COMPILE_SCRIPT], capture_output=True, text=True, timeout=600,
                         cwd=Path(__file__).parents[1])
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "{}", f"compiled inside plan(): {out.stdout.strip()}"
