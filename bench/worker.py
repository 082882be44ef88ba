"""The process side of a benchmark run: one planning call measured and judged, in a process of its own.

Two ways to get that process (``--isolation``):

* ``spawn``: a fresh interpreter per run, ``python -m bench.runner worker JOB RESULT``
  (:func:`spawn_main`), which imports numpy, numba, OMPL and the planners before it can plan.
* ``fork`` (the default on Linux): a *warm worker*, ``python -m bench.worker`` (:func:`serve`),
  started once per core.  It pins itself to its core, imports every planner of the benchmark
  (``scenarios.get_planner``; wsplan's and the kernel's numba code is compiled or loaded from
  numba's cache at import) and then, for each run the runner sends it, forks a child that runs
  exactly that one plan.  The warm worker never creates a planner, so no OMPL RNG exists
  before a child seeds it (``RNG.setSeed`` takes effect only in a process with no RNG yet), and
  it forks only while it has a single thread (Python's and the kernel's count), so no lock
  held by another thread is copied into a child.  :func:`gc.freeze` after the imports keeps the
  collector of a child from writing to (and so copying) every page of the warm heap.

Either way the run's process does the same (:func:`run_planner`): load the scenario, look the
planner up, time the call (wall and CPU), read its memory, judge the result with
:func:`bench.metrics.measure` and write the row to a JSON file (temp file, then rename).
Memory: ``peak_rss_mb`` is the process's peak resident set (``ru_maxrss``), which includes the
imported libraries; ``rss_increase_mb`` is the call's own peak above the resident set at its
start: ``/proc/self/clear_refs`` (``5``) resets ``VmHWM`` to the current RSS just before the
call, and ``VmHWM`` after it less ``VmRSS`` before it is the increase (None where ``/proc`` has
no such files).

:class:`WarmWorker` and :class:`ForkRun` are the runner's view of a warm worker and of one run
on it.  The line protocol between them: the runner writes one JSON object per run on the
worker's stdin (``job``, ``core``, ``result`` and ``log`` paths); the worker writes ``ready``
once warm, then per run ``started PID`` (the child, leader of its own process group so the
runner can kill it and what it started) and ``exited RC`` (``RC`` as ``Popen.returncode``: the
exit status, or minus the signal that killed it).  The protocol has a descriptor of its own: the
worker points its stdout at its log, so a library that prints cannot corrupt it; a child points
its stdout and stderr at the run's log.  Each process dies with its parent (parent-death
signal): no child outlives a killed worker, no worker a killed runner.

Standard library only at import: a worker pins itself to its core before numpy starts.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Callable

REASON_CHARS = 400
ISOLATIONS = ("fork", "spawn")
DEFAULT_ISOLATION = "fork" if sys.platform.startswith("linux") else "spawn"  # fork needs /proc and prctl
READY = "ready"
WORKER_DIED = "worker died"  # ForkRun.poll: the warm worker is gone and its run never reported an exit
STATUS_FILE = "/proc/self/status"


# ----------------------------------------------------------------------------- in the run's process


def die_with_parent(parent_pid: int) -> None:
    """Ask Linux to SIGKILL this process when its parent dies (no orphaned planners after ``kill -9``)."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)


def pin(core: int | None) -> None:
    """Pin this process to ``core`` (None: leave it); done before numpy/OMPL could start a thread."""
    if core is not None and hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(0, {int(core)})
        except OSError:
            pass


def status_kb(field: str, path: str = STATUS_FILE) -> int | None:
    """A ``kB`` field of a ``/proc/<pid>/status`` file (``VmRSS``, ``VmHWM``); None if absent or unreadable."""
    try:
        with open(path, encoding="ascii") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    return None


def reset_peak_rss() -> bool:
    """Reset this process's ``VmHWM`` to its current resident set (``/proc/self/clear_refs``); False if unsupported."""
    try:
        with open("/proc/self/clear_refs", "w", encoding="ascii") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


def _max_rss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


def run_planner(job: dict[str, Any], planner: Callable | None = None) -> dict[str, Any]:
    """The row of one run (``job``: the fields of :class:`bench.runner.Job`): plan, measure, judge.

    ``planner`` is the job's planner function if the caller has looked it up already (a warm worker
    has); its ``path_waypoints`` carry the returned path to the runner, which saves it and drops them."""
    import scenarios
    import scenarios.kernel  # noqa: F401 - the judge's compiled kernel (finalize, in every call): loaded untimed
    from bench.metrics import failure_row, measure

    name, planner_name, seed, budget = job["scenario"], job["planner"], int(job["seed"]), float(job["budget_s"])
    try:
        scenario = scenarios.load(job["scenario_file"])
        planner = planner or scenarios.get_planner(planner_name)
    except Exception as exc:  # noqa: BLE001 - any failure to set up is this run's error, not the benchmark's
        return failure_row(name, planner_name, seed, budget, "error", f"setup: {type(exc).__name__}: {exc}")
    peak_before = _max_rss_mb()  # clearing VmHWM also lowers ru_maxrss: keep the process's peak so far
    rss_before = status_kb("VmRSS") if reset_peak_rss() else None
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        result = planner(scenario, budget, seed)
    except Exception as exc:  # noqa: BLE001 - includes MemoryError
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        row = failure_row(name, planner_name, seed, budget, "error", f"{type(exc).__name__}: {exc}"[:REASON_CHARS],
                          wall)
        row.update(cpu_s=cpu, **_memory(peak_before, rss_before))
        return row
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    memory = _memory(peak_before, rss_before)
    try:
        row = measure(scenario, planner_name, seed, budget, result, wall, cpu, memory["peak_rss_mb"],
                      memory["rss_increase_mb"])
    except Exception as exc:  # noqa: BLE001 - a result the judge cannot read is the planner's error
        return failure_row(name, planner_name, seed, budget, "error", f"metrics: {type(exc).__name__}: {exc}", wall)
    import numpy as np

    W = np.asarray(result.waypoints, dtype=float)
    if W.ndim == 2 and len(W):
        row["path_waypoints"] = W.tolist()
    return row


def _memory(peak_before: float, rss_before: int | None) -> dict[str, float | None]:
    """``peak_rss_mb`` and ``rss_increase_mb`` of a call that started with ``rss_before`` kB resident."""
    hwm = status_kb("VmHWM") if rss_before is not None else None
    return {"peak_rss_mb": max(peak_before, _max_rss_mb()),
            "rss_increase_mb": None if hwm is None else max(0, hwm - rss_before) / 1024.0}


def write_row(path: str | os.PathLike, row: dict[str, Any]) -> None:
    """The run's row, with the cores it was allowed to run on, as JSON (temp file, then rename).

    Not fsynced: the runner reads it once this process has exited, and fsyncs the row it records."""
    from scenarios.io import dumps_json

    try:
        row["affinity"] = sorted(os.sched_getaffinity(0))
    except AttributeError:
        pass
    tmp = Path(f"{path}.tmp")
    tmp.write_text(dumps_json(row), encoding="utf-8")
    os.replace(tmp, path)


def spawn_main(job_path: str, result_path: str) -> int:
    """``--isolation spawn``: this fresh interpreter runs the one job of ``job_path``."""
    job = json.loads(Path(job_path).read_text(encoding="utf-8"))
    die_with_parent(int(job["parent_pid"]))
    pin(job.get("core"))
    import faulthandler

    faulthandler.enable()  # a segfault leaves a Python traceback in the run's log
    write_row(result_path, run_planner(job))
    return 0


# ----------------------------------------------------------------------------- the warm worker


def thread_count() -> int:
    """Threads of this process: the kernel's count (``/proc/self/task``: native threads too), else Python's."""
    try:
        return max(len(os.listdir("/proc/self/task")), threading.active_count())
    except OSError:
        return threading.active_count()


_LOADED: dict[str, Callable] = {}  # the warm worker's planners by name, looked up once (a lookup reads metadata)


def warm(planners: list[str]) -> None:
    """Look each planner up and so import its module (compiling or loading its numba code); a planner
    that fails to load is left to the run, which records the error."""
    import scenarios

    for name in planners:
        if name not in _LOADED:
            try:
                _LOADED[name] = scenarios.get_planner(name)
            except Exception:  # noqa: BLE001 - the run's own setup reports it
                pass


def warm_judge() -> None:
    """Judge one small path, so that the judge's compiled code (the collision kernel, the
    certification, the lower bound) is loaded once in the warm worker instead of in every run
    forked from it.  No planner runs: OMPL's RNG and the planners' own state stay untouched."""
    import numpy as np

    from scenarios import Robot, Scenario, World, lower_bound, sweep_length, validate_path

    box = np.array([[1.8, 1.4], [2.2, 1.4], [2.2, 1.8], [1.8, 1.8]])
    scenario = Scenario("warm-up", (0, 0, 4, 2), [box], Robot((0.5, 0.5), 0.2), np.r_[0.5, 0.6, 0, 0],
                        np.r_[2.5, 0.6, 0, 0])
    world = World(scenario)
    path = np.array([scenario.start, scenario.goal])
    validate_path(scenario, path, world)
    sweep_length(scenario, path, world)
    lower_bound(scenario)


def prepare(job: dict[str, Any]) -> None:
    """Compute the job's scenario's lower bound in the warm worker, once per scenario, for the
    runs forked from it; a scenario that fails to load is left to the run, which records it."""
    try:
        import scenarios
        from bench.metrics import scenario_lower_bound

        scenario_lower_bound(scenarios.load(job["scenario_file"]))
    except Exception:  # noqa: BLE001 - the run's own setup reports it
        pass


def serve(parent_pid: int, core: int | None, planners: list[str]) -> int:
    """The warm worker's loop: warm up, say ``ready``, then fork one child per job line until stdin ends."""
    die_with_parent(parent_pid)
    pin(core)
    proto = os.dup(1)  # the protocol keeps the pipe; whatever a library prints goes to the worker's log
    os.dup2(2, 1)
    import faulthandler
    import gc

    faulthandler.enable()  # to the worker's log; a child's goes to its run's log (fd 2 is redirected)
    import bench.metrics  # noqa: F401 - the judge and numpy, for every child
    import scenarios.kernel  # noqa: F401 - the judge's compiled kernel

    warm(planners)
    try:
        warm_judge()
    except Exception:  # noqa: BLE001 - a warm-up only saves time; each run judges on its own
        pass
    gc.collect()
    gc.freeze()
    os.write(proto, (READY + "\n").encode())
    for line in sys.stdin.buffer:
        msg = json.loads(line)
        warm([msg["job"]["planner"]])  # a planner the start-up list lacked (a cluster task's)
        prepare(msg["job"])
        threads = thread_count()
        if threads != 1:
            print(f"bench.worker: {threads} threads alive, cannot fork a run safely (use --isolation spawn)",
                  file=sys.stderr, flush=True)
            return 3
        pid = os.fork()
        if pid == 0:
            _child(msg, proto)
        try:
            os.setpgid(pid, pid)  # also done by the child: the group exists before the runner hears of it
        except OSError:
            pass
        os.write(proto, f"started {pid}\n".encode())
        _, status = os.waitpid(pid, 0)
        os.write(proto, f"exited {os.waitstatus_to_exitcode(status)}\n".encode())
    return 0


def _child(msg: dict[str, Any], proto: int) -> None:
    """A forked child: its own process group, the run's log as stdout and stderr, one run, then ``_exit``."""
    code = 1
    try:
        try:
            os.setpgid(0, 0)
        except OSError:
            pass
        die_with_parent(os.getppid())
        os.close(proto)
        log = os.open(msg["log"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(log, 1)
        os.dup2(log, 2)
        os.close(log)
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.close(null)
        pin(msg.get("core"))
        write_row(msg["result"], run_planner(msg["job"], _LOADED.get(msg["job"]["planner"])))
        code = 0
    except BaseException:  # noqa: BLE001 - whatever happens, this process ends here and never returns to serve
        import traceback

        traceback.print_exc()
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:  # noqa: BLE001
                pass
        os._exit(code)


# ----------------------------------------------------------------------------- the runner's side


class WarmWorker:
    """A warm worker process seen from the runner: started at once, ready when it says so, fed one job at a time.

    Parameters
    ----------
    core : int or None
        The core it pins itself to (None: not pinned; each run still pins itself to its job's core).
    planners : list of str
        Planner names it imports before it is ready.
    env : dict
        Its environment (the runner's ``worker_env``: BLAS threads 1, hash seed 0, the repository on the path).
    log_path : Path
        Its stderr (and stray stdout), read to explain its death.
    """

    def __init__(self, core: int | None, planners: list[str], env: dict[str, str], log_path: Path):
        self.core = core
        self.log_path = Path(log_path)
        with self.log_path.open("wb") as log:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", "bench.worker", str(os.getpid()), "" if core is None else str(core),
                 json.dumps(list(planners))],
                env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, start_new_session=True)
        os.set_blocking(self.proc.stdout.fileno(), False)
        self.ready = False
        self.eof = False
        self._buffer = b""

    def fileno(self) -> int:
        return self.proc.stdout.fileno()

    def read(self) -> list[str]:
        """The lines it wrote since the last call (without ``ready``, which sets :attr:`ready`); never blocks."""
        while not self.eof:
            try:
                chunk = os.read(self.fileno(), 65536)
            except BlockingIOError:
                break
            if not chunk:
                self.eof = True
            self._buffer += chunk
        *lines, self._buffer = self._buffer.split(b"\n")
        out = []
        for line in lines:
            text = line.decode("utf-8", "replace").strip()
            if text == READY:
                self.ready = True
            elif text:
                out.append(text)
        return out

    def alive(self) -> bool:
        return not self.eof and self.proc.poll() is None

    def send(self, msg: dict[str, Any]) -> bool:
        """Write one job line; False if the worker is gone."""
        try:
            self.proc.stdin.write((json.dumps(msg) + "\n").encode())
            self.proc.stdin.flush()
            return True
        except (BrokenPipeError, OSError, ValueError):
            return False

    def wait_ready(self) -> bool:
        """Block until it is ready (True) or dead (False)."""
        import select

        while not self.ready and self.alive():
            select.select([self.fileno()], [], [], 1.0)
            self.read()
        return self.ready

    def death(self) -> str:
        """How it died (asked once it is dead or dying), with the last words of its log."""
        try:
            rc = self.proc.wait(timeout=5)  # its pipe may close a moment before it is gone
        except subprocess.TimeoutExpired:
            rc = None
        how = ("still running" if rc is None else f"killed by {signal_name(rc)}" if rc < 0
               else f"exited with status {rc}")
        tail = log_tail(self.log_path)
        return f"warm worker {how}" + (f": {tail}" if tail else "")

    def close(self, timeout_s: float = 2.0) -> None:
        """End it: stdin closed (it exits between runs), else killed with its process group."""
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            kill_group(self.proc.pid)
            self.proc.wait()
        self.proc.stdout.close()
        self.log_path.unlink(missing_ok=True)


def signal_name(rc: int) -> str:
    """The name of the signal a return code ``rc < 0`` stands for (``SIGKILL``)."""
    try:
        return signal.Signals(-rc).name
    except ValueError:
        return f"signal {-rc}"


def log_tail(path: Path, lines: int = 4) -> str:
    """What a dead process said last: faulthandler's fatal error and innermost frame, else the last lines."""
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


def kill_group(pid: int) -> None:
    """SIGKILL the process group led by ``pid`` (a run and whatever it started); nothing if it is gone."""
    try:
        os.killpg(pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


class ForkRun:
    """One run on a :class:`WarmWorker`: sent at once; :meth:`poll` follows it; :meth:`kill` stops it."""

    def __init__(self, worker: WarmWorker, job: dict[str, Any], core: int | None, result_path: Path, log_path: Path):
        self.worker = worker
        self.pid: int | None = None  # the child, once the worker said so
        self.rc: int | None = None
        self.sent = worker.send({"job": job, "core": core, "result": str(result_path), "log": str(log_path)})

    def poll(self) -> int | str | None:
        """The child's return code once it exited; :data:`WORKER_DIED` if the worker is gone without saying;
        None while it runs."""
        for line in self.worker.read():
            kind, _, value = line.partition(" ")
            if kind == "started":
                self.pid = int(value)
            elif kind == "exited":
                self.rc = int(value)
        if self.rc is not None:
            return self.rc
        if not self.sent or not self.worker.alive():
            return WORKER_DIED
        return None

    def kill(self, timeout_s: float = 10.0) -> None:
        """Kill the child's group and wait for the worker to report it; a worker that does not is killed too."""
        import select

        if self.pid is not None:
            kill_group(self.pid)
        deadline = time.monotonic() + timeout_s
        while self.pid is not None and self.poll() is None and time.monotonic() < deadline:
            select.select([self.worker.fileno()], [], [], 0.05)
        if self.rc is None:  # no child yet, or a worker that never answered: it is not to be trusted again
            kill_group(self.worker.proc.pid)
            self.worker.proc.wait()


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1].isdigit():
        sys.exit(serve(int(sys.argv[1]), int(sys.argv[2]) if sys.argv[2] else None, json.loads(sys.argv[3])))
    print("usage: python -m bench.worker PARENT_PID CORE PLANNERS_JSON (started by `wsplan bench`)", file=sys.stderr)
    sys.exit(2)
