"""Metrics, runs.jsonl bookkeeping, OMPL log text and `wsplan compare` without worker processes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bench.cli import main
from bench.compare import Thresholds, compare_dirs
from bench.metrics import failure_row, flatten_stats, measure
from bench.ompl_log import experiment_log
from bench.report import load_frame, summarize, with_effort
from bench.runner import RunLog, load_runs
from scenarios import PlanResult, finalize, from_json, sweep_length
from tests import planner_doubles as doubles
from tests.test_bench_runner import OPEN

SCEN = from_json(OPEN)


def test_measure_rejects_a_lying_planner():
    res = doubles.liar_planner(SCEN, 1.0, 1)
    row = measure(SCEN, "liar", 1, 1.0, res, 0.01, 0.01, 90.0)
    assert row["status"] == "invalid_path" and not row["solved"] and not row["valid"]
    assert row["quality"] is None and row["lower_bound"] > 0


def test_measure_of_a_valid_path_and_first_solution():
    res = doubles.straight_planner(SCEN, 1.0, 1)
    row = measure(SCEN, "line", 1, 1.0, res, 0.02, 0.02, 90.0)
    assert row["status"] == "ok" and row["solved"] and row["valid"]
    assert row["quality"] == pytest.approx(1.0, abs=1e-6)  # straight line in an open box meets the bound
    detour = np.vstack([SCEN.start, 0.5 * (SCEN.start + SCEN.goal) + np.r_[0.0, 0.5, np.zeros(SCEN.robot.dof - 2)],
                        SCEN.goal])
    opt = PlanResult(True, np.vstack([SCEN.start, SCEN.goal]), 1.0, 1.0, 5, "ok", "",
                     {"first_solution_time_s": 0.25, "solve_time_s": 0.9, "first_solution_waypoints": detour.tolist()})
    r2 = measure(SCEN, "opt", 1, 1.0, opt, 1.1, 1.0, 90.0)
    assert r2["time_s"] == pytest.approx(0.45)  # wall 1.1 minus the 0.65 s solve() spent after the first solution
    assert r2["stat_first_solution_quality"] == pytest.approx(sweep_length(SCEN, detour) / row["lower_bound"], rel=1e-9)
    assert r2["stat_first_solution_quality"] > 1.005  # the detour is longer than the bound
    assert r2["stat_call_time_s"] == 1.1


def test_measure_takes_the_judges_time_off_the_call_but_no_more_than_judging_takes():
    W = np.vstack([SCEN.start, SCEN.goal])
    honest = finalize(SCEN, True, W, 0.1, 0.1, 5)
    assert honest.stats["judge_s"] > 0 and honest.stats["judge_cpu_s"] >= 0
    row = measure(SCEN, "p", 1, 1.0, honest, 0.5, 0.5, 90.0)
    assert 0.5 - honest.stats["judge_s"] - 1e-9 <= row["time_s"] < 0.5 and row["stat_call_time_s"] == 0.5
    liar = PlanResult(True, W, 0.1, 0.1, 5, "ok", "", {"judge_s": 0.45, "judge_cpu_s": 0.45})
    row = measure(SCEN, "p", 1, 1.0, liar, 0.5, 0.5, 90.0)
    assert row["time_s"] > 0.4 and row["cpu_s"] > 0.4  # its stats claim 0.45 s of judging; judging takes ms
    unjudged = PlanResult(False, np.zeros((0, 4)), 0.1, 0.1, 5, "no_solution", "", {"judge_s": 0.45})
    assert measure(SCEN, "p", 1, 1.0, unjudged, 0.5, 0.5, 90.0)["time_s"] == 0.5


def test_measure_judges_the_raw_path_a_planner_reports():
    """OMPL's raw (unsimplified) path is judged by the benchmark, outside the planner's timed call."""
    W = np.vstack([SCEN.start, SCEN.goal])
    outside = SCEN.start.copy()
    outside[:2] = [-5.0, 3.0]  # the base outside the world
    for raw, valid in ((W, True), (np.vstack([SCEN.start, outside, SCEN.goal]), False)):
        res = PlanResult(True, W, 0.1, 0.1, 5, "ok", "", {"raw_path": raw.tolist()})
        row = measure(SCEN, "ompl", 1, 1.0, res, 0.1, 0.1, 90.0)
        assert row["solved"] and row["stat_raw_valid"] is valid
        assert (row["stat_raw_quality"] is not None) is valid and ("stat_raw_reason" in row) is not valid


def test_flatten_stats_keeps_scalars_only():
    flat = flatten_stats({"a": 1, "B c": 2.5, "n": {"x": True}, "l": [1], "s": "x" * 100, "t": "ok",
                          "inf": float("inf"), "np": np.float64(3.0)})
    assert flat == {"stat_a": 1, "stat_b_c": 2.5, "stat_n_x": True, "stat_t": "ok", "stat_inf": None, "stat_np": 3.0}


def test_runlog_skips_torn_line_and_never_duplicates(tmp_path):
    path = tmp_path / "runs.jsonl"
    row = failure_row("s", "p", 1, 1.0, "crash", "x")
    path.write_text(json.dumps(row) + "\n" + '{"scenario": "s", "plan')  # killed mid-write
    log = RunLog(path)
    assert not log.append(row)
    assert log.append(failure_row("s", "p", 2, 1.0, "crash", "x"))
    log.close()
    skipped = []
    assert [r["seed"] for r in load_runs(path, skipped)] == [1, 2]
    assert skipped == [2]  # the torn line, now between the two rows


def test_report_names_the_lines_it_skips(tmp_path, capsys):
    folder = _write(tmp_path / "b", _runs(3, 0.1, 1.2))
    lines = (folder / "runs.jsonl").read_text().splitlines()
    lines[1:1] = ['{"scenario": "s", "plan', "[1, 2]"]  # a torn row, and a line that is no row
    (folder / "runs.jsonl").write_text("\n".join(lines) + "\n")
    df = load_frame(folder)
    assert len(df) == len(lines) - 2
    err = capsys.readouterr().err
    assert "2 line(s) skipped" in err and "line 2, 3" in err


def _row(scenario, planner, seed, solved, time_s, quality, budget=1.0, checks=10):
    r = failure_row(scenario, planner, seed, budget, "timeout", "")
    r.update(status="ok" if solved else "no_solution", solved=solved, valid=solved, time_s=time_s,
             quality=quality if solved else None, collision_checks=checks, peak_rss_mb=100.0)
    return r


def _write(folder, rows):
    folder.mkdir()
    log = RunLog(folder / "runs.jsonl")
    for r in rows:
        log.append(r)
    log.close()
    return folder


def _runs(ws_solved, ws_time, ws_quality, ws_checks=10):
    rows = []
    for seed in range(1, 6):
        rows.append(_row("a", "wsplan", seed, seed <= ws_solved, ws_time, ws_quality, checks=ws_checks))
        rows.append(_row("a", "rrt", seed, True, 0.5, 2.0))
    return rows


def test_summary_counts_unsolved_at_budget_and_ratio():
    import pandas as pd

    df = with_effort(pd.DataFrame(_runs(3, 0.1, 1.2)))
    s = summarize(df).set_index(["scenario", "planner"])
    assert s.loc[("a", "wsplan"), "success_rate"] == pytest.approx(0.6)
    assert s.loc[("a", "wsplan"), "time_median_s"] == pytest.approx(0.1)  # 3 of 5 at 0.1, 2 at budget 1.0
    assert s.loc[("a", "wsplan"), "time_q3_s"] == pytest.approx(1.0)
    assert s.loc[("a", "rrt"), "time_ratio"] == pytest.approx(5.0)
    assert s.loc[("ALL", "rrt"), "time_ratio"] == pytest.approx(5.0)


def test_checks_ratio_counts_checks_to_the_first_solution():
    """An optimizing planner that keeps checking after its first solution is compared on the
    checks it made until then; an unsolved run counts all of its checks."""
    import pandas as pd

    rows = []
    for seed in range(1, 6):
        ws = _row("a", "wsplan", seed, True, 0.1, 1.1)
        ws["collision_checks"] = 100
        star = _row("a", "rrtstar", seed, True, 0.5, 1.2)
        star["collision_checks"], star["stat_first_solution_checks"] = 90_000, 400
        rrt = _row("a", "rrt", seed, seed <= 2, 0.5, 2.0)
        rrt["collision_checks"] = 2_000
        rows += [ws, star, rrt]
    s = summarize(with_effort(pd.DataFrame(rows))).set_index(["scenario", "planner"])
    assert s.loc[("a", "rrtstar"), "checks_ratio"] == pytest.approx(4.0)
    assert s.loc[("a", "rrt"), "checks_ratio"] == pytest.approx(20.0)
    assert s.loc[("ALL", "rrtstar"), "checks_ratio"] == pytest.approx(4.0)
    assert s.loc[("a", "wsplan"), "checks_ratio"] == pytest.approx(1.0)


def test_report_counts_paths_valid_at_the_samples_but_not_certified(tmp_path):
    from bench.report import render_markdown

    rows = _runs(5, 0.1, 1.2)
    bad = next(r for r in rows if r["planner"] == "rrt")
    bad.update(status="invalid_path", solved=False, valid=False, certified=False,
               reason="motion 3 -> 4 is not certified: collides at t=0.25 (link 1 against the obstacles and bounds)")
    df = load_frame(_write(tmp_path / "r", rows))
    summary = summarize(df).set_index(["scenario", "planner"])
    assert summary.loc[("a", "rrt"), "uncertified"] == 1 and summary.loc[("a", "wsplan"), "uncertified"] == 0
    text = render_markdown(df, summarize(df), {}, "wsplan", {}, {})
    assert "1 invalid_path, 1 of them valid at the samples but not certified" in text


def test_report_shows_successes_past_the_budget(tmp_path):
    from bench.report import render_markdown

    rows = _runs(5, 0.1, 1.2)
    rows[0]["time_s"] = 1.3  # wsplan seed 1: solved, but after its 1 s budget
    df = load_frame(_write(tmp_path / "r", rows))
    summary = summarize(df)
    assert summary.set_index(["scenario", "planner"]).loc[("a", "wsplan"), "late"] == 1
    text = render_markdown(df, summary, {}, "wsplan", {}, {}).split("## Time to quality")[0]  # the time tables
    wsplan_rows = [line for line in text.splitlines() if line.startswith("| wsplan |")]
    assert wsplan_rows and all(line.rstrip(" |").endswith("1 solved late") for line in wsplan_rows)
    rrt_rows = [line for line in text.splitlines() if line.startswith("| rrt |")]
    assert rrt_rows and all("late" not in line for line in rrt_rows)


def test_report_gives_the_share_of_ompls_time_its_simplification_took(tmp_path):
    from bench.report import SIMPLIFY, render_markdown

    rows = _runs(5, 0.1, 1.2)
    for r in rows:
        if r["planner"] == "rrt":
            r["stat_simplify_time_s"] = 0.02 * r["seed"]  # seeds 1-5: median 0.06 s
    df = load_frame(_write(tmp_path / "r", rows))
    summary = summarize(df)
    s = summary.set_index(["scenario", "planner"])
    assert s.loc[("a", "rrt"), "simplify_median_s"] == pytest.approx(0.06)
    assert np.isnan(s.loc[("a", "wsplan"), "simplify_median_s"])  # it reports none: its time includes its shortening
    text = render_markdown(df, summary, {}, "wsplan", {}, {})
    lines = text.splitlines()
    for kind in ("| planner | runs |", "| planner | solved |"):  # the overall table, scenario a's
        at = next(i for i, line in enumerate(lines) if line.startswith(kind))
        rrt = next(line for line in lines[at:] if line.startswith("| rrt | "))
        assert rrt.split(" | ")[lines[at].split(" | ").index(SIMPLIFY)] == "0.06"
    assert "the path simplification (its share: median simplify s" in text


def test_ratio_of_a_planner_whose_median_run_failed_is_a_lower_bound(tmp_path):
    from bench.report import ratio_table

    rows = _runs(5, 0.1, 1.2)
    for r in rows:
        if r["planner"] == "rrt" and r["seed"] <= 3:  # 3 of 5 unsolved: the median time is the budget
            r.update(status="no_solution", solved=False, valid=False, time_s=1.0, quality=None)
    summary = summarize(load_frame(_write(tmp_path / "r", rows)))
    s = summary.set_index(["scenario", "planner"])
    assert s.loc[("a", "rrt"), "time_ratio"] == pytest.approx(10.0)
    assert s.loc[("a", "rrt"), "time_ratio_at_least"] and not s.loc[("a", "wsplan"), "time_ratio_at_least"]
    table = ratio_table(summary, "wsplan")
    assert "| a | ≥ 10 |" in table and "| **geometric mean** | ≥ 10 |" in table
    rows_ok = summarize(load_frame(_write(tmp_path / "ok", _runs(5, 0.1, 1.2))))
    assert "≥" not in ratio_table(rows_ok, "wsplan")


def test_compare_gates_hardware_neutral_metrics_and_times_only_on_request(tmp_path, capsys):
    old = _write(tmp_path / "old", _runs(5, 0.1, 1.2))
    same = _write(tmp_path / "same", _runs(5, 0.1, 1.2))
    worse = _write(tmp_path / "worse", _runs(3, 0.1, 1.5))  # success 100% -> 60%, quality +25%
    more_checks = _write(tmp_path / "checks", _runs(5, 0.1, 1.2, ws_checks=20))  # twice the checks to a solution
    slower = _write(tmp_path / "slower", _runs(5, 0.4, 1.2))  # only times: wsplan 0.1 -> 0.4 s, wsplan/rrt 0.2 -> 0.8
    assert main(["compare", str(old), str(same)]) == 0
    assert "No regression" in capsys.readouterr().out
    assert main(["compare", str(old), str(worse)]) == 1
    out = capsys.readouterr().out
    assert "REGRESSION" in out and "success 100% -> 60%" in out and "quality 1.2 -> 1.5" in out
    assert main(["compare", str(old), str(more_checks)]) == 1
    assert "checks to solution 10 -> 20" in capsys.readouterr().out
    assert main(["compare", str(old), str(more_checks), "--max-checks-increase", "1.5"]) == 0
    capsys.readouterr()
    assert main(["compare", str(old), str(slower)]) == 0  # a different machine's speed is no regression
    out = capsys.readouterr().out
    assert "No regression" in out and "0.1 → 0.4" in out  # listed, not gated
    assert main(["compare", str(old), str(slower), "--time-gates"]) == 1
    out = capsys.readouterr().out
    assert "median time 0.1 -> 0.4 s" in out and "wsplan/rrt time ratio 0.2 -> 0.8" in out
    assert main(["compare", str(old), str(slower), "--time-gates", "--max-time-increase", "5",
                 "--max-time-ratio-increase", "5"]) == 0
    res = compare_dirs(old, worse, thresholds=Thresholds(max_success_drop=0.5, max_quality_increase=0.3))
    assert res.regressions == []


def test_compare_says_when_the_overall_rows_pool_different_scenarios(tmp_path, capsys):
    old = _write(tmp_path / "old", _runs(5, 0.1, 1.2))
    more = _write(tmp_path / "more", _runs(5, 0.1, 1.2) + [_row("b", "wsplan", 1, True, 0.1, 1.2)])
    assert main(["compare", str(old), str(old)]) == 0
    assert "pool different scenarios" not in capsys.readouterr().out
    assert main(["compare", str(old), str(more)]) == 0
    out = capsys.readouterr().out
    assert "| b | wsplan | only in new |" in out and "1 (scenario, planner) rows are in one folder only" in out


def test_plot_labels_count_runs_only_where_planners_ran_different_numbers():
    import pandas as pd

    from bench.plots import _labels

    df = pd.DataFrame(_runs(5, 0.1, 1.2))
    assert _labels(df, ["rrt", "wsplan"]) == ["rrt", "wsplan"]
    fewer = df[(df["planner"] == "wsplan") | (df["seed"] <= 2)]
    assert _labels(fewer, ["rrt", "wsplan"]) == ["rrt (2 runs)", "wsplan (5 runs)"]


def test_archived_runs_are_read_as_runs_jsonl_and_resume_appends_beside_them(tmp_path, capsys):
    rows = _runs(5, 0.1, 1.2)
    folder = _write(tmp_path / "a", rows)
    assert main(["report", str(folder), "--no-plots", "--archive-runs"]) == 0
    archive = folder / "runs.jsonl.gz"
    assert archive.is_file() and not (folder / "runs.jsonl").exists()
    assert load_runs(folder / "runs.jsonl") == load_runs(_write(tmp_path / "b", rows) / "runs.jsonl")
    first = archive.read_bytes()
    assert main(["report", str(folder), "--no-plots", "--archive-runs"]) == 0  # nothing new: the same bytes
    assert archive.read_bytes() == first
    log = RunLog(folder / "runs.jsonl")  # what --resume opens
    assert not log.append(rows[0])  # archived: never written twice
    assert log.append(_row("b", "wsplan", 1, True, 0.1, 1.2))
    log.close()
    assert len(load_runs(folder / "runs.jsonl")) == len(rows) + 1
    assert main(["compare", str(folder), str(folder)]) == 0  # an archived folder is a benchmark folder
    assert main(["report", str(folder), "--no-plots"]) == 0
    assert "11 runs" in (folder / "report.md").read_text()


def test_compare_refuses_what_would_hide_a_regression(tmp_path, capsys):
    """A reference planner that is not in a folder, a folder without runs, a threshold that is not a
    finite number >= 0: each is bad input (exit 2, one line), never "No regression"."""
    old = _write(tmp_path / "old", _runs(5, 0.1, 1.2))
    worse = _write(tmp_path / "worse", _runs(0, 0.1, 1.2))  # every wsplan run fails
    no_wsplan = _write(tmp_path / "no_wsplan", [r for r in _runs(5, 0.1, 1.2) if r["planner"] != "wsplan"])
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "runs.jsonl").write_text("")
    for argv in (["compare", str(old), str(worse), "--reference", "wsplna"],
                 ["compare", str(old), str(no_wsplan)],
                 ["compare", str(old), str(empty)]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "wsplan:" in err[0], err
    for value in ("nan", "-1", "inf"):
        with pytest.raises(SystemExit) as exc:
            main(["compare", str(old), str(worse), "--max-success-drop", value])
        assert exc.value.code == 2
        assert "--max-success-drop must be a finite number >= 0" in capsys.readouterr().err
    assert main(["compare", str(old), str(worse)]) == 1


def test_bench_and_report_refuse_a_reference_planner_that_did_not_run(tmp_path, capsys):
    """Time ratios to a planner without runs would be blank columns, not an answer: bad input."""
    old = _write(tmp_path / "old", _runs(5, 0.1, 1.2))
    before = (old / "runs.jsonl").read_bytes()
    for argv in (["report", str(old), "--reference", "wsplna"],
                 ["bench", "--suite", "smoke", "--planners", "rrt", "--reference", "wsplan",
                  "--out", str(tmp_path / "o")]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "--reference" in err[0], err
    assert (old / "runs.jsonl").read_bytes() == before and not (old / "report.md").exists()
    assert not (tmp_path / "o").exists()
    assert main(["report", str(old), "--reference", "rrt", "--no-plots"]) == 0
    assert "time ratio to rrt" in (old / "report.md").read_text()


@pytest.mark.parametrize("value", ["nan", "inf", "-1", "0"])
def test_bench_refuses_a_budget_that_is_not_a_positive_finite_number(value, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["bench", "--suite", "smoke", "--planners", "rrt", "--budget", value, "--out", str(tmp_path / "o")])
    assert exc.value.code == 2 and "--budget must be a finite number > 0" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_experiment_log_lines_end_with_separator(tmp_path):
    rows = _runs(3, 0.1, 1.2)
    _write(tmp_path / "d", rows)
    df = load_frame(tmp_path / "d")
    text = experiment_log("a", df, {})
    lines = text.splitlines()
    assert lines[1] == "Experiment a" and "2 planners" in lines and lines[-1] == "."
    run_lines = [ln for ln in lines if ln.count("; ") >= 10]
    assert len(run_lines) == len(rows) and all(ln.endswith("; ") for ln in run_lines)


def test_report_groups_times_by_host_class_when_cpus_differ(tmp_path):
    from bench.report import render_markdown

    fast = [dict(r, host="a1", host_class="CPU A") for r in _runs(5, 0.1, 1.2)]
    slow = [dict(r, seed=r["seed"] + 5, time_s=r["time_s"] * 3, host="b1", host_class="CPU B")
            for r in _runs(5, 0.1, 1.2)]
    df = load_frame(_write(tmp_path / "mixed", fast + slow))
    text = render_markdown(df, summarize(df), {}, "wsplan", {}, {})
    assert "Runs come from 2 host classes" in text and "**CPU A** (10 runs on a1)" in text
    overall = text[text.index("## Overall"):text.index("## Time ratio")]
    assert overall.index("Host class **CPU A**") < overall.index("| wsplan | 5 | 100% | 0.1 |")
    assert overall.index("Host class **CPU B**") < overall.index("| wsplan | 5 | 100% | 0.3 |")
    one = load_frame(_write(tmp_path / "one", fast))
    assert "host class" not in render_markdown(one, summarize(one), {}, "wsplan", {}, {}).lower()
