"""Tables and the written report of a benchmark folder, regenerated from ``runs.jsonl`` alone.

Writes (atomically) ``runs.csv`` (one row per run: the DESIGN.md metric columns, then the
planners' ``stat_*`` columns), ``summary.csv`` (per scenario and planner, plus ``scenario = ALL``
rows), ``family_summary.csv`` (per family and planner, for ``*.family.json`` suites),
``report.md``, the plots (:mod:`bench.plots`) and the Planner Arena logs (:mod:`bench.ompl_log`).

The work is split three ways: :mod:`bench.report.load` (the runs table, families,
environment.json), :mod:`bench.report.stats` (summaries, intervals, time to quality) and
:mod:`bench.report.render` (Markdown); this module assembles them and keeps their public
names importable from ``bench.report``.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any

import pandas as pd

from scenarios import atomic_write_text

from ..progress import DEFAULT_THRESHOLDS
from .load import (
    ALL,
    DEFAULT_REFERENCE,
    FAMILIES_FILE,
    PACKAGES,
    environment_info,
    load_frame,
    read_environment,
    read_families,
    runs_table,
    with_effort,
    write_environment,
)
from .render import (
    MEASURES,
    SIMPLIFY,
    family_table,
    fmt,
    md_table,
    overall_table,
    quality_markdown,
    ratio_table,
    render_markdown,
    scenario_table,
)
from .stats import family_summary, host_class_groups, path_sources, summarize


def write_report(out_dir: str | os.PathLike, reference: str = DEFAULT_REFERENCE, plots: bool = True,
                 arena: bool = True, thresholds=DEFAULT_THRESHOLDS) -> dict[str, Any]:
    """Regenerate every table, plot and log of ``out_dir`` from its runs.jsonl; returns what was written.

    ``thresholds``: the qualities whose time to reach is reported (besides ``reference``'s median).
    """
    from .. import ompl_log
    from .. import plots as plotting

    out = Path(out_dir)
    df = load_frame(out)
    env = read_environment(out)
    summary = summarize(df, reference, thresholds)
    families = read_families(out)
    fsum = family_summary(df, reference, thresholds) if len(df) else pd.DataFrame()
    _write_csv(out / "runs.csv", runs_table(df))
    _write_csv(out / "summary.csv", summary)
    if len(fsum) or families:
        _write_csv(out / "family_summary.csv", fsum)
    figures: dict[str, Any] = {}
    if plots and len(df):
        figures = plotting.make_plots(df, out)
    arena_info: dict[str, Any] = {}
    if arena and len(df):
        arena_info = ompl_log.write_logs(df, out, env)
    atomic_write_text(out / "report.md", render_markdown(df, summary, env, reference, figures, arena_info,
                                                         families, fsum))
    return {"runs": len(df), "summary": summary, "figures": figures, "arena": arena_info}


def _write_csv(path: Path, frame: pd.DataFrame) -> None:
    buf = io.StringIO()
    frame.to_csv(buf, index=False)
    atomic_write_text(path, buf.getvalue())


__all__ = ["load_frame", "with_effort", "runs_table", "summarize", "family_summary", "read_families", "path_sources",
           "host_class_groups", "FAMILIES_FILE", "overall_table", "scenario_table", "ratio_table", "family_table",
           "render_markdown", "quality_markdown", "md_table", "fmt", "write_report", "environment_info",
           "write_environment", "read_environment", "ALL", "DEFAULT_REFERENCE", "PACKAGES", "MEASURES", "SIMPLIFY"]
