"""OMPL benchmark logs (the format of ``ompl::tools::Benchmark``) for Planner Arena.

The grammar (OMPL ``doc/markdown/benchmark.md``) has one experiment per file, and
``ompl_benchmark_statistics.py`` reads exactly one experiment per file, so a suite becomes one
log per scenario: ``DIR/ompl/<scenario>.log``.  Every planner (wsplan included) is a planner
block; each run line lists the values of that planner's run properties separated by ``"; "``
and ends with ``"; "``.  Properties use OMPL's names where the meaning matches (``time REAL``,
``memory REAL``, ``solved BOOLEAN``, ``correct solution BOOLEAN``, ``solution length REAL``
= configuration-space length, ``solution clearance REAL``, ``solution segments INTEGER``),
plus the project's own (``sweep length``, ``quality``, ``lower bound``, ``status ENUM``, ...)
and the planner's numeric ``stat_*`` columns.  ``time`` is the ``time_s`` of runs.csv (first
solution for optimizing planners; the time spent for unsolved runs).  After a planner's runs
come its progress properties, ``time REAL`` and ``best cost REAL`` (the run's ``progress``:
seconds from the start of the call and the judge's quality of the best path held), one line per
run of ``t,cost,`` samples each ending in ``;`` (empty for an unsolved run), which the parser
puts in ``bench.db``'s ``progress`` table (Planner Arena's Progress tab).

:func:`build_db` turns the logs into the SQLite database Planner Arena opens, with the
parser shipped in the ``ompl`` package.
"""

from __future__ import annotations

import math
import numbers
import os
import re
import time
from pathlib import Path
from typing import Any

import pandas as pd

from scenarios import atomic_write_text
from scenarios.io import replacing
from scenarios.status import STATUSES

LOG_DIR = "ompl"
DB_FILE = "bench.db"

# (OMPL property name, type, runs.csv column)
_PROPERTIES: tuple[tuple[str, str, str], ...] = (
    ("time", "REAL", "time_s"),
    ("memory", "REAL", "peak_rss_mb"),
    ("solved", "BOOLEAN", "solved"),
    ("correct solution", "BOOLEAN", "valid"),
    ("status", "ENUM", "status"),
    ("solution length", "REAL", "cspace_length"),
    ("solution clearance", "REAL", "min_clearance"),
    ("solution segments", "INTEGER", "segments"),
    ("sweep length", "REAL", "sweep_length"),
    ("lower bound", "REAL", "lower_bound"),
    ("quality", "REAL", "quality"),
    ("cpu time", "REAL", "cpu_s"),
    ("collision checks", "INTEGER", "collision_checks"),
    ("seed", "INTEGER", "seed"),
    ("budget", "REAL", "budget_s"),
)


def _value(v: Any, kind: str) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    if kind == "BOOLEAN":
        return "1" if bool(v) else "0"
    if kind == "ENUM":
        return str(STATUSES.index(v)) if v in STATUSES else ""
    if kind == "INTEGER":
        return str(int(v))
    f = float(v)
    return repr(f) if math.isfinite(f) else "inf"


def _safe_token(s: str) -> str:
    return re.sub(r"\s+", "_", str(s)) or "_"


def _numeric_stats(g: pd.DataFrame) -> list[str]:
    cols = []
    for c in sorted(c for c in g.columns if c.startswith("stat_")):
        vals = g[c].dropna()
        if len(vals) and all(isinstance(v, numbers.Real) for v in vals):
            cols.append(c)
    return cols


def experiment_log(scenario: str, df: pd.DataFrame, env: dict[str, Any],
                   scenario_info: dict[str, Any] | None = None) -> str:
    """The log text of one experiment (one scenario, every planner that ran on it)."""
    machine = env.get("machine", {})
    inv = (env.get("invocations") or [{}])[-1]
    version = (env.get("software", {}).get("packages", {}) or {}).get("wsplan") or "0.0.0"
    info = scenario_info or {}
    budget = float(df["budget_s"].max())
    total = float(pd.to_numeric(df.get("worker_wall_s", df["time_s"]), errors="coerce").fillna(0).sum())
    runs_per = df.groupby("planner").size()
    lines = [f"wsplan version {version}", f"Experiment {_safe_token(scenario)}"]
    props = {k: v for k, v in info.items() if isinstance(v, int) and not isinstance(v, bool)}
    if props:
        lines.append(f"{len(props)} experiment properties")
        lines += [f"{k} INTEGER = {v}" for k, v in props.items()]
    lines += [f"Running on {_safe_token(machine.get('hostname', 'unknown'))}",
              f"Starting at {inv.get('started_at', time.strftime('%Y-%m-%dT%H:%M:%S'))}",
              "<<<|", f"wsplan benchmark of scenario {scenario}; one run per fresh process, judged by scenarios.judge",
              f"budget {budget:g} s; seeds {sorted(int(s) for s in df['seed'].unique())}", "|>>>",
              "<<<|", str(machine.get("cpu_model", "unknown cpu")), "|>>>",
              f"{int(inv.get('shuffle_seed', 0))} is the random seed",
              f"{budget:g} seconds per run",
              "0 MB per run",
              f"{int(runs_per.max())} runs per planner",
              f"{total:.3f} seconds spent to collect the data",
              "1 enum type",
              "status|" + "|".join(STATUSES),
              f"{df['planner'].nunique()} planners"]
    for planner, g in df.groupby("planner", sort=True):
        g = g.assign(segments=(pd.to_numeric(g["waypoints"], errors="coerce") - 1).where(g["valid"]))
        stats = _numeric_stats(g)
        props_list = list(_PROPERTIES) + [(c, "REAL", c) for c in stats]
        lines += [_safe_token(planner), "1 common properties", f"budget = {budget:g}",
                  f"{len(props_list)} properties for each run"]
        lines += [f"{name} {kind}" for name, kind, _ in props_list]
        lines.append(f"{len(g)} runs")
        for _, r in g.iterrows():
            kinds = [(r.get(col), kind) for _, kind, col in props_list]
            lines.append("".join(_value(v, k if k != "REAL" or not isinstance(v, bool) else "BOOLEAN") + "; "
                                 for v, k in kinds))
        lines += progress_lines(g)
        lines.append(".")
    return "\n".join(lines) + "\n"


PROGRESS_PROPERTIES = (("time", "REAL"), ("best cost", "REAL"))


def progress_lines(g: pd.DataFrame) -> list[str]:
    """A planner block's progress section: the properties, then one line of samples per run of ``g``
    (in ``g``'s order, as the parser pairs them with the runs); none when no run has progress.

    >>> progress_lines(pd.DataFrame({"progress": [[[0.1, 1.5], [2.0, 1.2]], []]}))
    ['2 progress properties for each run', 'time REAL', 'best cost REAL', '2 runs', '0.1,1.5,;2.0,1.2,;', '']
    """
    series = [p if isinstance(p, list) else [] for p in g.get("progress", pd.Series([None] * len(g)))]
    if not any(series):
        return []
    lines = [f"{len(PROGRESS_PROPERTIES)} progress properties for each run"]
    lines += [f"{name} {kind}" for name, kind in PROGRESS_PROPERTIES] + [f"{len(g)} runs"]
    lines += ["".join(f"{_value(t, 'REAL')},{_value(q, 'REAL')},;" for t, q in p) for p in series]
    return lines


def _scenario_info(out: Path, scenario: str) -> dict[str, Any]:
    try:
        import scenarios

        s = scenarios.load(out / "scenarios" / f"{scenario}.json")
    except Exception:  # noqa: BLE001 - experiment properties are optional
        return {}
    return {"dof": s.robot.dof, "links": s.robot.n_links, "obstacles": len(s.obstacles),
            "narrow_passage": int("narrow_passage" in s.tags)}


def write_logs(df: pd.DataFrame, out_dir: str | os.PathLike, env: dict[str, Any], build: bool = True) -> dict[str, Any]:
    """Write ``DIR/ompl/<scenario>.log`` for every scenario, then (if ``build``) ``DIR/bench.db``."""
    out = Path(out_dir)
    logs = []
    for scenario, g in df.groupby("scenario", sort=True):
        path = out / LOG_DIR / f"{scenario}.log"
        atomic_write_text(path, experiment_log(str(scenario), g, env, _scenario_info(out, str(scenario))))
        logs.append(path)
    info: dict[str, Any] = {"logs_dir": LOG_DIR, "logs": [str(p.relative_to(out)) for p in logs]}
    if build:
        try:
            build_db(logs, out / DB_FILE)
            info["db"] = DB_FILE
        except Exception as exc:  # noqa: BLE001 - the db is a convenience; the logs are the deliverable
            info["db_error"] = f"{type(exc).__name__}: {exc}"
    return info


def build_db(logs: list[Path], db_path: str | os.PathLike) -> None:
    """Parse the logs with OMPL's own ``ompl_benchmark_statistics`` code into a fresh SQLite file (atomic)."""
    import contextlib
    import io

    from ompl import _benchmark_statistics as obs  # shipped with the ompl wheel

    with replacing(db_path) as tmp, contextlib.redirect_stdout(io.StringIO()):  # it prints a line per planner
        obs.readBenchmarkLog(str(tmp), [str(p) for p in logs], False)  # sqlite creates the temp file
        obs.computeViews(str(tmp), False)


__all__ = ["experiment_log", "progress_lines", "write_logs", "build_db", "LOG_DIR", "DB_FILE", "PROGRESS_PROPERTIES"]
