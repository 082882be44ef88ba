"""The statistics of a benchmark report: per scenario and planner, per family, and where paths came from.

Time of an unsolved run counts as its budget (so a planner cannot look fast by failing);
quality medians are over solved runs only; the time ratio of a planner is its median time
divided by the reference planner's (``wsplan``) on the same scenario in the same benchmark,
and its overall value is the geometric mean of those per-scenario ratios (> 1: the reference is
faster).  The checks ratio is the same with collision checks to the first solution instead of
time (an unsolved run counts every check it made): it does not depend on the machine or on the
checker's speed, so it shows which part of a time ratio is algorithmic.  Families get intervals
(Wilson for success, seeded bootstrap for medians and ratios, :mod:`bench.metrics`).  Time to
quality (:mod:`bench.progress`) joins both tables: per threshold the median time with its
order-statistic interval and the share of runs reaching it with its Wilson interval.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from scenarios.status import FAILED_STATUSES

from ..metrics import bootstrap_median_interval, bootstrap_ratio_interval, wilson_interval
from ..progress import DEFAULT_THRESHOLDS, quality_table
from .load import ALL, DEFAULT_REFERENCE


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
        "rss_increase_mb_median": float(pd.to_numeric(g["rss_increase_mb"], errors="coerce").median()),
        "late": late,
    }
    out["time_iqr_s"] = out["time_q3_s"] - out["time_q1_s"]
    for status in FAILED_STATUSES:
        out[status] = int((g["status"] == status).sum())
    # paths valid at the judge's samples that collide or touch between them (certification)
    uncertified = g["reason"].fillna("").str.contains("is not certified")
    out["uncertified"] = int(((g["status"] == "invalid_path") & uncertified).sum())
    return out


def summarize(df: pd.DataFrame, reference: str = DEFAULT_REFERENCE, thresholds=DEFAULT_THRESHOLDS) -> pd.DataFrame:
    """Per (scenario, planner) rows, then ``scenario == ALL`` rows per planner; with ``time_ratio`` to ``reference``
    and the time to each quality of ``thresholds`` and to ``reference``'s median quality on the scenario
    (:func:`bench.progress.quality_table`; the ALL rows pool the runs, each against its own scenario's)."""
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
    per = per.merge(quality_table(df, "scenario", reference, thresholds), on=["scenario", "planner"], how="left")
    pooled = quality_table(df.assign(pool=ALL), "pool", reference, thresholds, ref_by="scenario")
    overall = pd.DataFrame(overall).merge(pooled.rename(columns={"pool": "scenario"}), on=["scenario", "planner"],
                                          how="left")
    return pd.concat([per, overall], ignore_index=True)


def _per_instance(g: pd.DataFrame, col: str) -> pd.Series:
    """One value per instance (the median over its seeds), indexed by scenario name."""
    return pd.to_numeric(g[col], errors="coerce").groupby(g["scenario"]).median()


def family_summary(df: pd.DataFrame, reference: str = DEFAULT_REFERENCE, thresholds=DEFAULT_THRESHOLDS) -> pd.DataFrame:
    """Per (family, planner): success with its Wilson 95% interval, median time and median quality
    (over solved runs) with seeded bootstrap 95% intervals, median checks, the time and checks ratios to
    ``reference`` (ratio of medians over the instances both ran, bootstrap over instances), and the time
    to each quality of ``thresholds`` and to ``reference``'s median quality on the family."""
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
    if not rows:
        return pd.DataFrame()
    return pd.DataFrame(rows).merge(quality_table(fam, "family", reference, thresholds), on=["family", "planner"],
                                    how="left")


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


def host_class_groups(df: pd.DataFrame, summary: pd.DataFrame, reference: str) -> list[tuple[str | None, pd.DataFrame]]:
    """``[(host class, its own summary), ...]`` when the runs come from more than one host class (CPU model),
    else ``[(None, summary)]``: times and time ratios are only compared within one host class."""
    if "host_class" not in df or df["host_class"].fillna("unrecorded").nunique() <= 1:
        return [(None, summary)]
    classes = df["host_class"].fillna("unrecorded")
    return [(c, summarize(df[classes == c], reference)) for c in sorted(classes.unique())]


__all__ = ["summarize", "family_summary", "path_sources", "host_class_groups"]
