"""OMPL baselines: every planner solves the smoke scenarios through the judge; seeding; no-solution
timing; a loose motion checker is caught by the judge; the OMPL problem mirrors the scenario.

Planning runs happen in fresh processes (OMPL's RNG is process-global) through a tiny
``python -c`` driver: one run per process where seeding matters, all planners in one process for the
fast check that each solves a scenario.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import scenarios
from scenarios import validate_path

ROOT = Path(__file__).resolve().parents[1]
PLANNERS = ["prm", "prmstar", "rrt", "rrtconnect", "rrtstar", "bitstar", "informedrrtstar", "kpiece1", "fmt",
            "sorrtstar", "aorrtc", "bkpiece1", "lbkpiece1", "bfmt", "rrtconnect_shortcut"]


def smoke_paths() -> list[Path]:
    from scenarios.suites import suite_paths

    return list(suite_paths("smoke"))  # a missing suite raises ScenarioError: the test fails, it does not shrink


def run_plans(scenario_file: Path, runs: list[tuple[str, float, dict | None]], seed: int = 1) -> list[dict]:
    """Plan each ``(planner, budget, options)`` one after the other in one fresh process; the results
    as JSON (waypoints included)."""
    code = (
        "import json, sys, scenarios\n"
        "from baselines import ompl_planners as op\n"
        "sc = scenarios.load(sys.argv[1])\n"
        "for planner, budget, options in json.loads(sys.argv[3]):\n"
        "    r = getattr(op, 'plan_' + planner)(sc, budget, int(sys.argv[2]), **(options or {}))\n"
        "    print('RESULT' + json.dumps(r.to_json(), default=float))\n"
    )
    timeout = sum(budget for _, budget, _ in runs) * 3 + 60
    out = subprocess.run([sys.executable, "-c", code, str(scenario_file), str(seed), json.dumps(runs)],
                         capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    results = [json.loads(ln[len("RESULT"):]) for ln in out.stdout.splitlines() if ln.startswith("RESULT")]
    assert len(results) == len(runs)
    return results


def run_plan(scenario_file: Path, planner: str, budget: float, seed: int = 1, options: dict | None = None) -> dict:
    """Plan in a fresh process; returns the result as JSON (waypoints included)."""
    return run_plans(scenario_file, [(planner, budget, options)], seed)[0]


def write_scenario(tmp_path: Path, name: str, obstacles: list, start, goal, links=(0.8, 0.8), base="mobile") -> Path:
    data = {"format": "wsplan-scenario/1", "name": name, "bounds": [0, 0, 8, 5],
            "obstacles": [{"polygon": p} for p in obstacles],
            "robot": {"kind": "planar_chain", "links": list(links), "width": 0.2, "base": base,
                      "joint_limits": None, "self_collision": True},
            "start": {"base": start[:2], "angles": start[2:]}, "goal": {"base": goal[:2], "angles": goal[2:]}}
    scenarios.from_json(data)  # validates
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(data))
    return path


@pytest.fixture
def walled_off(tmp_path) -> Path:
    """The goal room is closed by a thin full-height wall: no solution exists."""
    return write_scenario(tmp_path, "walled_off", [[[3.95, 0], [4.05, 0], [4.05, 5], [3.95, 5]]],
                          [1.0, 2.5, 0.0, 0.0], [6.0, 2.5, 0.0, 0.0])


def _budget_and_options(planner: str, optimizing_budget: float) -> tuple[str, float, dict | None]:
    from baselines.ompl_planners import SPECS

    budget = optimizing_budget if SPECS[planner].optimizing else 5.0  # optimizing planners always use all of it
    return planner, budget, {"fmt_samples": 300} if planner in ("fmt", "bfmt") else None


def assert_solved_and_judged(path: Path, r: dict, budget: float) -> None:
    """A solved run: the judge accepts its path and its raw path; the stats say how it was found."""
    sc = scenarios.load(path)
    assert r["solved"] and r["status"] == "ok", (path.name, r["status"], r["reason"])
    W = np.asarray(r["waypoints"])
    assert np.array_equal(W[0], sc.start) and np.array_equal(W[-1], sc.goal)
    assert validate_path(sc, W).valid
    st = r["stats"]
    assert validate_path(sc, np.asarray(st["raw_path"])).valid  # judged by the benchmark, not inside the call
    assert st["graph_vertices"] >= 2 or st["ompl_planner"] == "aorrtc"  # AORRTC exports no planner data
    assert st["checker_errors"] == 0 and not st["approximate"]
    assert 0 < st["first_solution_time_s"] <= r["time_s"] + 1e-9
    assert r["collision_checks"] > 0 and st["simplify_time_s"] >= 0
    if st["optimizing"]:  # optimizing planners use the whole budget
        assert r["time_s"] >= budget * 0.95
    else:
        assert st["first_solution_time_s"] == pytest.approx(st["solve_time_s"], abs=0.01)


def test_every_planner_solves_the_smoke_door_in_one_process():
    """The fast form of the sweep below: all planners on one scenario, one process (one start-up)."""
    path = smoke_paths()[0]
    runs = [_budget_and_options(planner, 0.5) for planner in PLANNERS]
    for (planner, budget, _), r in zip(runs, run_plans(path, runs)):
        assert_solved_and_judged(path, r, budget)


@pytest.mark.slow
@pytest.mark.parametrize("planner", PLANNERS)
def test_every_planner_solves_every_smoke_scenario_in_fresh_processes(planner):
    for path in smoke_paths():
        _, budget, options = _budget_and_options(planner, 1.0)
        assert_solved_and_judged(path, run_plan(path, planner, budget, options=options), budget)


def test_same_seed_same_rrt_result_in_fresh_processes():
    path = smoke_paths()[0]
    a, b = (run_plan(path, "rrt", 5.0, seed=7, options={"simplify": False}) for _ in range(2))
    c = run_plan(path, "rrt", 5.0, seed=8, options={"simplify": False})
    assert a["solved"] and b["solved"]
    assert a["waypoints"] == b["waypoints"] and a["collision_checks"] == b["collision_checks"]
    assert a["stats"]["seed_applied"] and a["stats"]["ompl_seed"] == 8
    assert c["waypoints"] != a["waypoints"]


@pytest.mark.parametrize("planner", ["rrtconnect", pytest.param("prm", marks=pytest.mark.slow)])
def test_no_solution_returns_unsolved_within_budget(walled_off, planner):
    budget = 1.5
    t0 = time.perf_counter()
    r = run_plan(walled_off, planner, budget)
    assert not r["solved"] and r["status"] == "no_solution"
    # solve() itself keeps to the budget; setup and the judge come on top (more under load)
    assert budget * 0.95 <= r["stats"]["solve_time_s"] <= budget + 0.5
    assert time.perf_counter() - t0 < budget + 15  # process start-up included


def test_loose_resolution_is_caught_by_the_judge(walled_off):
    """Checking only the end states of each motion jumps the thin wall; the judge must say invalid_path."""
    r = run_plan(walled_off, "rrtconnect", 3.0, options={"test_coarse_steps": 1})
    assert r["status"] == "invalid_path" and not r["solved"]
    assert "collides" in r["reason"] or "obstacle" in r["reason"]


def test_prm_sample_budget_stops_at_max_samples(walled_off):
    r = run_plan(walled_off, "prm", 20.0, options={"max_samples": 120})
    st = r["stats"]
    assert not r["solved"] and st["stopped_by_max_samples"]
    # PRM grows in 20 ms slices, so it stops within one slice's growth past the limit
    assert 120 <= st["milestones"] <= 400 and r["time_s"] < 20.0


def test_unknown_option_is_rejected():
    from baselines.ompl_planners import OmplOptions

    with pytest.raises(TypeError, match="bogus"):
        OmplOptions.from_kwargs({"bogus": 1})


def test_problem_mirrors_the_scenario(tmp_path):
    """State conversion round-trips, validity and motion checks agree with the World, metric weights."""
    from baselines.ompl_problem import OmplProblem

    path = write_scenario(tmp_path, "fixed", [[[3, 3], [4, 3], [4, 4], [3, 4]]], [2.0, 2.0, 0.5, 3.0],
                          [2.0, 2.0, -2.5, 0.2], base="fixed")
    sc = scenarios.load(path)
    prob = OmplProblem(sc)
    assert prob.layout.to_q(prob.start) == pytest.approx(np.r_[sc.start[:3], scenarios.wrap_angle(3.0)])
    assert prob.si.isValid(prob.start) and prob.si.isValid(prob.goal)
    assert prob.si.checkMotion(prob.start, prob.goal) == prob.world.check_motion(sc.start, sc.goal)
    assert prob.angle_weights == pytest.approx(prob.chain.angle_weights)
    assert scenarios.PlanarChain(scenarios.Robot((1.0, 1.0), 0.2)).angle_weights == pytest.approx([(1 + 2) / 3, 1 / 3])
    assert prob.valid_segment_length <= sc.robot.delta
