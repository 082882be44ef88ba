"""Test doubles for the benchmark runner, loadable as ``tests.planner_doubles:<name>``.

Each follows the planner interface ``plan(scenario, budget_s, seed) -> PlanResult``; the
misbehaving ones exercise the runner's isolation (abort, segfault, hang, raise, exhaust memory,
kill the worker) and the metrics' refusal to trust a planner's own claim (``liar_planner``).
"""

from __future__ import annotations

import os
import time

import numpy as np

from scenarios import PlanResult, Scenario, finalize


def _straight(scenario: Scenario) -> np.ndarray:
    return np.vstack([scenario.start, scenario.goal])


def straight_planner(scenario: Scenario, budget_s: float, seed: int) -> PlanResult:
    """Straight-line motion start -> goal: valid in an open scenario, judged invalid otherwise."""
    t0, c0 = time.perf_counter(), time.process_time()
    W = _straight(scenario)
    return finalize(scenario, True, W, time.perf_counter() - t0, time.process_time() - c0, 2,
                    {"iterations": 1, "nested": {"depth": 2}, "label": "line", "ignored_list": [1, 2]})


def slow_straight_planner(scenario: Scenario, budget_s: float, seed: int) -> PlanResult:
    """The straight line after sleeping 0.4 s (gives a test time to interrupt the runner)."""
    time.sleep(0.4)
    return straight_planner(scenario, budget_s, seed)


def optimizing_planner(scenario: Scenario, budget_s: float, seed: int) -> PlanResult:
    """Reports a detour as its first solution (at 0.01 s) and the straight line as its final one."""
    t0 = time.perf_counter()
    mid = (scenario.start + scenario.goal) / 2.0
    xmin, ymin, xmax, ymax = scenario.bounds
    mid[1] = min(mid[1] + 0.25 * (ymax - ymin), ymax - 1.0)
    first = np.vstack([scenario.start, mid, scenario.goal])
    time.sleep(0.05)
    return finalize(scenario, True, _straight(scenario), time.perf_counter() - t0, 0.0, 10,
                    {"first_solution_time_s": 0.01, "first_solution_waypoints": first.tolist()})


def abort_planner(scenario: Scenario, budget_s: float, seed: int) -> PlanResult:
    """Dies by SIGABRT, as a segfaulting native planner would."""
    os.abort()


def hang_planner(scenario: Scenario, budget_s: float, seed: int) -> PlanResult:
    """Ignores its budget forever."""
    while True:
        time.sleep(1.0)


def raise_planner(scenario: Scenario, budget_s: float, seed: int) -> PlanResult:
    raise RuntimeError("double raised on purpose")


def liar_planner(scenario: Scenario, budget_s: float, seed: int) -> PlanResult:
    """Claims success with a path that does not reach the goal, bypassing ``finalize``."""
    W = np.vstack([scenario.start, scenario.start])
    return PlanResult(True, W, 0.001, 0.001, 1, "ok", "", {})


def nosolution_planner(scenario: Scenario, budget_s: float, seed: int) -> PlanResult:
    return finalize(scenario, False, None, 0.001, 0.001, 0, {}, reason="gave up")


def sleepy_straight_planner(scenario: Scenario, budget_s: float, seed: int) -> PlanResult:
    """The straight line after sleeping 1.5 s (long enough to kill the worker running it mid-run)."""
    time.sleep(1.5)
    return straight_planner(scenario, budget_s, seed)


def _parent_of(pid: int) -> int:
    stat = open(f"/proc/{pid}/stat", encoding="ascii").read()
    return int(stat.rsplit(")", 1)[1].split()[1])  # the field after the state, past the command's parentheses


def parent_killer_planner(scenario: Scenario, budget_s: float, seed: int) -> PlanResult:
    """SIGKILLs the process that started its run (a Dask worker in tests/test_bench_cluster.py): the warm
    worker's parent when the run is a warm worker's fork."""
    import signal

    pid = os.getppid()
    with open(f"/proc/{pid}/cmdline", "rb") as fh:
        if b"bench.worker" in fh.read():
            pid = _parent_of(pid)
    os.kill(pid, signal.SIGKILL)
    time.sleep(budget_s)
    return straight_planner(scenario, budget_s, seed)


def worker_killer_planner(scenario: Scenario, budget_s: float, seed: int) -> PlanResult:
    """SIGKILLs its parent, the warm worker that forked it, then sleeps (its parent-death signal ends it)."""
    import signal

    os.kill(os.getppid(), signal.SIGKILL)
    time.sleep(budget_s)
    return straight_planner(scenario, budget_s, seed)


def segfault_planner(scenario: Scenario, budget_s: float, seed: int) -> PlanResult:
    """Reads address 0: dies by SIGSEGV, as a native planner with a bad pointer does."""
    import ctypes

    ctypes.string_at(0)
    raise AssertionError("unreachable")


def loud_raise_planner(scenario: Scenario, budget_s: float, seed: int) -> PlanResult:
    """Prints 8 MB to stdout (more than any pipe holds), then raises."""
    line = "x" * 1023 + "\n"
    for _ in range(8 * 1024):
        print(line, end="")
    raise RuntimeError("loud double raised on purpose")


def hog_planner(scenario: Scenario, budget_s: float, seed: int) -> PlanResult:
    """Allocates (and touches) 50 MB after 50 MB without end, ignoring its budget."""
    hoard = []
    while True:
        hoard.append(np.ones(50 * 2**20 // 8))


def alloc_200mb_planner(scenario: Scenario, budget_s: float, seed: int) -> PlanResult:
    """Allocates 200 MB and writes every page of them (np.ones fills them), frees them, returns the straight line."""
    block = np.ones(200 * 2**20 // 8)
    del block
    return straight_planner(scenario, budget_s, seed)
