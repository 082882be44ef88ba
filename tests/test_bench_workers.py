"""Warm workers (``--isolation fork``) against fresh interpreters (``spawn``): the same paths, the same
seeds, the same fault handling, the memory measures and the memory limit."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import pytest

from bench.cli import main
from bench.runner import RUNS_FILE, Job, RunnerOptions, load_runs, row_key, run_benchmark
from tests.test_bench_runner import OPEN

D = "tests.planner_doubles:"
SMOKE = Path(__file__).resolve().parents[1] / "scenarios" / "suites" / "smoke"
OPTIMIZING = ("rrtstar", "bitstar")  # their final path depends on how far the budget let them go


def bench(*args: str) -> int:
    return main(["bench", "--quiet", "--no-plots", *args])


def run_both(tmp_path: Path, planners: list[str], seeds: int, budget: float, jobs: int = 2) -> dict[str, dict]:
    """The smoke suite under each isolation: rows by key, with each row's saved waypoints."""
    out = {}
    for iso in ("fork", "spawn"):
        d = tmp_path / iso
        assert bench("--suite", "smoke", "--planners", ",".join(planners), "--seeds", str(seeds), "--budget",
                     str(budget), "--jobs", str(jobs), "--isolation", iso, "--out", str(d)) == 0
        rows = {}
        for r in load_runs(d / RUNS_FILE):
            r["path"] = json.loads((d / r["path_file"]).read_text())["waypoints"] if r.get("path_file") else None
            rows[row_key(r)] = r
        out[iso] = rows
    assert set(out["fork"]) == set(out["spawn"]) and len(out["fork"]) == 3 * len(planners) * seeds
    return out


def assert_same_runs(out: dict[str, dict]) -> None:
    for key, spawned in out["spawn"].items():
        forked = out["fork"][key]
        assert forked["status"] == spawned["status"] == "ok", key
        if key[1] in OPTIMIZING:  # the first solution is the seed's alone
            for c in ("stat_first_solution_cost", "stat_first_solution_checks", "stat_seed_applied"):
                assert forked[c] == spawned[c], (key, c)
        else:
            assert forked["path"] == spawned["path"] and forked["collision_checks"] == spawned["collision_checks"], key
        if "stat_seed_applied" in spawned:
            assert forked["stat_seed_applied"] is True, key


def test_fork_and_spawn_give_the_same_paths(tmp_path):
    assert_same_runs(run_both(tmp_path, ["wsplan", "rrtconnect"], seeds=2, budget=10))


@pytest.mark.slow
def test_fork_and_spawn_give_the_same_paths_for_every_deterministic_planner(tmp_path):
    # a budget far above the non-optimizing planners' times; the optimizing ones use all of it
    assert_same_runs(run_both(tmp_path, ["wsplan", "wsplan_paper", "rrt", "rrtconnect", "rrtstar", "bitstar"],
                              seeds=2, budget=2))


def test_each_run_of_a_warm_worker_has_its_own_seed(tmp_path):
    """One worker, one scenario, RRTConnect with seeds 1..3 in turn: each fork seeds OMPL afresh."""
    jobs = [Job("smoke_door_4r", str(SMOKE / "smoke_door_4r.json"), "rrtconnect", seed, 10.0) for seed in (1, 2, 3)]
    rows = {}
    for iso in ("fork", "spawn"):
        run_benchmark(jobs, tmp_path / iso, RunnerOptions(jobs=1, isolation=iso, progress=False, save_paths=False))
        rows[iso] = {r["seed"]: r for r in load_runs(tmp_path / iso / RUNS_FILE)}
    assert all(r["stat_seed_applied"] and r["stat_ompl_seed"] == r["seed"] + 1 for r in rows["fork"].values())
    checks = [rows["fork"][s]["collision_checks"] for s in (1, 2, 3)]
    assert checks == [rows["spawn"][s]["collision_checks"] for s in (1, 2, 3)]
    assert len(set(checks)) == 3  # three seeds, three different searches: no run replayed its predecessor's


def write_open(tmp_path: Path) -> Path:
    suite = tmp_path / "suite"
    suite.mkdir()
    (suite / "open.json").write_text(json.dumps(OPEN))
    return suite


# the grace bounds the hang; elsewhere it is generous, so that a loaded machine makes no timeout
@pytest.mark.parametrize("planner, status, reason, grace", [
    ("segfault_planner", "crash", "SIGSEGV", 30),
    ("hang_planner", "timeout", "hard limit", 2),
    ("loud_raise_planner", "error", "loud double raised on purpose", 30),
    ("hog_planner", "out_of_memory", "above the memory limit of 1000 MB", 30),
    ("worker_killer_planner", "crash", "warm worker killed by SIGKILL during the run", 30),
])
def test_a_fault_is_recorded_the_other_runs_unaffected_and_resume_completes(tmp_path, planner, status, reason, grace):
    suite = write_open(tmp_path)
    out = tmp_path / "out"
    args = ["--suite", str(suite), "--planners", f"{D}{planner},{D}straight_planner", "--budget", "0.3",
            "--grace", str(grace), "--memory-limit", "1000", "--jobs", "1", "--out", str(out)]
    assert bench(*args, "--seeds", "1") == 0
    assert bench(*args, "--seeds", "3", "--resume") == 0  # the rest of the benchmark, after the fault
    lines = [json.loads(line) for line in (out / RUNS_FILE).read_text().splitlines() if line.strip()]
    assert len(lines) == len({row_key(r) for r in lines}) == 6
    for r in lines:
        if r["planner"] == D + planner:
            assert r["status"] == status and reason in r["reason"], r
        else:
            assert r["status"] == "ok", r
    assert bench(*args, "--seeds", "3", "--resume") == 0  # nothing left: nothing run again
    assert len((out / RUNS_FILE).read_text().splitlines()) == 6


def _warm_workers() -> list[int]:
    """Pids of this process's warm workers."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
                cmd = (entry / "cmdline").read_bytes()
            except (OSError, IndexError, ValueError):
                continue
            if ppid == os.getpid() and b"bench.worker" in cmd:
                pids.append(int(entry.name))
    return pids


def test_a_worker_killed_between_runs_is_replaced(tmp_path):
    scenario = tmp_path / "open.json"
    scenario.write_text(json.dumps(OPEN))
    jobs = [Job("open", str(scenario), D + "straight_planner", seed, 2.0) for seed in range(1, 6)]
    killed = []

    def kill_the_worker(row):  # a row is recorded once its run ended: its worker is idle now
        if len(killed) < 2:
            (pid,) = _warm_workers()
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    stats = run_benchmark(jobs, tmp_path / "out", RunnerOptions(jobs=1, progress=False), on_row=kill_the_worker)
    assert len(killed) == 2 and stats.finished == 5 and stats.failed == 0
    rows = load_runs(tmp_path / "out" / RUNS_FILE)
    assert sorted(r["seed"] for r in rows) == [1, 2, 3, 4, 5] and all(r["status"] == "ok" for r in rows)
    assert not _warm_workers()  # and none left behind


@pytest.mark.parametrize("isolation", ["fork", "spawn"])
def test_rss_increase_is_the_run_s_own_memory(tmp_path, isolation):
    scenario = tmp_path / "open.json"
    scenario.write_text(json.dumps(OPEN))
    jobs = [Job("open", str(scenario), D + planner, 1, 5.0) for planner in ("alloc_200mb_planner", "straight_planner")]
    run_benchmark(jobs, tmp_path / "out", RunnerOptions(isolation=isolation, progress=False, save_paths=False))
    rows = {r["planner"].split(":")[1]: r for r in load_runs(tmp_path / "out" / RUNS_FILE)}
    assert rows["alloc_200mb_planner"]["status"] == "ok"
    assert rows["alloc_200mb_planner"]["rss_increase_mb"] == pytest.approx(200, abs=30)
    assert rows["straight_planner"]["rss_increase_mb"] < 30
    assert rows["alloc_200mb_planner"]["peak_rss_mb"] >= 200  # the process's peak holds the run's own


def test_memory_measures_are_none_without_clear_refs(monkeypatch):
    import bench.worker as worker

    monkeypatch.setattr(worker, "reset_peak_rss", lambda: False)
    row = worker.run_planner({"scenario": "open", "scenario_file": str(SMOKE / "smoke_open_rod.json"),
                              "planner": D + "straight_planner", "seed": 1, "budget_s": 1.0})
    assert row["rss_increase_mb"] is None and row["peak_rss_mb"] > 0


@pytest.mark.parametrize("value", ["0", "-5", "lots", "nan"])
def test_a_bad_memory_limit_is_one_line_exit_2(tmp_path, capsys, value):
    with pytest.raises(SystemExit) as exc:  # argparse's usage error
        bench("--suite", "smoke", "--memory-limit", value, "--out", str(tmp_path / "out"))
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--memory-limit" in err[0]
    assert not (tmp_path / "out").exists()
