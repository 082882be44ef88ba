"""Anytime progress: real OMPL runs record it, the judge turns it into non-increasing quality points,
time to quality and its order-statistic interval, the OMPL log / Planner Arena progress table,
and the command line's bad input."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bench.cli import main
from bench.metrics import judged_progress
from bench.progress import median_interval, median_ranks, quality_table, time_to_quality
from scenarios import World, from_json, lower_bound, sweep_length
from tests.test_bench_runner import OPEN

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "scenarios" / "suites" / "smoke" / "smoke_door_4r.json"
PLANNERS = ("rrtstar", "aorrtc", "rrtconnect_shortcut", "rrtconnect")


def _coverage(n: int, l: int, u: int) -> float:
    """P(l <= B <= u - 1) for B ~ Binomial(n, 1/2), from the binomial coefficients."""
    return sum(math.comb(n, k) for k in range(l, u)) / 2 ** n


# ----------------------------------------------------------------------------- order statistics


def test_median_ranks_match_hand_computed_ranks():
    # n = 100 (Planner Developer Tools' table): ranks 40 and 60, zero-based 39 and 59, coverage 0.954
    lo, hi, cov = median_ranks(100)
    assert (lo, hi) == (39, 59) and cov == pytest.approx(_coverage(100, 40, 60)) and round(cov, 3) == 0.954
    # n = 20 by hand: P(6 <= B <= 14) = 0.9586 >= 0.95; every pair one rank narrower covers at most 0.936
    assert median_ranks(20)[:2] == (5, 14) and median_ranks(20)[2] == pytest.approx(_coverage(20, 6, 15))
    assert all(_coverage(20, l, l + 8) < 0.95 for l in range(1, 13))
    assert median_ranks(5) is None and median_ranks(6)[:2] == (0, 5)  # 1 - 2/64 = 0.969


def test_median_interval_with_unsolved_runs():
    rng = np.random.default_rng(1)
    finite = np.arange(1.0, 13.0)  # 12 runs reached q, 8 never did
    values = rng.permutation(np.r_[finite, np.full(8, np.inf)])
    median, lo, hi = median_interval(values)
    assert median == pytest.approx((10 + 11) / 2) and lo == 6.0 and hi == math.inf  # sorted[5], sorted[14]
    median, lo, hi = median_interval(np.r_[np.arange(1.0, 10.0), np.full(11, np.inf)])  # sorted[10] is inf
    assert median == math.inf and math.isnan(lo) and math.isnan(hi)
    x = np.r_[np.arange(1.0, 71.0), np.full(30, np.inf)]  # n = 100: sorted[39] = 40, sorted[59] = 60
    assert median_interval(x) == (pytest.approx(50.5), 40.0, 60.0)


def test_time_to_quality_of_a_hand_made_progress():
    progress = [[0.05, 2.4], [0.3, 1.6], [0.9, 1.3], [2.5, 1.12], [5.0, 1.12]]
    assert time_to_quality(progress, 1.5) == 0.9
    assert time_to_quality(progress, 1.6) == 0.3  # "at most q"
    assert time_to_quality(progress, 3.0) == 0.05
    assert time_to_quality(progress, 1.12) == 2.5
    assert time_to_quality(progress, 1.1) == math.inf and time_to_quality([], 1.5) == math.inf


def test_quality_table_counts_runs_reaching_a_threshold():
    import pandas as pd

    runs = pd.DataFrame({"scenario": ["a"] * 4, "planner": ["p", "p", "wsplan", "wsplan"],
                         "solved": [True, False, True, True], "quality": [1.2, None, 1.3, 1.1],
                         "progress": [[[0.1, 1.6], [1.0, 1.2]], [], [[0.5, 1.3]], [[0.2, 1.1]]]})
    t = quality_table(runs, "scenario", "wsplan", thresholds=(1.5,)).set_index("planner")
    assert t.loc["p", "reach_1.5_rate"] == 0.5 and t.loc["p", "ttq_1.5_median_s"] == math.inf
    assert t.loc["p", "ref_quality"] == pytest.approx(1.2)  # wsplan's median final quality
    assert t.loc["p", "reach_ref_rate"] == 0.5 and t.loc["wsplan", "reach_ref_rate"] == 0.5  # 1.3 > 1.2
    assert t.loc["wsplan", "ttq_1.5_median_s"] == pytest.approx(0.35)
    assert t.loc["wsplan", "ttq_ref_median_s"] == math.inf


# ----------------------------------------------------------------------------- judging snapshots


def test_judged_progress_drops_rejected_snapshots_and_never_beats_the_returned_path():
    scenario = from_json(OPEN)
    world, lb = World(scenario), lower_bound(scenario)
    straight = np.vstack([scenario.start, scenario.goal])
    off = np.zeros(scenario.robot.dof)
    off[1] = 0.4
    detour = np.vstack([scenario.start, (scenario.start + scenario.goal) / 2 + off, scenario.goal])
    short_of_goal = np.vstack([scenario.start, scenario.start])  # the judge rejects it: not at the goal
    q_detour = sweep_length(scenario, detour, world) / lb
    points, info = judged_progress(scenario, [(0.2, detour), (0.1, short_of_goal)], 1.0, q_detour, lb, world)
    assert info["progress_rejected"] == 1 and points == [[0.2, q_detour], [1.0, q_detour]]
    # a snapshot better than the returned path is credited with the returned path's quality only
    points, info = judged_progress(scenario, [(0.1, detour), (0.3, straight)], 0.5, q_detour, lb, world)
    assert info["progress_raised"] == 1 and points == [[0.1, q_detour], [0.5, q_detour]]
    assert judged_progress(scenario, [(0.1, straight)], 0.5, None, lb, world)[0] == []  # unsolved: no points


# ----------------------------------------------------------------------------- wsplan's own record


@pytest.mark.parametrize("scene", ["quick_rp_4r_a", "quick_door_4r"])
def test_wsplan_records_its_first_path_then_each_shortening(scene):
    import scenarios as sc

    scenario = sc.load(ROOT / "scenarios" / "suites" / "quick" / f"{scene}.json")
    result = sc.get_planner("wsplan")(scenario, 5.0, 1)
    assert result.solved
    world, lb = World(scenario), lower_bound(scenario)
    times = [t for t, _ in result.progress]
    assert len(times) >= 2 and times == sorted(times) and 0 < times[0] and times[-1] <= result.time_s
    final = sweep_length(scenario, result.waypoints, world) / lb
    first = sweep_length(scenario, result.progress[0][1], world) / lb
    last = sweep_length(scenario, result.progress[-1][1], world) / lb
    # the shortcuts, then the path returned (the same motions, rejoined: the sweep to sampling accuracy)
    assert first > final and last == pytest.approx(final, rel=1e-6)
    points, info = judged_progress(scenario, result.progress, result.time_s, final, lb, world)
    t, q = np.array(points).T
    assert info["progress_rejected"] == 0  # every snapshot certified
    assert np.all(np.diff(q) <= 0) and len(points) >= 3  # the first path, a shortening or more, the end
    assert t[0] == pytest.approx(times[0]) and q[-1] == pytest.approx(final, rel=1e-12)


# ----------------------------------------------------------------------------- real OMPL runs


@pytest.fixture(scope="module")
def real_rows(tmp_path_factory):
    """Rows of real runs of each planner of PLANNERS on a bundled scene, 0.4 s each, seeds 1 and 2,
    measured by bench.metrics as the runner's worker does, all in one fresh process (OMPL seeds
    only the first run of a process: these tests hold progress, not seeds)."""
    code = ("import json, sys, time, scenarios\n"
            "from bench.metrics import measure\n"
            "sc = scenarios.load(sys.argv[1])\n"
            "for name in sys.argv[2].split(','):\n"
            "    planner = scenarios.get_planner(name)\n"
            "    for seed in (1, 2):\n"
            "        t0, c0 = time.perf_counter(), time.process_time()\n"
            "        res = planner(sc, 0.4, seed)\n"
            "        row = measure(sc, name, seed, 0.4, res, time.perf_counter() - t0,\n"
            "                      time.process_time() - c0, 1.0)\n"
            "        print('ROW' + json.dumps(row, default=str))\n")
    out = subprocess.run([sys.executable, "-c", code, str(SCENE), ",".join(PLANNERS)], capture_output=True, text=True,
                         timeout=300, cwd=ROOT)
    rows = [json.loads(ln[3:]) for ln in out.stdout.splitlines() if ln.startswith("ROW")]
    assert len(rows) == 2 * len(PLANNERS), out.stderr[-2000:]
    return rows


def test_aorrtc_is_copied_while_it_runs_and_is_never_resumed(tmp_path):
    # ended and resumed, AORRTC crashed or outran its deadline on these development instances
    from scenarios import save
    from scenarios.family import build_instance, load_family

    family = load_family(ROOT / "scenarios" / "suites" / "families" / "rp_fixed_4r.family.json")
    code = ("import sys, scenarios\n"
            "r = scenarios.get_planner('aorrtc')(scenarios.load(sys.argv[1]), 1.0, 1)\n"
            "print('RESULT', r.status, len(r.progress), r.time_s)\n")
    for seed in (1, 4):
        instance = build_instance(family, seed)
        scene = tmp_path / f"{seed}.json"
        save(getattr(instance, "scenario", instance), scene)
        out = subprocess.run([sys.executable, "-c", code, str(scene)], capture_output=True, text=True, timeout=60,
                             cwd=ROOT)
        assert out.returncode == 0, out.stderr[-2000:]
        _, status, snapshots, time_s = next(ln for ln in out.stdout.splitlines() if ln.startswith("RESULT")).split()
        assert status == "ok" and int(snapshots) >= 1 and float(time_s) < 1.0 + 0.2, out.stdout


def test_real_runs_record_progress_ending_with_the_returned_path(real_rows):
    for row in real_rows:
        assert row["solved"], (row["planner"], row["reason"])
        progress = row["progress"]
        t, q = np.array(progress).T
        assert np.all(np.diff(t) >= 0)
        assert np.all(np.diff(q) <= 0), (row["planner"], progress)  # non-increasing quality
        assert q[-1] == pytest.approx(row["quality"], rel=1e-12)  # the last point: the returned path
        assert t[0] >= row["stat_first_solution_time_s"] - 1e-9  # not before the first solution
        assert t[-1] <= row["stat_call_time_s"] and row["stat_progress_rejected"] == 0
        assert len(progress) >= 2  # the first path, then the returned one
    rrtstar = [r for r in real_rows if r["planner"] == "rrtstar"]
    assert all(r["stat_progress_snapshots"] >= 1 and r["stat_first_solution_quality"] >= r["quality"] - 1e-9
               for r in rrtstar)
    shortcut = [r for r in real_rows if r["planner"] == "rrtconnect_shortcut"]
    assert all(r["stat_shortcut_rounds"] > 1 and r["time_s"] < 0.4 for r in shortcut)  # time: to the first path


def test_planner_arena_sees_the_progress_of_every_solved_optimizing_run(real_rows, tmp_path):
    pytest.importorskip("plannerarena", reason="the arena extra is not installed (make test installs it)")
    from plannerarena.database import load_database

    from bench import ompl_log
    from bench.report import load_frame

    (tmp_path / "runs.jsonl").write_text("".join(json.dumps(r) + "\n" for r in real_rows), encoding="utf-8")
    info = ompl_log.write_logs(load_frame(tmp_path), tmp_path, {})
    assert info.get("db") == ompl_log.DB_FILE, info
    db = load_database(tmp_path / ompl_log.DB_FILE)
    runs, progress = db["runs"].to_pandas(), db["progress"].to_pandas()
    optimizing = runs[runs["planner"].astype(str).isin(["rrtstar", "aorrtc", "rrtconnect_shortcut"])]
    assert len(optimizing) == 6 and optimizing["solved"].astype(int).all()
    counts = progress.groupby("runid").size()
    assert all(counts.get(i, 0) >= 2 for i in optimizing["id"]), counts.to_dict()
    assert progress["best cost"].min() >= 1.0 and progress["time"].min() > 0


# ----------------------------------------------------------------------------- command line


@pytest.mark.parametrize("value", ["1.2,abc", "0.9", "1", "1.2,,1.1", "inf"])
def test_report_rejects_a_quality_that_is_not_a_number_above_one(tmp_path, capsys, value):
    assert main(["report", str(tmp_path), "--quality", value]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--quality" in err and "not a number > 1" in err


def test_arena_without_a_database_is_one_line(tmp_path, capsys):
    assert main(["arena", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bench.db" in err


def test_the_anytime_verdict_rule():
    import pandas as pd

    from bench.experiments.anytime_verdict import verdict

    def rows(**planners):
        cols = ["ttq_ref_median_s", "ttq_ref_lo_s", "ttq_ref_hi_s", "reach_ref_lo", "reach_ref_hi"]
        return pd.DataFrame({p: dict(zip(cols, v)) for p, v in planners.items()}).T

    inf = math.inf
    # wsplan's median below, its share of runs reaching q above the other's (Wilson intervals apart)
    assert verdict(rows(wsplan=(0.3, 0.2, inf, 0.33, 0.7), rrt=(inf, None, None, 0.04, 0.3)), "ref") == "wsplan"
    assert verdict(rows(wsplan=(0.3, 0.2, inf, 0.33, 0.7), rrt=(inf, None, None, 0.1, 0.4)), "ref") == "not settled"
    # a planner whose whole interval lies below wsplan's
    assert verdict(rows(wsplan=(0.1, 0.08, 0.12, 0.8, 1.0), rrt=(0.03, 0.02, 0.05, 0.7, 1.0)), "ref") == (
        "rrt before wsplan")
