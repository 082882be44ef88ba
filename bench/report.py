"""Tables and the written report of a benchmark folder, regenerated from ``runs.jsonl`` alone.

Writes (atomically) ``runs.csv`` (one row per run: the DESIGN.md metric columns, then the
planners' ``stat_*`` columns), ``summary.csv`` (per scenario and planner, plus ``scenario = ALL``
rows), ``report.md``, the plots (:mod:`bench.plots`) and the Planner Arena logs
(:mod:`bench.ompl_log`).  ``environment.json`` (machine, software, invocations) is written by
``wsplan bench`` through :func:`write_environment`.

Statistics: time of an unsolved run counts as its budget (so a planner cannot look fast by
failing); quality medians are over solved runs only; the time ratio of a planner is its median
time divided by the reference planner's (``wsplan``) on the same scenario in the same benchmark,
and its overall value is the geometric mean of those per-scenario ratios (> 1: the reference is faster).
The checks ratio is the same with collision checks to the first solution instead of time (an
unsolved run counts every check it made): it does not depend on the machine or on the checker's
speed, so it shows which part of a time ratio is algorithmic.

Families (``DIR/families.json``, written by ``wsplan bench`` for ``*.family.json`` suites) are
reported by family, not by instance: ``family_summary.csv`` and one table per family with
intervals (Wilson for success, seeded bootstrap for medians and ratios, :mod:`bench.metrics`),
a solved-within-t plot, one gallery example and the seeds the generator skipped, with reasons.
"""

from __future__ import annotations

import io
import json
import math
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
from scenarios.status import FAILED_STATUSES

from .metrics import METRIC_COLUMNS, bootstrap_median_interval, bootstrap_ratio_interval, wilson_interval
from .runner import RUNS_FILE, THREAD_ENV, available_cores, cpu_model, load_runs
from .version import git as _git
from .version import version_string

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
    return df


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


def _group_summary(g: pd.DataFrame) -> dict[str, Any]:
    t = g["time_eff"].astype(float)
    solved = g[g["solved"]]
    def optional_median(col: str) -> float:
        return float(pd.to_numeric(solved[col], errors="coerce").median()) if col in g and len(solved) else math.nan

    late = int((solved["time_s"] > solved["budget_s"]).sum())
    out = {
        "runs": int(len(g)),
        "solved": int(g["solved"].sum()),
        "success_rate": float(g["solved"].mean()) if len(g) else math.nan,
        "time_median_s": float(t.median()),
        "time_q1_s": float(t.quantile(0.25)),
        "time_q3_s": float(t.quantile(0.75)),
        "quality_median": float(solved["quality"].median()) if len(solved) else math.nan,
        "first_quality_median": optional_median("stat_first_solution_quality"),
        "raw_quality_median": optional_median("stat_raw_quality"),  # OMPL's path before simplification
        "simplify_median_s": optional_median("stat_simplify_time_s"),  # OMPL's simplification (within time_s)
        "checks_median": float(g["collision_checks"].median()),
        "checks_to_solution_median": float(pd.to_numeric(g["checks_eff"]).median()),
        "peak_rss_mb_median": float(g["peak_rss_mb"].median()),
        "late": late,
    }
    out["time_iqr_s"] = out["time_q3_s"] - out["time_q1_s"]
    for status in FAILED_STATUSES:
        out[status] = int((g["status"] == status).sum())
    # paths valid at the judge's samples that collide or touch between them (certification)
    uncertified = g["reason"].fillna("").str.contains("is not certified")
    out["uncertified"] = int(((g["status"] == "invalid_path") & uncertified).sum())
    return out


def summarize(df: pd.DataFrame, reference: str = DEFAULT_REFERENCE) -> pd.DataFrame:
    """Per (scenario, planner) rows, then ``scenario == ALL`` rows per planner; with ``time_ratio`` to ``reference``."""
    if df.empty:
        return pd.DataFrame()
    rows = [{"scenario": s, "planner": p, **_group_summary(g)} for (s, p), g in df.groupby(["scenario", "planner"])]
    per = pd.DataFrame(rows)
    # the median run did not solve: its time is the budget, so the ratio is only a lower bound
    per["time_ratio_at_least"] = per["success_rate"] < 0.5
    for kind, column in (("time", "time_median_s"), ("checks", "checks_to_solution_median")):
        ref = per[per["planner"] == reference].set_index("scenario")[column]
        per[f"{kind}_ratio"] = [max(v, 1e-9) / max(ref[s], 1e-9) if s in ref.index else math.nan
                                for s, v in zip(per["scenario"], per[column])]
    overall = []
    for p, g in df.groupby("planner"):
        row = {"scenario": ALL, "planner": p, **_group_summary(g)}
        for kind in ("time", "checks"):
            mine = per[(per["planner"] == p) & per[f"{kind}_ratio"].notna()]
            ratios = mine[f"{kind}_ratio"]
            row[f"{kind}_ratio"] = float(np.exp(np.log(ratios).mean())) if len(ratios) else math.nan
        row["time_ratio_at_least"] = bool(mine["time_ratio_at_least"].any())
        overall.append(row)
    return pd.concat([per, pd.DataFrame(overall)], ignore_index=True)


def _per_instance(g: pd.DataFrame, col: str) -> pd.Series:
    """One value per instance (the median over its seeds), indexed by scenario name."""
    return pd.to_numeric(g[col], errors="coerce").groupby(g["scenario"]).median()


def family_summary(df: pd.DataFrame, reference: str = DEFAULT_REFERENCE) -> pd.DataFrame:
    """Per (family, planner): success with its Wilson 95% interval, median time and median quality
    (over solved runs) with seeded bootstrap 95% intervals, median checks, and the time and checks ratios to
    ``reference`` (ratio of medians over the instances both ran, bootstrap over instances)."""
    fam = df[df["family"].astype(str) != ""] if "family" in df else df.iloc[0:0]
    rows = []
    for (family, planner), g in fam.groupby(["family", "planner"]):
        n, k = int(len(g)), int(g["solved"].sum())
        lo, hi = wilson_interval(k, n)
        t_lo, t_hi = bootstrap_median_interval(g["time_eff"])
        solved = g[g["solved"]]
        row = {"family": family, "planner": planner, "instances": int(g["scenario"].nunique()), "runs": n,
               "solved": k, "success_rate": k / n, "success_lo": lo, "success_hi": hi,
               "time_median_s": float(g["time_eff"].median()), "time_lo_s": t_lo, "time_hi_s": t_hi,
               "quality_median": float(solved["quality"].median()) if len(solved) else math.nan,
               "checks_median": float(pd.to_numeric(g["checks_eff"]).median())}  # to the first solution
        row["quality_lo"], row["quality_hi"] = bootstrap_median_interval(solved["quality"])
        ref = fam[(fam["family"] == family) & (fam["planner"] == reference)]
        for what, col in (("time", "time_eff"), ("checks", "checks_eff")):
            mine, theirs = _per_instance(g, col), _per_instance(ref, col) if len(ref) else pd.Series(dtype=float)
            both = mine.index.intersection(theirs.index)
            r, r_lo, r_hi = bootstrap_ratio_interval(mine[both], theirs[both])
            row.update({f"{what}_ratio": r, f"{what}_ratio_lo": r_lo, f"{what}_ratio_hi": r_hi})
        row["time_ratio_at_least"] = row["success_rate"] < 0.5
        for status in FAILED_STATUSES:
            row[status] = int((g["status"] == status).sum())
        row["late"] = int((solved["time_s"] > solved["budget_s"]).sum())
        rows.append(row)
    return pd.DataFrame(rows)


# ----------------------------------------------------------------------------- markdown


def fmt(v: Any, digits: int = 3, missing: str = "–") -> str:
    """A table cell: ``digits`` significant digits, integers as they are, ``missing`` for None and
    non-finite numbers (NaN, inf)."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return missing
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return f"{float(v):.{digits}g}"


def _md_table(header: list[str], rows: list[list[str]]) -> str:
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
    return _md_table(header, rows)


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


def path_sources(df: pd.DataFrame) -> pd.DataFrame:
    """Where each planner's solved paths came from, per family (or scenario outside families): the
    count of each kind of ``stat_solved_by`` (its first word: ``trail``, ``direct``, ``turn``,
    ``joint``, ``search``, ...), and ``bridged``, those that used a local bridge
    (``stat_local_bridges`` > 0).  Planners that report no ``stat_solved_by`` are left out.

    >>> runs = pd.DataFrame({"planner": ["wsplan"] * 3, "scenario": ["a", "b", "c"], "family": ["f", "f", ""],
    ...                      "solved": [True, True, False], "stat_solved_by": ["trail:0", "search:4", None],
    ...                      "stat_local_bridges": [1, 0, 0]})
    >>> path_sources(runs).to_dict("records")
    [{'planner': 'wsplan', 'group': 'f', 'solved': 2, 'search': 1, 'trail': 1, 'bridged': 1}]
    >>> path_sources(runs.drop(columns="stat_local_bridges"))["bridged"].tolist()  # rows from before the bridges
    [0]
    """
    if "stat_solved_by" not in df or not len(df):
        return pd.DataFrame()
    d = df[df["solved"].astype(bool) & df["stat_solved_by"].notna()]
    if d.empty:
        return pd.DataFrame()
    family = d["family"].astype(str) if "family" in d else pd.Series("", index=d.index)
    d = d.assign(group=family.where(family != "", d["scenario"]),
                 kind=d["stat_solved_by"].astype(str).str.split(":").str[0],
                 bridged=pd.to_numeric(d.get("stat_local_bridges", pd.Series(0, index=d.index)),  # older rows: none
                                       errors="coerce").fillna(0) > 0)
    counts = d.pivot_table(index=["planner", "group"], columns="kind", values="scenario", aggfunc="count",
                           fill_value=0)
    counts.columns = [str(c) for c in counts.columns]
    out = counts.assign(solved=counts.sum(axis=1), bridged=d.groupby(["planner", "group"])["bridged"].sum())
    return out[["solved"] + list(counts.columns) + ["bridged"]].reset_index().astype(
        {c: int for c in ["solved", "bridged"] + list(counts.columns)})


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
        lines += [f"{planner}:", "", _md_table(["family / scenario", "solved"] + kinds + ["bridged"], rows + [total]),
                  ""]
    return lines


SIMPLIFY = "median simplify s"  # OMPL's path simplification, timed separately (DESIGN.md); part of the run's time
MEASURES = ["median time s", "IQR time s", SIMPLIFY, "median quality", "raw quality", "first-sol. quality",
            "median checks to solution", "median RSS MB"]


def _measure_cells(r) -> list[str]:
    """The cells under :data:`MEASURES` of one summary row."""
    return [fmt(r["time_median_s"]), f"{fmt(r['time_q1_s'])}–{fmt(r['time_q3_s'])}", fmt(r["simplify_median_s"]),
            fmt(r["quality_median"]), fmt(r["raw_quality_median"]), fmt(r["first_quality_median"]),
            fmt(r["checks_to_solution_median"]), fmt(r["peak_rss_mb_median"])]


def overall_table(summary: pd.DataFrame, reference: str = DEFAULT_REFERENCE) -> str:
    rows = []
    for _, r in summary[summary["scenario"] == ALL].iterrows():
        is_ref = r["planner"] == reference
        rows.append([str(r["planner"]), str(r["runs"]), f"{100 * r['success_rate']:.0f}%", *_measure_cells(r),
                     "1 (reference)" if is_ref else _ratio_text(r),
                     "1 (reference)" if is_ref else _ratio_text(r, "checks"), _fail_text(r)])
    header = ["planner", "runs", "success", *MEASURES, f"time ratio to {reference}", f"checks ratio to {reference}",
              "failures"]
    return _md_table(header, rows)


def scenario_table(summary: pd.DataFrame, scenario: str) -> str:
    rows = [[str(r["planner"]), f"{r['solved']}/{r['runs']}", *_measure_cells(r), _ratio_text(r),
             _ratio_text(r, "checks"), _fail_text(r)]
            for _, r in summary[summary["scenario"] == scenario].iterrows()]
    return _md_table(["planner", "solved", *MEASURES, "time ratio", "checks ratio", "failures"], rows)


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
    return _md_table(["scenario"] + others, rows)


def host_class_groups(df: pd.DataFrame, summary: pd.DataFrame, reference: str) -> list[tuple[str | None, pd.DataFrame]]:
    """``[(host class, its own summary), ...]`` when the runs come from more than one host class (CPU model),
    else ``[(None, summary)]``: times and time ratios are only compared within one host class."""
    if "host_class" not in df or df["host_class"].fillna("unrecorded").nunique() <= 1:
        return [(None, summary)]
    classes = df["host_class"].fillna("unrecorded")
    return [(c, summarize(df[classes == c], reference)) for c in sorted(classes.unique())]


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
                  f"(rebuild with `ompl_benchmark_statistics {arena['logs_dir']}/*.log -d bench.db`).", ""]
    return "\n".join(lines) + "\n"


def write_report(out_dir: str | os.PathLike, reference: str = DEFAULT_REFERENCE, plots: bool = True,
                 arena: bool = True) -> dict[str, Any]:
    """Regenerate every table, plot and log of ``out_dir`` from its runs.jsonl; returns what was written."""
    from . import ompl_log
    from . import plots as plotting

    out = Path(out_dir)
    df = load_frame(out)
    env = read_environment(out)
    summary = summarize(df, reference)
    families = read_families(out)
    fsum = family_summary(df, reference) if len(df) else pd.DataFrame()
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


__all__ = ["load_frame", "runs_table", "summarize", "family_summary", "read_families", "FAMILIES_FILE", "overall_table",
           "write_report", "environment_info", "write_environment", "read_environment", "ALL", "DEFAULT_REFERENCE"]
