"""Loading a benchmark folder for its report: the runs table, the families it ran, environment.json.

:func:`load_frame` reads ``runs.jsonl`` (and its archive) into one DataFrame with the DESIGN.md
metric columns typed, each run's family and instance seed, what it cost to its first solution
(:func:`with_effort`) and its ``progress`` (``[t_s, quality]`` points; a row recorded before
progress was gets its returned path at the time it existed, :func:`bench.progress.fallback_progress`).
``environment.json`` (machine, software, invocations) is written by ``wsplan bench`` through
:func:`write_environment`.
"""

from __future__ import annotations

import json
import os
import platform
import socket
import sys
import time
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from scenarios import atomic_write_text

from ..metrics import METRIC_COLUMNS
from ..progress import fallback_progress, path_times
from ..runner import RUNS_FILE, THREAD_ENV, available_cores, cpu_model, load_runs
from ..version import git as _git
from ..version import version_string

ALL = "ALL"
FAMILIES_FILE = "families.json"
DEFAULT_REFERENCE = "wsplan"
PACKAGES = ("wsplan", "ompl", "numpy", "numba", "scipy", "shapely", "python-fcl", "trimesh", "pandas", "matplotlib",
            "tqdm")


def load_frame(out_dir: str | os.PathLike) -> pd.DataFrame:
    """The runs of a benchmark folder; lines of its runs.jsonl that are not run rows are named on stderr."""
    skipped: list[int] = []
    rows = load_runs(Path(out_dir) / RUNS_FILE, skipped)
    if skipped:
        shown = ", ".join(map(str, skipped[:10])) + (", ..." if len(skipped) > 10 else "")
        print(f"warning: {Path(out_dir) / RUNS_FILE}: {len(skipped)} line(s) skipped, not a run row "
              f"(torn by a killed run, or edited): line {shown}", file=sys.stderr)
    df = pd.DataFrame(rows)
    for col in METRIC_COLUMNS:
        if col not in df:
            df[col] = None
    if len(df):
        df["solved"] = df["solved"].fillna(False).astype(bool)
        df["valid"] = df["valid"].fillna(False).astype(bool)
        # rows judged before the judge certified motions keep certified empty: unknown, not False
        for col in ("budget_s", "time_s", "cpu_s", "collision_checks", "sweep_length", "lower_bound", "quality",
                    "cspace_length", "min_clearance", "peak_rss_mb", "waypoints"):
            df[col] = pd.to_numeric(df[col], errors="coerce")
    of_instance = {name: (fam, seed) for fam, info in read_families(out_dir).items()
                   for name, seed in info.get("instances", {}).items()}
    df["family"] = [of_instance.get(s, ("", None))[0] for s in df.get("scenario", [])]
    df["instance_seed"] = pd.array([of_instance.get(s, ("", None))[1] for s in df.get("scenario", [])], dtype="Int64")
    if len(df):
        df = with_effort(df).sort_values(["scenario", "planner", "seed", "budget_s"], kind="stable")
        df = df.reset_index(drop=True)
        df["progress"] = with_progress(df)
    else:
        df["progress"] = pd.Series(dtype=object)
    return df


def with_progress(df: pd.DataFrame) -> list[list[list[float]]]:
    """Each run's ``progress`` points (``[t_s, quality]``; empty when unsolved): as recorded, or for a row
    recorded before progress was, its returned path when it existed (:func:`bench.progress.path_times`)."""
    recorded = df["progress"] if "progress" in df else pd.Series(None, index=df.index, dtype=object)
    at = path_times(df)
    out = []
    for i, p in recorded.items():
        if isinstance(p, list):
            out.append([[float(t), float(q)] for t, q in p] if bool(df.at[i, "solved"]) else [])
        else:
            out.append(fallback_progress(bool(df.at[i, "solved"]), df.at[i, "quality"], float(at[i])))
    return out


def with_effort(df: pd.DataFrame) -> pd.DataFrame:
    """Add what a run cost to its first solution: ``time_eff`` (an unsolved run counts at its
    budget) and ``checks_eff`` (optimizing planners go on after their first solution: the checks
    made until then; an unsolved run counts all of its checks)."""
    df = df.copy()
    df["time_eff"] = np.where(df["solved"], df["time_s"], df["budget_s"])
    first = pd.to_numeric(df["stat_first_solution_checks"], errors="coerce") if "stat_first_solution_checks" in df \
        else pd.Series(np.nan, index=df.index)
    df["checks_eff"] = np.where(df["solved"] & first.notna(), first, df["collision_checks"])
    return df


def read_families(out_dir: str | os.PathLike) -> dict[str, Any]:
    """DIR/families.json written by ``wsplan bench`` ({} for a benchmark of plain scenario files)."""
    try:
        return json.loads((Path(out_dir) / FAMILIES_FILE).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return {}


def runs_table(df: pd.DataFrame) -> pd.DataFrame:
    stats = sorted(c for c in df.columns if c.startswith("stat_"))
    first = list(METRIC_COLUMNS[:1]) + ["family", "instance_seed"]  # family: empty for a plain scenario file
    return df.reindex(columns=first + list(METRIC_COLUMNS[1:]) + stats)


# ----------------------------------------------------------------------------- environment.json


def environment_info() -> dict[str, Any]:
    versions = {}
    for pkg in PACKAGES:
        try:
            versions[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            versions[pkg] = None
    status = _git("status", "--porcelain", "--untracked-files=no")
    return {
        "machine": {"cpu_model": cpu_model(), "cpu_count": os.cpu_count(), "cores_available": len(available_cores()),
                    "hostname": socket.gethostname(), "platform": platform.platform()},
        "software": {"wsplan_version": version_string(),  # what `wsplan --version` prints
                     "python": sys.version.split()[0], "implementation": platform.python_implementation(),
                     "packages": versions, "git_commit": _git("rev-parse", "HEAD"),
                     "git_dirty": None if status is None else bool(status), "worker_env": THREAD_ENV},
    }


def read_environment(out_dir: str | os.PathLike) -> dict[str, Any]:
    try:
        return json.loads((Path(out_dir) / "environment.json").read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return {}


def write_environment(out_dir: str | os.PathLike, invocation: dict[str, Any]) -> dict[str, Any]:
    """Refresh machine/software info and append this invocation (a resumed benchmark keeps its history)."""
    out = Path(out_dir)
    env = read_environment(out)
    env.update(environment_info())
    from scenarios import kernel  # compiles (or loads) the kernel once here, before any worker needs it

    env["collision_kernel"] = {"backend": "numba", "numba": metadata.version("numba"),
                               "import_and_compile_s": round(kernel.compile_seconds(), 3),
                               "note": "one-off cost per process, paid at import, outside every timed plan() call"}
    import wsplan.pipelines.default  # noqa: F401 -- its compiled stages compile (or load) at import, as in every worker
    from wsplan.core.compiled import compile_seconds

    stages = compile_seconds()
    env["wsplan_compiled_stages"] = {"compile_or_load_s": round(sum(stages.values()), 3),
                                     "per_module_s": {k: round(v, 3) for k, v in sorted(stages.items())},
                                     "note": "one-off cost per process of wsplan's numba stages, paid at import, "
                                             "outside every timed plan() call (a cold numba cache: tens of seconds)"}
    invocation = {"started_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "command_line": list(sys.argv), **invocation}
    env["invocations"] = list(env.get("invocations", [])) + [invocation]
    atomic_write_text(out / "environment.json", json.dumps(env, indent=1, default=str) + "\n")
    return env


__all__ = ["load_frame", "with_effort", "with_progress", "runs_table", "read_families", "environment_info",
           "write_environment", "read_environment", "FAMILIES_FILE", "ALL", "DEFAULT_REFERENCE", "PACKAGES"]
