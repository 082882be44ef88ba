"""The benchmark runner: each planner run in a process of its own, under the fairness rules of DESIGN.md.

* Isolation (``RunnerOptions.isolation``): with ``fork`` (the default where ``os.fork`` exists) each
  of the ``jobs`` slots has a warm worker (:mod:`bench.worker`), started once, pinned to the slot's
  core, that has imported every planner of the benchmark; each run is a fresh fork of it that runs
  one plan.  With ``spawn`` each run is a new ``python -m bench.runner worker`` interpreter.
  Either way a run's process seeds OMPL's process-global RNG before any planner exists in it,
  runs with BLAS/OpenMP threads = 1, pinned to its core, apart from the terminal's Ctrl-C (a
  session or process group of its own), and dies with its parent.  At most ``jobs`` run at once.
* The order of runs is shuffled with a fixed seed so that machine drift hits all planners alike.
* A run exceeding ``budget * (1 + grace_frac) + grace`` of wall time is killed (``status: timeout``); a
  run whose resident set exceeds ``memory_limit_mb`` is killed (``out_of_memory``); a run whose
  process dies (signal, interpreter failure) is recorded as ``crash`` and an exception in the planner
  as ``error``, with a message; the benchmark goes on.  A warm worker that dies is replaced: the
  run it held is recorded once (``crash``), and a run it had not yet started goes to its successor.
* The memory limit is a watchdog: the runner reads the run's ``VmRSS`` (``/proc/PID/status``) at
  every poll (``poll_s``) and kills it above the limit.  Not RLIMIT_AS: it limits reserved address
  space, not memory used (a thread's malloc arena reserves 64 MB or more that it may never touch),
  and a run that hits it fails inside the planner (MemoryError, ``std::bad_alloc``, an abort) as an
  error or crash the planner may even catch, where the watchdog knows why it stopped the run.
  The price: a run may overshoot the limit by what it allocates in one poll interval.
* The run's process times the planning call (wall, cpu), reads its memory, judges the result with
  the shared judge (:mod:`bench.metrics`) and hands the row back through a JSON file.
* Every finished run is appended to ``runs.jsonl`` at once (flush + fsync); a run whose key
  (scenario, planner, seed, budget) is already there is never run or written again (resume).
* Each row records the ``host`` it ran on and its ``host_class`` (the CPU model): times are only
  comparable within one host class.
* :func:`run_one` is one run from start to row; :mod:`bench.cluster` runs it as a Dask task on
  other machines, and both runners record rows through the same bookkeeping.
"""

from __future__ import annotations

import json
import os
import platform
import random
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Iterable

from scenarios.status import FAILED_STATUSES

# the run log's names, imported from here by the rest of bench and by users of bench.runner
from .runs_file import RUNS_FILE, RunLog, archive_path, archive_runs, has_runs, load_runs, row_key, run_key  # noqa: F401
from .worker import (
    DEFAULT_ISOLATION,
    WORKER_DIED,
    ForkRun,
    WarmWorker,
    kill_group,
    log_tail,
    signal_name,
    spawn_main,
    status_kb,
)

ROOT = Path(__file__).resolve().parents[1]  # repository root, put on the workers' PYTHONPATH (tests.planner_doubles)
THREAD_ENV = {name: "1" for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                                      "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")}


@dataclass(frozen=True)
class Job:
    """One run: a planner on a scenario with a seed and a time budget."""

    scenario: str
    scenario_file: str
    planner: str
    seed: int
    budget_s: float

    @property
    def key(self) -> tuple[str, str, int, float]:
        return run_key(self.scenario, self.planner, self.seed, self.budget_s)


@dataclass
class RunnerOptions:
    """How runs are executed.  The hard wall-clock limit of a run is ``budget_s * (1 + grace_frac) + grace_s``."""

    jobs: int = 2  # runs at once
    grace_s: float = 5.0  # seconds; covers a fresh interpreter's start-up and imports, and the judge after planning
    grace_frac: float = 0.2  # OMPL overshoots its budget a little on big problems
    shuffle_seed: int = 0
    pin: bool = True  # pin each worker to its own core
    progress: bool | None = None  # tqdm bar; None = only when stderr is a terminal
    save_paths: bool = True  # write DIR/paths/<scenario>/<planner>-s<seed>.json for every returned path
    poll_s: float = 0.02  # seconds between checks of the running runs' limits
    isolation: str = DEFAULT_ISOLATION  # "fork": forks of warm workers; "spawn": a fresh interpreter per run
    memory_limit_mb: float | None = 4096.0  # MB resident above which a run is killed (out_of_memory); None: no limit

    def hard_limit(self, budget_s: float) -> float:
        return budget_s * (1.0 + self.grace_frac) + self.grace_s


@dataclass
class RunStats:
    total: int = 0  # runs asked for
    skipped: int = 0  # already in runs.jsonl
    finished: int = 0  # finished and recorded now
    failed: int = 0  # of those, status in FAILED_STATUSES
    interrupted: bool = False
    cores: list[int] = field(default_factory=list)
    lost: list[str] = field(default_factory=list)  # cluster runs whose workers kept dying: not recorded


# ----------------------------------------------------------------------------- runs.jsonl


# ----------------------------------------------------------------------------- parent side


def shuffled(jobs: Iterable[Job], seed: int) -> list[Job]:
    """A canonical sort then a seeded shuffle: the same order for the same job set, whatever the input order."""
    order = sorted(jobs, key=lambda j: (j.scenario, j.planner, j.seed, j.budget_s))
    random.Random(seed).shuffle(order)
    return order


def available_cores() -> list[int]:
    try:
        return sorted(os.sched_getaffinity(0))
    except AttributeError:  # not Linux: no pinning
        return list(range(os.cpu_count() or 1))


def cpu_model() -> str:
    """The CPU model name of this machine (``/proc/cpuinfo``), the host class of its runs."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


@lru_cache(maxsize=1)
def host_fields() -> dict[str, str]:
    """What every row records about the machine it ran on."""
    return {"host": socket.gethostname(), "host_class": cpu_model()}


def worker_env() -> dict[str, str]:
    env = dict(os.environ)
    env.update(THREAD_ENV)
    env["MPLBACKEND"] = "Agg"
    env["PYTHONHASHSEED"] = "0"
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    return env


RETRY = "retry"  # _check: the run's warm worker died before it started the run, which may go to another worker


@dataclass
class _Running:
    """One run in flight: its process (a fresh interpreter, or a warm worker's child), its limits and files."""

    job: Job
    slot: int
    core: int | None
    started: float
    deadline: float
    result_path: Path
    log_path: Path
    handle: Any  # _SpawnRun or bench.worker.ForkRun: .pid, .poll(), .kill()


class _SpawnRun:
    """A run in a fresh ``python -m bench.runner worker`` interpreter, in a session of its own."""

    def __init__(self, job: Job, core: int | None, job_path: Path, result_path: Path, log_path: Path, env: dict):
        job_path.write_text(json.dumps({**asdict(job), "core": core, "parent_pid": os.getpid()}), encoding="utf-8")
        self.job_path = job_path
        with log_path.open("wb") as log:
            self.proc = subprocess.Popen([sys.executable, "-m", "bench.runner", "worker", str(job_path),
                                          str(result_path)], env=env, stdin=subprocess.DEVNULL, stdout=log,
                                         stderr=subprocess.STDOUT, start_new_session=True)
        self.pid = self.proc.pid

    def poll(self) -> int | None:
        return self.proc.poll()

    def kill(self) -> None:
        kill_group(self.proc.pid)
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass


class _Workers:
    """The warm workers of ``--isolation fork``, one per slot (pinned to the slot's core), replaced when one dies.

    A worker that dies before it was ever ready is a start-up failure; after ``MAX_START_FAILURES`` of
    them in a row the benchmark stops (:class:`WorkerStartError`): the environment is broken, not a run.
    """

    MAX_START_FAILURES = 3

    def __init__(self, planners: list[str], env: dict[str, str], tmp: Path):
        self.planners, self.env, self.tmp = planners, env, tmp
        self.by_slot: dict[int, WarmWorker] = {}
        self.start_failures = 0
        self.started = 0

    def ready(self, slot: int, core: int | None) -> WarmWorker | None:
        """The slot's worker if it is ready for a run; a dead one is replaced (and None returned meanwhile)."""
        w = self.by_slot.get(slot)
        if w is not None:
            w.read()
            if w.alive():
                if w.ready:
                    self.start_failures = 0
                return w if w.ready else None
            self.start_failures += not w.ready
            if self.start_failures >= self.MAX_START_FAILURES:
                raise WorkerStartError(f"warm workers fail to start ({w.death()}); --isolation spawn runs without them")
            w.close()
        self.started += 1
        self.by_slot[slot] = WarmWorker(core, self.planners, self.env, self.tmp / f"worker{self.started}.log")
        return None

    def fds(self) -> list[int]:
        return [w.fileno() for w in self.by_slot.values() if not w.eof]

    def close(self) -> None:
        for w in self.by_slot.values():
            w.close()
        self.by_slot.clear()


class WorkerStartError(RuntimeError):
    """Warm workers die before they are ready, again and again (a broken installation, a planner module that
    kills its importer): the benchmark cannot go on with ``--isolation fork``."""


def run_benchmark(jobs: list[Job], out_dir: str | os.PathLike, options: RunnerOptions | None = None,
                  on_row: Callable[[dict[str, Any]], None] | None = None) -> RunStats:
    """Run every job not yet in ``out_dir/runs.jsonl``; returns counts.  Ctrl-C / SIGTERM stop cleanly."""
    opts = options or RunnerOptions()
    out = Path(out_dir)
    log, todo, stats = open_log(jobs, out, opts)
    cores = available_cores()
    stats.cores = cores
    n_slots = max(1, int(opts.jobs))
    free = list(range(n_slots))
    running: list[_Running] = []
    env = worker_env()
    bar = _progress(len(todo), opts.progress)
    tmp = Path(tempfile.mkdtemp(prefix="wsplan-bench-"))
    workers = _Workers(sorted({j.planner for j in todo}), env, tmp) if opts.isolation == "fork" else None
    retried: set = set()  # runs whose warm worker died before starting them: one more try each
    previous_term = signal.getsignal(signal.SIGTERM)
    if _is_main_thread():
        signal.signal(signal.SIGTERM, _raise_interrupt)
    counter = 0
    try:
        while todo or running:
            for slot in list(free) if todo else []:
                core = cores[slot % len(cores)] if opts.pin and cores else None
                worker = workers.ready(slot, core) if workers else None
                if workers and worker is None:
                    continue
                counter += 1
                free.remove(slot)
                running.append(_start(todo.pop(0), slot, core, tmp, counter, env, opts, worker))
                if not todo:
                    break
            still: list[_Running] = []
            for r in running:
                row = _check(r, opts)
                if row is None:
                    still.append(r)
                    continue
                free.append(r.slot)
                _cleanup(r)
                if row is RETRY and r.job.key not in retried:
                    retried.add(r.job.key)
                    todo.insert(0, r.job)
                    continue
                record_row(out, log, _never_started(r) if row is RETRY else row, stats, opts, on_row, bar)
            running = still
            free.sort()
            if running or todo:
                _wait(workers.fds() if workers else [], opts.poll_s)
    except KeyboardInterrupt:
        stats.interrupted = True
    finally:
        for r in running:  # unfinished runs are dropped, never recorded half-done
            r.handle.kill()
            _cleanup(r)
        if workers:
            workers.close()
        if _is_main_thread():
            signal.signal(signal.SIGTERM, previous_term)
        log.close()
        if bar is not None:
            bar.close()
        shutil.rmtree(tmp, ignore_errors=True)
    return stats


def open_log(jobs: Iterable[Job], out: Path, opts: RunnerOptions) -> tuple[RunLog, list[Job], RunStats]:
    """Open ``out/runs.jsonl``; the jobs still to run, in the shuffled order; and the counts so far."""
    out.mkdir(parents=True, exist_ok=True)
    log = RunLog(out / RUNS_FILE)
    order = shuffled(jobs, opts.shuffle_seed)
    todo = [j for j in order if j.key not in log.keys]
    return log, todo, RunStats(total=len(order), skipped=len(order) - len(todo))


def record_row(out: Path, log: RunLog, row: dict[str, Any], stats: RunStats, opts: RunnerOptions,
               on_row: Callable[[dict[str, Any]], None] | None, bar) -> bool:
    """Save a finished run's path, append its row (once per key), count it; False if its key was already there."""
    _save_path(out, row, opts.save_paths)
    row.pop("path_waypoints", None)
    if bar is not None:
        bar.update(1)
    if not log.append(row):
        return False
    stats.finished += 1
    stats.failed += row["status"] in FAILED_STATUSES
    if on_row:
        on_row(row)
    if bar is not None:
        bar.set_postfix(failed=stats.failed, refresh=False)
    return True


_WARM: dict[str, Any] = {}  # this process's warm worker for run_one (a Dask worker's), kept from one task to the next


def run_one(job: Job, core: int | None, opts: RunnerOptions, tmp_dir: str | os.PathLike,
            planners: Iterable[str] = ()) -> dict[str, Any]:
    """One run from start to row, blocking, on a process pinned to ``core`` (None: not pinned), killed at
    the hard limit and at the memory limit; its row still carries ``path_waypoints`` for :func:`record_row`.

    Exactly what :func:`run_benchmark` does for each of its runs, one at a time; the cluster runner
    calls it on a Dask worker.  With ``--isolation fork`` the run is a child of this process's warm
    worker, started at the first call (importing ``planners``) and reused by the next ones.
    ``tmp_dir`` holds the run's files while it runs.
    """
    for attempt in (1, 2):  # a warm worker that dies before starting the run: once more on a fresh one
        worker = _warm_worker(list(planners)) if opts.isolation == "fork" else None
        r = _start(job, 0, core, Path(tmp_dir), attempt, worker_env(), opts, worker)
        try:
            while (row := _check(r, opts)) is None:
                _wait([worker.fileno()] if worker else [], opts.poll_s)
        except BaseException:  # interrupted while waiting: never leave the run behind
            r.handle.kill()
            raise
        finally:
            _cleanup(r)
        if row is not RETRY:
            return row
    return _never_started(r)


def _warm_worker(planners: list[str]) -> WarmWorker:
    """This process's warm worker, started (and waited for) if there is none or it died."""
    w = _WARM.get("worker")
    if w is not None and w.alive():
        return w
    if w is not None:
        w.close()
    if "dir" not in _WARM:
        import atexit

        _WARM["dir"] = Path(tempfile.mkdtemp(prefix="wsplan-worker-"))
        atexit.register(_close_warm_worker)
    for attempt in range(_Workers.MAX_START_FAILURES):
        w = _WARM["worker"] = WarmWorker(None, planners, worker_env(), _WARM["dir"] / f"worker{attempt}.log")
        if w.wait_ready():
            return w
        death = w.death()
        w.close()
    raise WorkerStartError(f"warm workers fail to start ({death}); --isolation spawn runs without them")


def _close_warm_worker() -> None:
    if _WARM.get("worker") is not None:
        _WARM.pop("worker").close()
    shutil.rmtree(_WARM.pop("dir", ""), ignore_errors=True)


def _wait(fds: list[int], timeout_s: float) -> None:
    """Sleep ``timeout_s``, or less if a warm worker has something to say (or died)."""
    import select

    select.select(fds, [], [], timeout_s)


def _start(job: Job, slot: int, core: int | None, tmp: Path, n: int, env: dict, opts: RunnerOptions,
           worker: WarmWorker | None) -> _Running:
    """Start a run: a fresh interpreter, or (``worker`` given) a job sent to a ready warm worker."""
    result_path, log_path = tmp / f"result{n}.json", tmp / f"log{n}.txt"
    if worker is None:
        handle: Any = _SpawnRun(job, core, tmp / f"job{n}.json", result_path, log_path, env)
    else:
        handle = ForkRun(worker, asdict(job), core, result_path, log_path)
    now = time.monotonic()
    return _Running(job, slot, core, now, now + opts.hard_limit(job.budget_s), result_path, log_path, handle)


def _check(r: _Running, opts: RunnerOptions) -> dict[str, Any] | str | None:
    """The row of a run that ended or is stopped now: killed past its hard limit (``timeout``) or above the
    memory limit (``out_of_memory``); None while it runs within both; :data:`RETRY` if its warm worker
    died before starting it."""
    rc = r.handle.poll()
    now = time.monotonic()
    if rc is None:
        rss_mb = _rss_mb(r.handle.pid) if opts.memory_limit_mb else None
        if now >= r.deadline:
            r.handle.kill()
            row = _failure(r.job, "timeout", f"killed after the hard limit of {opts.hard_limit(r.job.budget_s):.1f} s",
                           now - r.started)
        elif rss_mb is not None and rss_mb > opts.memory_limit_mb:
            r.handle.kill()
            row = _failure(r.job, "out_of_memory", f"stopped at {rss_mb:.0f} MB resident, above the memory limit "
                           f"of {opts.memory_limit_mb:g} MB", now - r.started)
        else:
            return None
    elif rc == WORKER_DIED:
        if r.handle.pid is None:
            return RETRY
        if r.result_path.exists():  # the worker died after its child had finished
            row = _collect(r, 0, now)
        else:
            row = _failure(r.job, "crash", f"{r.handle.worker.death()} during the run", now - r.started)
    else:
        row = _collect(r, rc, now)
    row.update(core=r.core, worker_wall_s=round(now - r.started, 4), finished_at=time.time(), **host_fields())
    return row


def _rss_mb(pid: int | None) -> float | None:
    """The resident set of a running process, in MB (None: not started yet, gone, or no /proc)."""
    kb = status_kb("VmRSS", f"/proc/{pid}/status") if pid else None
    return None if kb is None else kb / 1024.0


def _never_started(r: _Running) -> dict[str, Any]:
    """The ``crash`` row of a run whose warm workers died twice before starting it."""
    row = _failure(r.job, "crash", f"{r.handle.worker.death()} before starting the run, twice", None)
    row.update(core=r.core, finished_at=time.time(), **host_fields())
    return row


def _is_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def _progress(total: int, wanted: bool | None):
    show = sys.stderr.isatty() if wanted is None else wanted
    if not show or total == 0:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="run", desc="bench", dynamic_ncols=True, file=sys.stderr)


def _cleanup(r: _Running) -> None:
    for p in (r.result_path, r.log_path, getattr(r.handle, "job_path", None)):
        if p is not None:
            p.unlink(missing_ok=True)


def _failure(job: Job, status: str, reason: str, time_s: float | None) -> dict[str, Any]:
    from bench.metrics import failure_row

    return failure_row(job.scenario, job.planner, job.seed, job.budget_s, status, reason, time_s)


def _collect(r: _Running, rc: int, now: float) -> dict[str, Any]:
    """The row a finished run left behind, or a ``crash`` row saying how its process died."""
    if rc == 0 and r.result_path.exists():
        try:
            row = json.loads(r.result_path.read_text(encoding="utf-8"))
            if row_key(row) == r.job.key:
                return row
        except (json.JSONDecodeError, KeyError, TypeError, ValueError, OSError):
            pass
        return _failure(r.job, "crash", "worker wrote no readable result", now - r.started)
    how = f"worker killed by {signal_name(rc)}" if rc < 0 else f"worker exited with status {rc}"
    tail = log_tail(r.log_path)
    return _failure(r.job, "crash", f"{how}: {tail}" if tail else how, now - r.started)


def _save_path(out: Path, row: dict[str, Any], enabled: bool) -> None:
    wp = row.get("path_waypoints")
    if not enabled or not wp:
        return
    from scenarios import PathFile, save_path

    rel = path_file_name(row)
    save_path(PathFile(row["scenario"], row["planner"], bool(row["solved"]), wp,
                       {"status": row["status"], "seed": row["seed"], "budget_s": row["budget_s"],
                        "quality": row.get("quality")}), out / rel)
    row["path_file"] = str(rel)


def path_file_name(row: dict[str, Any]) -> Path:
    budget = f"{float(row['budget_s']):g}"
    return Path("paths") / str(row["scenario"]) / f"{row['planner'].replace(':', '_')}-s{row['seed']}-b{budget}.json"


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "worker":
        sys.exit(spawn_main(sys.argv[2], sys.argv[3]))
    print("usage: python -m bench.runner worker JOB.json RESULT.json (started by `wsplan bench`)", file=sys.stderr)
    sys.exit(2)
