"""The benchmark runner: one planner run per fresh worker process, under the fairness rules of DESIGN.md.

* Each run is a new ``python -m bench.runner worker`` process (OMPL's RNG is process-global and
  seeded once), started with BLAS/OpenMP threads = 1, pinned to its own core, in its own session
  so a terminal Ctrl-C reaches only the runner, and with a parent-death signal so it never
  outlives a killed runner.  At most ``jobs`` run at once.
* The order of runs is shuffled with a fixed seed so that machine drift hits all planners alike.
* A run exceeding ``budget * (1 + grace_frac) + grace`` of wall time is killed (``status: timeout``); a worker that
  dies (signal, OOM kill, interpreter failure) is recorded as ``crash`` and an exception in the
  planner as ``error``, with a message; the benchmark goes on.
* The worker times the planning call (wall, cpu), reads its peak RSS, then judges the result
  with the shared judge (:mod:`bench.metrics`) and hands the row back through a JSON file.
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

from scenarios.io import dumps_json
from scenarios.status import FAILED_STATUSES

ROOT = Path(__file__).resolve().parents[1]  # repository root, put on the workers' PYTHONPATH (tests.planner_doubles)
RUNS_FILE = "runs.jsonl"
THREAD_ENV = {name: "1" for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                                      "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS")}
REASON_CHARS = 400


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


def run_key(scenario: str, planner: str, seed: int, budget_s: float) -> tuple[str, str, int, float]:
    return (str(scenario), str(planner), int(seed), round(float(budget_s), 6))


def row_key(row: dict[str, Any]) -> tuple[str, str, int, float]:
    return run_key(row["scenario"], row["planner"], row["seed"], row["budget_s"])


@dataclass
class RunnerOptions:
    """How runs are executed.  The hard wall-clock limit of a run is ``budget_s * (1 + grace_frac) + grace_s``."""

    jobs: int = 2  # workers at once
    grace_s: float = 5.0  # covers interpreter start-up, imports and the judge after planning
    grace_frac: float = 0.2  # OMPL overshoots its budget a little on big problems
    shuffle_seed: int = 0
    pin: bool = True  # pin each worker to its own core
    progress: bool | None = None  # tqdm bar; None = only when stderr is a terminal
    save_paths: bool = True  # write DIR/paths/<scenario>/<planner>-s<seed>.json for every returned path
    poll_s: float = 0.02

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


def archive_path(path: str | os.PathLike) -> Path:
    """The compressed archive beside a runs.jsonl (``runs.jsonl.gz``), written by :func:`archive_runs`."""
    return Path(path).with_name(Path(path).name + ".gz")


def has_runs(path: str | os.PathLike) -> bool:
    """A runs.jsonl or its archive exists."""
    return Path(path).exists() or archive_path(path).exists()


def load_runs(path: str | os.PathLike, skipped: list[int] | None = None) -> list[dict[str, Any]]:
    """Rows of a runs.jsonl and of its archive (``runs.jsonl.gz``, read first), first occurrence of each key kept.

    A line that is not a run row is skipped, and its number (from 1, in its own file) appended to
    ``skipped``: a killed writer tears its last line, and after ``--resume`` that line sits among
    the others."""
    import gzip

    rows: list[dict[str, Any]] = []
    seen: set = set()
    for p, opener in ((archive_path(path), gzip.open), (Path(path), open)):
        if not p.exists():
            continue
        with opener(p, "rt", encoding="utf-8") as fh:
            for number, line in enumerate(fh, 1):
                line = line.strip()
                if not line:
                    continue
                try:
                    row = json.loads(line)
                    key = row_key(row)
                except (json.JSONDecodeError, KeyError, TypeError, ValueError):
                    if skipped is not None:
                        skipped.append(number)
                    continue
                if key not in seen:
                    seen.add(key)
                    rows.append(row)
    return rows


def archive_runs(path: str | os.PathLike) -> int:
    """Move every row of a runs.jsonl into its archive ``runs.jsonl.gz`` (merged with the archive's
    rows, one per key, written to a temporary file and renamed), then remove the runs.jsonl; returns
    the rows archived.  A results folder kept in git stays small this way, and every command reads
    the archive as it reads runs.jsonl (``--resume`` appends new runs to a fresh runs.jsonl)."""
    import gzip

    rows = load_runs(path)
    target = archive_path(path)
    tmp = target.with_name(target.name + ".tmp")
    with tmp.open("wb") as raw, gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as gz:
        gz.write("".join(dumps_json(r) + "\n" for r in rows).encode("utf-8"))  # no name, no time: same rows, same bytes
    os.replace(tmp, target)
    Path(path).unlink(missing_ok=True)
    return len(rows)


class RunLog:
    """Append-only ``runs.jsonl``: one JSON object per line, fsynced per run, never a duplicate key."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.keys = {row_key(r) for r in load_runs(self.path)}
        self._fh = self.path.open("a", encoding="utf-8")
        if self.path.stat().st_size:
            with self.path.open("rb") as fh:
                fh.seek(-1, os.SEEK_END)
                if fh.read(1) != b"\n":  # a torn line from a killed run: end it so the next row parses
                    self._fh.write("\n")

    def append(self, row: dict[str, Any]) -> bool:
        key = row_key(row)
        if key in self.keys:
            return False
        self._fh.write(dumps_json(row) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.keys.add(key)
        return True

    def close(self) -> None:
        self._fh.close()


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


@dataclass
class _Running:
    job: Job
    proc: subprocess.Popen
    slot: int
    core: int | None
    started: float
    deadline: float
    job_path: Path
    result_path: Path
    log_path: Path
    log_fh: Any


def _signal_name(rc: int) -> str:
    try:
        return signal.Signals(-rc).name
    except ValueError:
        return f"signal {-rc}"


def _log_tail(path: Path, lines: int = 4) -> str:
    """What a dead worker said last: faulthandler's fatal error and innermost frame, else the last lines."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return ""
    all_lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
    for i, ln in enumerate(all_lines):
        if ln.startswith("Fatal Python error"):
            frame = next((f for f in all_lines[i + 1:] if f.startswith("File ")), "")
            return f"{ln} at {frame}"[:REASON_CHARS] if frame else ln[:REASON_CHARS]
    keep = [ln for ln in all_lines if not ln.startswith("Extension modules:")]
    return " | ".join(keep[-lines:])[-REASON_CHARS:]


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
    previous_term = signal.getsignal(signal.SIGTERM)
    if _is_main_thread():
        signal.signal(signal.SIGTERM, _raise_interrupt)
    counter = 0
    try:
        while todo or running:
            while todo and free:
                job = todo.pop(0)
                slot = free.pop(0)
                core = cores[slot % len(cores)] if opts.pin and cores else None
                counter += 1
                running.append(_start(job, slot, core, tmp, counter, env, opts))
            still: list[_Running] = []
            for r in running:
                rc = r.proc.poll()
                if rc is None and time.monotonic() < r.deadline:
                    still.append(r)
                    continue
                row = _finish(r, rc, opts)
                record_row(out, log, row, stats, opts, on_row, bar)
                free.append(r.slot)
                _cleanup(r)
            running = still
            free.sort()
            if running:
                time.sleep(opts.poll_s)
    except KeyboardInterrupt:
        stats.interrupted = True
    finally:
        for r in running:  # unfinished runs are dropped, never recorded half-done
            _kill(r)
            _cleanup(r)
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


def run_one(job: Job, core: int | None, opts: RunnerOptions, tmp_dir: str | os.PathLike) -> dict[str, Any]:
    """One run from start to row, blocking: a fresh worker process pinned to ``core`` (None: not pinned),
    killed at the hard limit; its row still carries ``path_waypoints`` for :func:`record_row`.

    Exactly what :func:`run_benchmark` does for each of its runs, one at a time; the cluster runner
    calls it on a Dask worker.  ``tmp_dir`` holds the run's job, result and log files while it runs.
    """
    r = _start(job, 0, core, Path(tmp_dir), 0, worker_env(), opts)
    rc = None
    try:
        rc = r.proc.wait(timeout=max(0.0, r.deadline - time.monotonic()))
    except subprocess.TimeoutExpired:
        pass
    except BaseException:  # interrupted while waiting: never leave the run behind
        _kill(r)
        _cleanup(r)
        raise
    try:
        return _finish(r, rc, opts)
    finally:
        _cleanup(r)


def _finish(r: _Running, rc: int | None, opts: RunnerOptions) -> dict[str, Any]:
    """The row of a run that exited with status ``rc``, or (``rc is None``) that ran past its hard limit and
    is killed now."""
    now = time.monotonic()
    if rc is None:  # hung: kill its whole session
        _kill(r)
        row = _failure(r.job, "timeout", f"killed after the hard limit of {opts.hard_limit(r.job.budget_s):.1f} s",
                       now - r.started)
    else:
        r.log_fh.close()
        row = _collect(r, rc, now)
    row.update(core=r.core, worker_wall_s=round(now - r.started, 4), finished_at=time.time(), **host_fields())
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


def _start(job: Job, slot: int, core: int | None, tmp: Path, n: int, env: dict, opts: RunnerOptions) -> _Running:
    job_path = tmp / f"job{n}.json"
    result_path = tmp / f"result{n}.json"
    log_path = tmp / f"log{n}.txt"
    job_path.write_text(json.dumps({**asdict(job), "core": core, "parent_pid": os.getpid()}), encoding="utf-8")
    log_fh = log_path.open("wb")
    proc = subprocess.Popen([sys.executable, "-m", "bench.runner", "worker", str(job_path), str(result_path)],
                            env=env, stdin=subprocess.DEVNULL, stdout=log_fh, stderr=subprocess.STDOUT,
                            start_new_session=True)
    now = time.monotonic()
    return _Running(job, proc, slot, core, now, now + opts.hard_limit(job.budget_s), job_path, result_path, log_path,
                    log_fh)


def _kill(r: _Running) -> None:
    try:
        os.killpg(r.proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    try:
        r.proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        pass
    if not r.log_fh.closed:
        r.log_fh.close()


def _cleanup(r: _Running) -> None:
    for p in (r.job_path, r.result_path, r.log_path):
        try:
            p.unlink()
        except FileNotFoundError:
            pass


def _failure(job: Job, status: str, reason: str, time_s: float | None) -> dict[str, Any]:
    from bench.metrics import failure_row

    return failure_row(job.scenario, job.planner, job.seed, job.budget_s, status, reason, time_s)


def _collect(r: _Running, rc: int, now: float) -> dict[str, Any]:
    """The row a finished worker left behind, or a ``crash`` row saying how it died."""
    if rc == 0 and r.result_path.exists():
        try:
            row = json.loads(r.result_path.read_text(encoding="utf-8"))
            if row_key(row) == r.job.key:
                return row
        except (json.JSONDecodeError, KeyError, TypeError, ValueError, OSError):
            pass
        return _failure(r.job, "crash", "worker wrote no readable result", now - r.started)
    how = f"worker killed by {_signal_name(rc)}" if rc < 0 else f"worker exited with status {rc}"
    tail = _log_tail(r.log_path)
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


# ----------------------------------------------------------------------------- worker side


def _die_with_parent(parent_pid: int) -> None:
    """Ask Linux to SIGKILL this worker when the runner dies (no orphaned planners after ``kill -9``)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent_pid:  # the runner died before prctl took effect
        os._exit(1)


def worker_main(job_path: str, result_path: str) -> int:
    job = json.loads(Path(job_path).read_text(encoding="utf-8"))
    _die_with_parent(int(job["parent_pid"]))
    if job.get("core") is not None and hasattr(os, "sched_setaffinity"):
        try:  # before numpy/OMPL start any thread
            os.sched_setaffinity(0, {int(job["core"])})
        except OSError:
            pass
    import faulthandler

    faulthandler.enable()  # a segfault leaves a Python traceback in the run's log
    import resource

    import scenarios
    from bench.metrics import failure_row, measure

    name, planner_name, seed, budget = job["scenario"], job["planner"], int(job["seed"]), float(job["budget_s"])
    row: dict[str, Any]
    try:
        scenario = scenarios.load(job["scenario_file"])
        planner = scenarios.get_planner(planner_name)
    except Exception as exc:  # noqa: BLE001 - any failure to set up is this run's error, not the benchmark's
        row = failure_row(name, planner_name, seed, budget, "error", f"setup: {type(exc).__name__}: {exc}")
    else:
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            result = planner(scenario, budget, seed)
        except Exception as exc:  # noqa: BLE001 - includes MemoryError
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            reason = f"{type(exc).__name__}: {exc}"[:REASON_CHARS]
            row = failure_row(name, planner_name, seed, budget, "error", reason, wall)
            row.update(cpu_s=cpu, peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
        else:
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux
            try:
                row = measure(scenario, planner_name, seed, budget, result, wall, cpu, rss_mb)
            except Exception as exc:  # noqa: BLE001 - a result the judge cannot read is the planner's error
                reason = f"metrics: {type(exc).__name__}: {exc}"
                row = failure_row(name, planner_name, seed, budget, "error", reason, wall)
            else:
                import numpy as np

                W = np.asarray(result.waypoints, dtype=float)
                if W.ndim == 2 and len(W):
                    row["path_waypoints"] = W.tolist()
    try:
        row["affinity"] = sorted(os.sched_getaffinity(0))
    except AttributeError:
        pass
    scenarios.atomic_write_text(result_path, dumps_json(row))
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "worker":
        sys.exit(worker_main(sys.argv[2], sys.argv[3]))
    print("usage: python -m bench.runner worker JOB.json RESULT.json (started by `wsplan bench`)", file=sys.stderr)
    sys.exit(2)
