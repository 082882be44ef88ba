"""``wsplan bench --cluster``: the benchmark's runs as tasks on a Dask distributed cluster.

* ``--cluster tcp://HOST:PORT`` uses a running scheduler (``dask scheduler``) and its workers
  (``dask worker tcp://HOST:PORT --nthreads 1``); ``--cluster local:N`` starts a ``LocalCluster``
  of N single-threaded worker processes on this machine, listening on 127.0.0.1 only, without a
  dashboard.  The scheduler must answer before anything is written (else one line, exit 2).
* Each run is one task, and the task is :func:`bench.runner.run_one`: on its worker, a process
  of its own pinned to a core, with the same isolation, budget, grace, memory limit and kills as
  the local runner.  With ``--isolation fork`` each Dask worker process keeps one warm worker,
  started by its first task with every planner of the benchmark and used by the next ones.  Runs on
  one host take distinct cores through one lock file per core (``flock``), however many workers
  or threads were started there; a run waits for a free core rather than share one.
* The scenario travels with its task (the file's text), so a worker needs the project installed
  (the same version) but not the results folder.
* Rows stream back as tasks finish and are recorded by the local runner's bookkeeping
  (:func:`bench.runner.record_row`), so ``--resume`` works across local and cluster runs.  Each
  row also names its ``worker``.
* A task whose worker dies is rescheduled by Dask on another worker (up to
  ``distributed.scheduler.allowed-failures`` times, default 3); ``runs.jsonl`` keeps one row per
  run whatever happens.  A run whose workers kept dying is not recorded but reported as lost;
  ``--resume`` runs it again.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import tempfile
import time
import uuid
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Iterator

from .cli import UsageError
from .runner import (
    Job,
    RunnerOptions,
    RunStats,
    _is_main_thread,
    _progress,
    _raise_interrupt,
    available_cores,
    open_log,
    record_row,
    run_one,
)

LOCAL_PREFIX = "local:"
TCP_PREFIX = "tcp://"
LOOPBACK = "127.0.0.1"


@dataclass
class ClusterOptions:
    """How the benchmark talks to its cluster."""

    connect_timeout_s: float = 10.0  # seconds to reach the scheduler, and to wait for its first worker
    core_poll_s: float = 0.05  # seconds between tries for a free core when every core of a host is busy


def parse_cluster(spec: str) -> tuple[str, Any]:
    """``("local", N)`` for ``local:N``, ``("address", (host, port))`` for ``tcp://host:port``; else UsageError."""
    text = spec.strip()
    if text.startswith(LOCAL_PREFIX):
        n = text[len(LOCAL_PREFIX):]
        if not n.isdigit() or int(n) < 1:
            raise UsageError(f"--cluster {spec}: local:N needs a positive number of workers N")
        return "local", int(n)
    if text.startswith(TCP_PREFIX):
        host, sep, port = text[len(TCP_PREFIX):].rpartition(":")
        if sep and host and port.isdigit() and 0 < int(port) < 65536:
            return "address", (host.strip("[]"), int(port))
    raise UsageError(f"--cluster {spec}: expected tcp://HOST:PORT (a running dask scheduler) or local:N")


def check_reachable(host: str, port: int, timeout_s: float) -> None:
    """A plain TCP connect first: a clear reason (refused, timed out, unknown host) before Dask is involved."""
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as exc:
        why = exc.strerror or str(exc) or type(exc).__name__
        raise UsageError(f"--cluster tcp://{host}:{port}: cannot reach the scheduler ({why})") from None


class Cluster:
    """A Dask client (and, for ``local:N``, the cluster it started); :meth:`close` stops what it started."""

    def __init__(self, spec: str, options: ClusterOptions | None = None):
        self.spec = spec
        self.options = options or ClusterOptions()
        kind, target = parse_cluster(spec)
        try:
            import distributed
        except ModuleNotFoundError:
            raise UsageError("--cluster needs Dask: pip install 'wsplan[dask]'") from None
        self._local = None
        timeout = self.options.connect_timeout_s
        if kind == "local":
            self._local = distributed.LocalCluster(n_workers=target, threads_per_worker=1, processes=True,
                                                   host=LOOPBACK, scheduler_port=0, dashboard_address=None,
                                                   # no dashboard; the scheduler's remaining HTTP routes on a free
                                                   # loopback port instead of 8787 (busy on a shared machine)
                                                   scheduler_kwargs={"dashboard": False,
                                                                     "dashboard_address": f"{LOOPBACK}:0"})
            self.client = distributed.Client(self._local)
            return
        check_reachable(*target, timeout)
        try:
            self.client = distributed.Client(spec.strip(), timeout=timeout)
        except (OSError, TimeoutError) as exc:
            raise UsageError(f"--cluster {spec}: no dask scheduler answers there ({exc})") from None
        try:
            self.client.wait_for_workers(1, timeout=timeout)
        except TimeoutError:
            self.close()
            raise UsageError(f"--cluster {spec}: the scheduler has no workers (start some with "
                             f"`dask worker {spec.strip()} --nthreads 1`)") from None

    def workers(self) -> dict[str, dict[str, Any]]:
        """Each worker's machine (host, CPU model, cores) and software, by worker address."""
        from .report import environment_info

        return self.client.run(environment_info, on_error="ignore")  # a worker dying meanwhile is left out

    def describe(self) -> dict[str, Any]:
        """What environment.json records about this cluster for one invocation."""
        return {"cluster": self.spec, "jobs": sum(self.client.nthreads().values()), "workers": self.workers()}

    def run(self, jobs: list[Job], out_dir: str | os.PathLike, options: RunnerOptions | None = None,
            on_row: Callable[[dict[str, Any]], None] | None = None) -> RunStats:
        """Run every job not yet in ``out_dir/runs.jsonl`` as one task each; rows are recorded as they come back."""
        from distributed import as_completed

        opts = options or RunnerOptions()
        out = Path(out_dir)
        log, todo, stats = open_log(jobs, out, opts)
        texts: dict[str, str] = {}
        token = uuid.uuid4().hex[:12]  # one scheduler may serve several benchmarks: keys must not collide
        pending = {}
        planners = sorted({job.planner for job in todo})  # what each Dask worker's warm worker imports
        for i, job in enumerate(todo):
            text = texts.setdefault(job.scenario_file, Path(job.scenario_file).read_text(encoding="utf-8"))
            # priorities keep the shuffled order (Dask runs higher priorities first)
            fut = self.client.submit(run_task, job, text, opts, self.options.core_poll_s, planners,
                                     key=f"wsplan-run-{token}-{i}", priority=len(todo) - i)
            pending[fut] = job
        bar = _progress(len(todo), opts.progress)
        in_main = _is_main_thread()  # signal handlers can only be set there
        previous_term = signal.signal(signal.SIGTERM, _raise_interrupt) if in_main else None
        try:
            for fut in as_completed(list(pending)):
                job = pending.pop(fut)
                try:
                    row = fut.result()
                except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: the run is lost, not recorded
                    stats.lost.append(f"{job.scenario} / {job.planner} / seed {job.seed}: {type(exc).__name__}: {exc}")
                    continue
                record_row(out, log, row, stats, opts, on_row, bar)
        except KeyboardInterrupt:
            stats.interrupted = True
        finally:
            if pending:  # a task already running finishes on its worker within its hard limit; it is not recorded
                self.client.cancel(list(pending), force=True)
            if in_main:
                signal.signal(signal.SIGTERM, previous_term)
            log.close()
            if bar is not None:
                bar.close()
        self._record_new_workers(out)
        return stats

    def _record_new_workers(self, out: Path) -> None:
        """Workers that joined during the benchmark (e.g. restarted after a death) go into environment.json too."""
        from scenarios import atomic_write_text

        from .report import read_environment

        env = read_environment(out)
        invocations = env.get("invocations") or []
        if not invocations or "workers" not in invocations[-1]:
            return
        known = invocations[-1]["workers"]
        new = {addr: info for addr, info in self.workers().items() if addr not in known}
        if new:
            known.update(new)
            atomic_write_text(out / "environment.json", json.dumps(env, indent=1, default=str) + "\n")

    def close(self) -> None:
        self.client.close()
        if self._local is not None:
            self._local.close()


@contextmanager
def claimed_core(pin: bool, poll_s: float) -> Iterator[int | None]:
    """A core of this host that no other run of this user holds, held until the block ends (None: no pinning).

    The lock is an ``flock`` on ``$TMPDIR/wsplan-cores-<uid>/core<N>.lock``: the kernel drops it when its
    holder dies, so a killed worker never leaves a core claimed.
    """
    try:
        import fcntl
    except ImportError:  # not POSIX: no pinning
        fcntl = None
    if not pin or fcntl is None or not hasattr(os, "sched_setaffinity"):
        yield None
        return
    lock_dir = Path(tempfile.gettempdir()) / f"wsplan-cores-{os.getuid()}"
    lock_dir.mkdir(exist_ok=True)
    cores = available_cores()
    while True:
        for core in cores:
            fh = open(lock_dir / f"core{core}.lock", "a")  # noqa: SIM115 - held across the yield
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                fh.close()
                continue
            try:
                yield core
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)
                fh.close()
            return
        time.sleep(poll_s)


def run_task(job: Job, scenario_text: str, options: RunnerOptions, core_poll_s: float,
             planners: list[str] = ()) -> dict[str, Any]:
    """The cluster task: :func:`bench.runner.run_one` on this worker, on a core of its own, with the scenario
    written next to the run's files (``planners``: every planner of the benchmark, for a warm worker to
    import); the row names the worker."""
    from distributed import get_worker

    with tempfile.TemporaryDirectory(prefix="wsplan-task-") as tmp:
        scenario_file = Path(tmp) / f"{job.scenario}.json"
        scenario_file.write_text(scenario_text, encoding="utf-8")
        with claimed_core(options.pin, core_poll_s) as core:
            row = run_one(replace(job, scenario_file=str(scenario_file)), core, options, tmp, planners)
    row["worker"] = get_worker().address
    return row


__all__ = ["Cluster", "ClusterOptions", "parse_cluster", "check_reachable", "claimed_core", "run_task"]
