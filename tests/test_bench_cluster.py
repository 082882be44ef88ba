"""`wsplan bench --cluster` on a Dask LocalCluster bound to 127.0.0.1, started once (``local:2``) for this module
and stopped at its end; the command line reaches it by its tcp:// address as it would a remote scheduler."""

from __future__ import annotations

import json
import os
import signal
import socket

import pytest

pytest.importorskip("distributed")

from bench.cli import main  # noqa: E402
from bench.cluster import Cluster  # noqa: E402
from bench.runner import RUNS_FILE, Job, RunnerOptions, load_runs, row_key, run_benchmark  # noqa: E402
from tests.test_bench_runner import OPEN, make_suite  # noqa: E402

VERDICT = ("status", "solved", "valid")


@pytest.fixture(scope="module")
def cluster():
    c = Cluster("local:2")
    yield c
    c.close()


def _keys_in_file(path) -> list[tuple]:
    """Every row's key, duplicates included (load_runs would hide them)."""
    return [row_key(json.loads(line)) for line in path.read_text().splitlines() if line.strip()]


@pytest.mark.parametrize("suite, planner, runs", [
    ("tiny", "tests.planner_doubles:straight_planner", 2),  # the command's whole path, fast
    # a budget far above wsplan's time here (~0.3 s): its verdicts must not depend on how loaded the machine is
    pytest.param("smoke", "wsplan", 3, marks=pytest.mark.slow),
])
def test_a_two_worker_cluster_gives_the_rows_of_the_local_runner(tmp_path, cluster, suite, planner, runs):
    if suite == "tiny":
        suite = str(make_suite(tmp_path / "suite"))
    args = ["bench", "--quiet", "--no-plots", "--suite", suite, "--planners", planner, "--seeds", "1", "--budget", "10"]
    assert main(args + ["--out", str(tmp_path / "local")]) == 0
    address = cluster.client.scheduler.address
    assert address.startswith("tcp://127.0.0.1:")
    assert main(args + ["--out", str(tmp_path / "cluster"), "--cluster", address]) == 0
    local = {row_key(r): r for r in load_runs(tmp_path / "local" / RUNS_FILE)}
    cluster = {row_key(r): r for r in load_runs(tmp_path / "cluster" / RUNS_FILE)}
    assert len(local) == runs and set(cluster) == set(local)
    assert all(r["host"] and r["host_class"] for r in [*local.values(), *cluster.values()])
    for key, row in cluster.items():
        assert [row[c] for c in VERDICT] == [local[key][c] for c in VERDICT], key
        # both planners are deterministic: the same path, judged the same, after the same checks
        expected = local[key]["quality"]  # None for a path the judge rejects
        assert row["quality"] == (expected if expected is None else pytest.approx(expected, rel=1e-9))
        assert row["collision_checks"] == local[key]["collision_checks"]
        assert row["worker"].startswith("tcp://127.0.0.1:") and len(row["affinity"]) == 1
    inv = json.loads((tmp_path / "cluster" / "environment.json").read_text())["invocations"][-1]
    assert inv["cluster"] == address and inv["jobs"] == 2 and len(inv["workers"]) == 2
    for worker in inv["workers"].values():
        machine = worker["machine"]
        assert machine["hostname"] and machine["cpu_model"] and machine["cores_available"] >= 1
    assert {r["host_class"] for r in cluster.values()} == {w["machine"]["cpu_model"] for w in inv["workers"].values()}
    assert f"Cluster `{address}`: 2 workers on 1 host(s)" in (tmp_path / "cluster" / "report.md").read_text()


@pytest.mark.slow  # kills a dask worker mid-run; the fast cluster path is the command test above
def test_a_worker_killed_mid_run_and_every_run_recorded_once(tmp_path, cluster):
    scenario_file = tmp_path / "open.json"
    scenario_file.write_text(json.dumps(OPEN))
    jobs = [Job("open", str(scenario_file), "tests.planner_doubles:sleepy_straight_planner", seed, 3.0)
            for seed in range(1, 5)]
    opts = RunnerOptions(progress=False, save_paths=False)
    out = tmp_path / "out"
    assert run_benchmark(jobs[:1], out, opts).finished == 1  # the local runner first: the cluster resumes its folder
    recorded: list[dict] = []
    killed: dict = {}

    def busy(dask_worker):  # runs on each worker
        return os.getpid(), len(dask_worker.state.executing)

    def kill_a_busy_worker(row):
        recorded.append(row)
        if killed:
            return
        for address, (pid, executing) in cluster.client.run(busy).items():
            if executing:  # its run's process dies with it (parent-death signal); the nanny starts a new worker
                os.kill(pid, signal.SIGKILL)
                killed.update(address=address, after=len(recorded))
                return

    stats = cluster.run(jobs, out, opts, on_row=kill_a_busy_worker)
    assert killed, "no worker was busy when the first cluster run came back"
    assert stats.skipped == 1 and stats.finished == 3 and not stats.lost and not stats.interrupted
    keys = _keys_in_file(out / RUNS_FILE)
    assert len(keys) == len(set(keys)) == 4
    assert all(r["status"] == "ok" for r in load_runs(out / RUNS_FILE))
    # the killed run was redone by another worker: nothing came from the dead one afterwards
    assert len(recorded) == 3 and all(r["worker"] != killed["address"] for r in recorded[killed["after"]:])
    assert killed["after"] < 3


def test_an_unreachable_scheduler_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys):
    with socket.socket() as s:  # a loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    out = tmp_path / "out"
    base = ["bench", "--suite", "smoke", "--planners", "wsplan", "--out", str(out), "--cluster"]
    assert main(base + [f"tcp://127.0.0.1:{port}"]) == 2
    assert main(base + ["local:0"]) == 2
    assert main(base + ["127.0.0.1:8786"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and all(line.startswith("wsplan: --cluster ") for line in err)
    assert err[0] == f"wsplan: --cluster tcp://127.0.0.1:{port}: cannot reach the scheduler (Connection refused)"
    assert not out.exists()


@pytest.mark.slow  # a cluster of its own whose workers die over and over
def test_a_run_whose_workers_keep_dying_is_lost_not_recorded(tmp_path):
    import dask

    scenario_file = tmp_path / "open.json"
    scenario_file.write_text(json.dumps(OPEN))
    jobs = [Job("open", str(scenario_file), f"tests.planner_doubles:{name}", 1, 2.0)
            for name in ("parent_killer_planner", "straight_planner")]
    out = tmp_path / "out"
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):  # the first death is final
        doomed = Cluster("local:2")
    try:
        stats = doomed.run(jobs, out, RunnerOptions(progress=False, save_paths=False))
    finally:
        doomed.close()
    assert len(stats.lost) == 1 and "parent_killer_planner" in stats.lost[0] and "KilledWorker" in stats.lost[0]
    assert [r["planner"] for r in load_runs(out / RUNS_FILE)] == ["tests.planner_doubles:straight_planner"]
