"""The written report (``report.md``) of a benchmark folder: Markdown tables and sections.

:func:`md_table` is the one Markdown table helper of the benchmark (exported for other writers);
:func:`fmt` formats a cell.  :func:`render_markdown` assembles the report from the runs, the
summaries (:mod:`bench.report.stats`) and the figures; :func:`quality_markdown` is its
``## Time to quality`` section.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from scenarios.status import FAILED_STATUSES

from ..progress import REFERENCE_THRESHOLD, threshold_label
from .load import ALL, DEFAULT_REFERENCE
from .stats import host_class_groups, path_sources


def fmt(v: Any, digits: int = 3, missing: str = "–") -> str:
    """A table cell: ``digits`` significant digits, integers as they are, ``missing`` for None and
    non-finite numbers (NaN, inf)."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return missing
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return f"{float(v):.{digits}g}"


def md_table(header: list[str], rows: list[list[str]]) -> str:
    """A Markdown table: a header row, the separator, one line per row of cells (already text).

    >>> print(md_table(["planner", "runs"], [["wsplan", "3"]]))
    | planner | runs |
    |---|---|
    | wsplan | 3 |
    """
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _ratio_text(r, kind: str = "time") -> str:
    """A time or checks ratio; "≥" where the median run did not solve (its cost is a lower bound)."""
    value = r.get(f"{kind}_ratio", math.nan)
    bound = bool(r.get("time_ratio_at_least", False)) and math.isfinite(float(value))
    return ("≥ " if bound else "") + fmt(value)


def _fail_text(r) -> str:
    parts = [f"{int(r[s])} {s}" for s in FAILED_STATUSES if int(r[s])]
    uncertified = int(r.get("uncertified", 0) or 0)
    if uncertified:  # the change of definition made visible: these were "solved" by the samples alone
        parts.append(f"{uncertified} of them valid at the samples but not certified")
    late = int(r.get("late", 0) or 0)
    if late:  # counted as solved, but past the budget (the runner's grace): the reader should see it
        parts.append(f"{late} solved late")
    return ", ".join(parts) if parts else "0"


def _pct_interval(rate: float, lo: float, hi: float) -> str:
    return f"{100 * rate:.0f}% [{100 * lo:.0f}–{100 * hi:.0f}]"


def _with_interval(v: float, lo: float, hi: float, prefix: str = "") -> str:
    def bound(x: float) -> str:
        return "∞" if x == math.inf else fmt(x)

    if math.isnan(v):
        return "–"
    return f"{prefix}{bound(v)} [{bound(lo)}–{bound(hi)}]"


def family_table(fsum: pd.DataFrame, family: str, reference: str) -> str:
    rows = []
    for _, r in fsum[fsum["family"] == family].iterrows():
        own = r["planner"] == reference
        bound = "≥ " if bool(r["time_ratio_at_least"]) else ""
        rows.append([str(r["planner"]), f"{r['solved']}/{r['runs']}",
                     _pct_interval(r["success_rate"], r["success_lo"], r["success_hi"]),
                     _with_interval(r["time_median_s"], r["time_lo_s"], r["time_hi_s"]),
                     _with_interval(r["quality_median"], r["quality_lo"], r["quality_hi"]), fmt(r["checks_median"]),
                     "1 (reference)" if own else _with_interval(r["time_ratio"], r["time_ratio_lo"],
                                                                 r["time_ratio_hi"], bound),
                     "1 (reference)" if own else _with_interval(r["checks_ratio"], r["checks_ratio_lo"],
                                                                 r["checks_ratio_hi"], bound),
                     _fail_text(r)])
    header = ["planner", "solved", "success [95% CI]", "median time s [95% CI]", "median quality [95% CI]",
              "median checks to solution",
              f"time ratio to {reference} [95% CI]", f"checks ratio to {reference} [95% CI]", "failures"]
    return md_table(header, rows)


def families_markdown(df: pd.DataFrame, fsum: pd.DataFrame, families: dict[str, Any], reference: str,
                      figures: dict[str, Any]) -> list[str]:
    """The "Families" section: one table per family, its solved-within-t plot, one gallery example
    and the seeds no instance could be built for."""
    names = sorted(set(families) | set(fsum["family"] if len(fsum) else []))
    if not names:
        return []
    lines = ["## Families", "",
             "One row per planner over the instances (× seeds) of a family it ran (solved k/n: of n runs; "
             "`wsplan bench --family-count` runs a family's first seeds only). Success: Wilson 95% interval. "
             "Median time (an unsolved run at its budget) and median quality (over solved runs): percentile "
             "bootstrap 95% intervals over runs. "
             "Checks: collision checks to the first solution (all of an unsolved run's). "
             f"Ratios to {reference}: median over the family's instances of the planner / of {reference} "
             "(paired by instance; the median of an instance's seeds), bootstrap 95% interval over instances; "
             f"\"≥\" where the planner's median run did not solve. Intervals use bootstrap seed 0 "
             "(the same runs give the same report).", ""]
    for name in names:
        info = families.get(name, {})
        n_inst = len(info.get("instances", {}))
        skipped = info.get("skipped", [])
        seeds = info.get("seeds", {})
        head = f"### {name}"
        lines += [head, ""]
        if info:
            first = seeds.get("first")
            last = first + seeds.get("count", 0) - 1 if first is not None else None
            lines.append(f"`{info.get('generator')}` {json.dumps(info.get('params', {}), sort_keys=True)}; seeds "
                         f"{first}–{last}: {n_inst} instances, {len(skipped)} skipped. {info.get('description', '')}")
            lines.append("")
        if len(fsum) and name in set(fsum["family"]):
            lines += [family_table(fsum, name, reference), ""]
        else:
            lines += ["No runs yet.", ""]
        if skipped:
            lines.append("Skipped seeds (the generator built no valid instance):")
            lines += [f"- seed {sk['seed']}: {str(sk['reason']).replace('|', '/')}" for sk in skipped]
            lines.append("")
        plot = figures.get("families", {}).get(name)
        example = figures.get("family_examples", {}).get(name)
        if plot:
            lines += [f"![{name}: solved within t]({plot})", ""]
        if example and example in figures.get("gallery", {}):
            lines += [f"Example instance `{example}`:", "", f"![{example}]({figures['gallery'][example]})", ""]
    return lines


def path_sources_markdown(df: pd.DataFrame) -> list[str]:
    """The ``## Where the paths came from`` section (:func:`path_sources`), empty without sources."""
    src = path_sources(df)
    if src.empty:
        return []
    kinds = [c for c in src.columns if c not in ("planner", "group", "solved", "bridged")]
    lines = ["## Where the paths came from", "",
             "Solved paths per kind of `stat_solved_by`: `trail` the trail pipeline; `direct` and `turn` "
             "FindNextState's drag (Algorithm 1); `fns` the trails' FindNextState pools; `joint` a fixed base's "
             "joint-space pool; `search` the last resort, a joint-space RRT-Connect (sampling-based, not the "
             "paper's); `bridged`: paths with at least one gap joined by the local joint-space bridge.", ""]
    for planner, part in src.groupby("planner"):
        rows = [[str(r["group"]), str(r["solved"])] + [str(r[k]) for k in kinds] + [str(r["bridged"])]
                for _, r in part.iterrows()]
        total = ["**all**", str(part["solved"].sum())] + [str(part[k].sum()) for k in kinds] + [
            str(part["bridged"].sum())]
        lines += [f"{planner}:", "", md_table(["family / scenario", "solved"] + kinds + ["bridged"], rows + [total]),
                  ""]
    return lines


SIMPLIFY = "median simplify s"  # OMPL's path simplification, timed separately (DESIGN.md); part of the run's time
MEASURES = ["median time s", "IQR time s", SIMPLIFY, "median quality", "raw quality", "first-sol. quality",
            "median checks to solution", "median RSS increase MB"]


def _measure_cells(r) -> list[str]:
    """The cells under :data:`MEASURES` of one summary row."""
    return [fmt(r["time_median_s"]), f"{fmt(r['time_q1_s'])}–{fmt(r['time_q3_s'])}", fmt(r["simplify_median_s"]),
            fmt(r["quality_median"]), fmt(r["raw_quality_median"]), fmt(r["first_quality_median"]),
            fmt(r["checks_to_solution_median"]), fmt(r["rss_increase_mb_median"])]


def overall_table(summary: pd.DataFrame, reference: str = DEFAULT_REFERENCE) -> str:
    rows = []
    for _, r in summary[summary["scenario"] == ALL].iterrows():
        is_ref = r["planner"] == reference
        rows.append([str(r["planner"]), str(r["runs"]), f"{100 * r['success_rate']:.0f}%", *_measure_cells(r),
                     "1 (reference)" if is_ref else _ratio_text(r),
                     "1 (reference)" if is_ref else _ratio_text(r, "checks"), _fail_text(r)])
    header = ["planner", "runs", "success", *MEASURES, f"time ratio to {reference}", f"checks ratio to {reference}",
              "failures"]
    return md_table(header, rows)


def scenario_table(summary: pd.DataFrame, scenario: str) -> str:
    rows = [[str(r["planner"]), f"{r['solved']}/{r['runs']}", *_measure_cells(r), _ratio_text(r),
             _ratio_text(r, "checks"), _fail_text(r)]
            for _, r in summary[summary["scenario"] == scenario].iterrows()]
    return md_table(["planner", "solved", *MEASURES, "time ratio", "checks ratio", "failures"], rows)


def ratio_table(summary: pd.DataFrame, reference: str) -> str:
    per = summary[summary["scenario"] != ALL]
    others = sorted(p for p in per["planner"].unique() if p != reference)
    if reference not in set(per["planner"]) or not others:
        return ""
    rows = []
    none = {"time_ratio": math.nan}
    for s, g in per.groupby("scenario"):
        by = g.set_index("planner")
        rows.append([str(s)] + [_ratio_text(by.loc[p] if p in by.index else none) for p in others])
    allrow = summary[summary["scenario"] == ALL].set_index("planner")
    rows.append(["**geometric mean**"] + [_ratio_text(allrow.loc[p] if p in allrow.index else none) for p in others])
    return md_table(["scenario"] + others, rows)


def host_class_note(df: pd.DataFrame, groups: list) -> str:
    classes = df["host_class"].fillna("unrecorded")
    parts = []
    for label, _ in groups:
        mine = df[classes == label]
        hosts = sorted(mine["host"].dropna().astype(str).unique()) if "host" in mine else []
        parts.append(f"**{label}** ({len(mine)} runs on {', '.join(hosts) or 'unrecorded hosts'})")
    return (f"Runs come from {len(groups)} host classes (CPU models): {'; '.join(parts)}. Times are only comparable "
            "within one host class, so the tables below are given per host class; runs.csv, summary.csv and the "
            "plots pool all runs.")


def cluster_line(inv: dict[str, Any]) -> str:
    """Which cluster ran the runs: its workers, hosts and CPU models (from environment.json)."""
    workers = inv.get("workers") or {}
    machines = [w.get("machine", {}) for w in workers.values()]
    hosts = {m.get("hostname") for m in machines}
    models: dict[str, int] = {}
    for m in machines:
        models[str(m.get("cpu_model", "?"))] = models.get(str(m.get("cpu_model", "?")), 0) + 1
    cpus = ", ".join(f"{k} ×{v}" for k, v in models.items())
    return (f"Cluster `{inv['cluster']}`: {len(workers)} workers on {len(hosts)} host(s) ({cpus}), each run a fresh "
            "process pinned to a core of its own.")


def render_markdown(df: pd.DataFrame, summary: pd.DataFrame, env: dict[str, Any], reference: str,
                    figures: dict[str, Any], arena: dict[str, Any], families: dict[str, Any] | None = None,
                    fsum: pd.DataFrame | None = None) -> str:
    inv = (env.get("invocations") or [{}])[-1]
    machine = env.get("machine", {})
    title = inv.get("suite") or Path(str(env.get("out_dir", "benchmark"))).name
    lines = [f"# Benchmark: {title}", ""]
    budgets = ", ".join(f"{b:g}" for b in sorted(df["budget_s"].unique())) if len(df) else "–"
    n_families = df.loc[df["family"].astype(str) != "", "family"].nunique() if len(df) else 0
    in_families = f" ({df.loc[df['family'].astype(str) != '', 'scenario'].nunique()} of them instances of " \
                  f"{n_families} families)" if n_families else ""
    n_scen, n_plan, n_seed = (df[c].nunique() if len(df) else 0 for c in ("scenario", "planner", "seed"))
    grid = f"{n_scen} scenarios{in_families} × {n_plan} planners × {n_seed} seeds"
    uneven = len(df) != n_scen * n_plan * n_seed  # not every planner ran every scenario (e.g. --family-count)
    if uneven:
        per = ", ".join(f"{p} {m} runs on {k} scenarios" for p, m, k in
                        df.groupby("planner").agg(m=("scenario", "size"), k=("scenario", "nunique")).itertuples())
        grid = f"{grid} at most ({per})"
    lines.append(f"{len(df)} runs: {grid}; budget {budgets} s.")
    if machine:
        lines.append(f"Machine: {machine.get('cpu_model', '?')}, {machine.get('cores_available', '?')} cores "
                     f"available; {inv.get('jobs', '?')} workers pinned to their own core: {inv.get('pinned', '?')}; "
                     f"commit {str(env.get('software', {}).get('git_commit', '?'))[:12]}.")
    if inv.get("cluster"):
        lines.append(cluster_line(inv))
    lines += ["", "Time counts an unsolved run at its budget; time of optimizing planners is to their first solution. "
              "Quality = sweep length / lower bound (1 is optimal), median over solved runs, of the path the planner "
              "returns (OMPL's: simplified); raw quality = OMPL's path before simplification. Time is the wall time "
              "of the whole planner call as the runner measures it, less the judge's verdict inside it (the referee's "
              "work, the same for every planner): for OMPL's planners setup, solve() and the "
              "path simplification (its share: median simplify s, over solved runs), for wsplan its whole pipeline "
              "with its own shortening. "
              f"Time ratio = the planner's median time / {reference}'s on the same scenario (> 1: {reference} is "
              "faster); "
              "checks ratio = the same with collision checks to the first solution (all of an unsolved run's checks), "
              "which depends neither on the machine nor on the checker's speed; "
              "overall, the geometric mean over scenarios; \"≥\" where the planner's median run did not solve "
              "(its time is the budget, so the true ratio is larger). Failures lists the runs that failed, by status "
              "(invalid_path, timeout, crash, error; not no_solution, a planner that ran its budget without a path), "
              "and the successes that came after the budget (within the runner's grace: \"solved late\"). "
              "A path is valid only when every motion is certified free of collision (conservative advancement), not "
              "only its samples; \"valid at the samples but not certified\" counts the invalid paths that the samples "
              "alone would have passed.", ""]
    missing = inv.get("unavailable_planners") or {}
    if missing:
        lines += ["Not run (failed to load): " + "; ".join(f"`{k}` ({v})" for k, v in missing.items()), ""]
    families = families or {}
    fsum = pd.DataFrame() if fsum is None else fsum
    if summary.empty:
        return "\n".join(lines + ["No runs yet.", ""] + families_markdown(df, fsum, families, reference, figures))
    groups = host_class_groups(df, summary, reference)
    if len(groups) > 1:
        lines += [host_class_note(df, groups), ""]
    lines += ["## Overall", ""]
    if uneven:
        lines += ["Not every planner ran the same scenarios (runs: each planner's count): a planner's success, "
                  "median time and quality here are over the scenarios it ran; the ratios pair runs by scenario.", ""]
    for label, part in groups:
        lines += ([f"Host class **{label}**:", ""] if label else []) + [overall_table(part, reference), ""]
    plain = sorted(df.loc[df["family"].astype(str) == "", "scenario"].unique())  # families collapse into their rows
    rts = [(label, ratio_table(part[part["scenario"].isin(plain + [ALL])], reference) if plain else "")
           for label, part in groups]
    if any(rt for _, rt in rts):
        lines += [f"## Time ratio to {reference} per scenario", ""]
        for label, rt in rts:
            lines += ([f"Host class **{label}**:", ""] if label and rt else []) + ([rt, ""] if rt else [])
    lines += families_markdown(df, fsum, families, reference, figures)
    lines += quality_markdown(summary, fsum, reference, figures, plain)
    lines += path_sources_markdown(df)
    if plain:
        lines += ["## Per scenario", ""]
    for s in plain:
        lines += [f"### {s}", ""]
        for label, part in groups:
            if (part["scenario"] == s).any():
                lines += ([f"Host class **{label}**:", ""] if label else []) + [scenario_table(part, s), ""]
        if s in figures.get("gallery", {}):
            lines += [f"![{s}]({figures['gallery'][s]})", ""]
    bad = df[df["status"].isin(FAILED_STATUSES)]
    if len(bad):
        lines += ["## Failures", ""]
        for _, r in bad.head(40).iterrows():
            reason = str(r.get("reason") or "").replace("|", "/").replace("\n", " ")[:200]
            lines.append(f"- {r['scenario']} / {r['planner']} / seed {r['seed']}: **{r['status']}** {reason}")
        if len(bad) > 40:
            lines.append(f"- … and {len(bad) - 40} more (see runs.jsonl)")
        lines.append("")
    if figures.get("plots"):
        lines += ["## Plots", ""] + [f"![{name}]({path})" for name, path in figures["plots"].items()] + [""]
    if arena:
        lines += ["## Planner Arena", "", f"OMPL benchmark logs, one experiment per scenario: `{arena['logs_dir']}/`. ",
                  "SQLite database for plannerarena.org: "
                  f"`{arena.get('db') or 'not built (' + arena.get('db_error', '') + ')'}` "
                  f"(rebuild with `ompl_benchmark_statistics {arena['logs_dir']}/*.log -d bench.db`); each run's "
                  "progress is in its progress table (`time`, `best cost` = quality). Open it locally with "
                  "`wsplan arena DIR` (the `arena` extra).", ""]
    return "\n".join(lines) + "\n"


def _threshold_labels(table: pd.DataFrame) -> list[str]:
    """The thresholds a summary carries, in their order (the ``ttq_<q>_median_s`` columns)."""
    return [c[len("ttq_"):-len("_median_s")] for c in table.columns if c.startswith("ttq_") and c.endswith("_median_s")]


def ttq_cells(r, label: str) -> list[str]:
    """A summary row's two cells of one quality threshold: the median time to it [order-statistic
    95% interval; none while the median is ∞] and the share of runs reaching it [Wilson 95%]."""
    median = float(r[f"ttq_{label}_median_s"])
    lo, hi = float(r[f"ttq_{label}_lo_s"]), float(r[f"ttq_{label}_hi_s"])
    if math.isnan(median):
        time_cell = "–"
    elif median == math.inf:
        time_cell = "∞"
    else:
        time_cell = _with_interval(median, lo, hi) if not math.isnan(lo) else fmt(median)
    return [time_cell, _pct_interval(r[f"reach_{label}_rate"], r[f"reach_{label}_lo"], r[f"reach_{label}_hi"])]


def quality_rows(table: pd.DataFrame, key: str, value: str) -> list[list[str]]:
    """One row per planner of ``table[key] == value``: per threshold, the median time to it
    [order-statistic 95% interval] and the share of runs reaching it [Wilson 95% interval]."""
    rows = []
    for _, r in table[table[key] == value].iterrows():
        cells = [str(r["planner"])]
        for label in _threshold_labels(table):
            cells += ttq_cells(r, label)
        errors = int(r.get("progress_errors", 0) or 0)
        rejected = int(r.get("progress_rejected", 0) or 0)
        cells.append(", ".join(p for p in (f"{errors} unreadable" if errors else "",
                                           f"{rejected} snapshots rejected" if rejected else "") if p) or "0")
        rows.append(cells)
    return rows


def _quality_header(table: pd.DataFrame, reference: str) -> list[str]:
    header = ["planner"]
    for label in _threshold_labels(table):
        name = f"{reference}'s median" if label == threshold_label(REFERENCE_THRESHOLD) else f"≤ {label}"
        header += [f"time to {name} s [95% CI]", "reached [95% CI]"]
    return header + ["progress faults"]


def quality_markdown(summary: pd.DataFrame, fsum: pd.DataFrame, reference: str, figures: dict[str, Any],
                     scenarios: list[str]) -> list[str]:
    """The ``## Time to quality`` section: per family and per scenario of ``scenarios`` (those outside
    families), each planner's time to each quality threshold and to ``reference``'s median final
    quality there, with the figures."""
    if summary.empty or not _threshold_labels(summary):
        return []
    lines = ["## Time to quality", "",
             "Time to quality q: the first time a run held a path of quality ≤ q (its progress: the judge's "
             "quality of each improving path the planner held, certified like the returned one, which is the "
             "last point); ∞ if it never did. "
             f"\"{reference}'s median\": q is {reference}'s median final quality on that family or scenario "
             "(the paper's question: who reaches it first). Median over runs (∞ counts: an unreached run sorts "
             "last) with the distribution-free 95% interval of the median from order statistics (binomial ranks, "
             "as in Planner Developer Tools; none while the median is ∞ or with under 6 runs); reached: the "
             "share of runs that got there within their run, Wilson 95% interval. Progress faults: runs whose "
             "progress could not be read (they keep their final path) and snapshots the judge rejected.", ""]
    shown = False
    if len(fsum) and _threshold_labels(fsum):
        for family in sorted(fsum["family"].unique()):
            ref_q = fsum.loc[fsum["family"] == family, "ref_quality"].dropna()
            lines += [f"### {family}", "", f"{reference}'s median quality: {fmt(ref_q.iloc[0]) if len(ref_q) else '–'}",
                      "", md_table(_quality_header(fsum, reference), quality_rows(fsum, "family", family)), ""]
            plot = figures.get("family_quality", {}).get(family)
            if plot:
                lines += [f"![{family}: quality over time]({plot})", ""]
            shown = True
    for s in scenarios:
        ref_q = summary.loc[summary["scenario"] == s, "ref_quality"].dropna()
        lines += [f"### {s}", "", f"{reference}'s median quality: {fmt(ref_q.iloc[0]) if len(ref_q) else '–'}", "",
                  md_table(_quality_header(summary, reference), quality_rows(summary, "scenario", s)), ""]
        plot = figures.get("scenario_quality", {}).get(s)
        if plot:
            lines += [f"![{s}: quality over time]({plot})", ""]
        shown = True
    return lines if shown else []


__all__ = ["md_table", "fmt", "render_markdown", "overall_table", "scenario_table", "ratio_table", "family_table",
           "families_markdown", "path_sources_markdown", "quality_markdown", "quality_rows", "host_class_note",
           "cluster_line", "SIMPLIFY", "MEASURES"]
