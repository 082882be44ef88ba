"""``wsplan compare OLD NEW``: what changed between two benchmark folders, and whether it is a regression.

Machines differ, so time is compared only as a ratio measured inside each benchmark: the
reference planner's (wsplan's) median time divided by each other planner's on the same scenario
(unsolved runs count at the budget).  A regression is, for the reference planner (or for every
planner with ``check_all``):

* its success rate dropping by more than ``max_success_drop`` (absolute, default 0.2),
* its median quality growing by more than ``max_quality_increase`` (relative, default 10 %),
* its time ratio wsplan/planner growing by more than a factor ``max_time_ratio_increase`` (default 2).

Other planners' changes are listed but not flagged by default: OMPL is not this project's code
and its optimizing planners' quality varies from run to run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from .report import ALL, DEFAULT_REFERENCE, load_frame, summarize


@dataclass
class Thresholds:
    max_success_drop: float = 0.2
    max_quality_increase: float = 0.10
    max_time_ratio_increase: float = 2.0
    check_all: bool = False


@dataclass
class Comparison:
    markdown: str
    regressions: list[str]


def _fin(v) -> bool:
    return v is not None and isinstance(v, (int, float)) and math.isfinite(v)


def _f(v, digits: int = 3) -> str:
    return f"{v:.{digits}g}" if _fin(v) else "–"


def compare_summaries(old: pd.DataFrame, new: pd.DataFrame, reference: str = DEFAULT_REFERENCE,
                      thresholds: Thresholds | None = None) -> Comparison:
    th = thresholds or Thresholds()
    key = ["scenario", "planner"]
    cols = ["success_rate", "quality_median", "time_ratio"]
    merged = pd.merge(old[key + cols], new[key + cols], on=key, how="outer", suffixes=("_old", "_new"),
                      indicator=True)
    merged["_all"] = merged["scenario"] != ALL  # ALL rows first
    merged = merged.sort_values(["_all", "scenario", "planner"])
    rows, regressions = [], []
    for _, r in merged.iterrows():
        s, p = r["scenario"], r["planner"]
        if r["_merge"] != "both":
            rows.append(f"| {s} | {p} | {'only in new' if r['_merge'] == 'right_only' else 'only in old'} | | | |")
            continue
        checked = th.check_all or p == reference
        flags = []
        so, sn = r["success_rate_old"], r["success_rate_new"]
        if checked and _fin(so) and _fin(sn) and so - sn > th.max_success_drop + 1e-9:
            flags.append(f"success {so:.0%} -> {sn:.0%}")
        qo, qn = r["quality_median_old"], r["quality_median_new"]
        if checked and _fin(qo) and _fin(qn) and qn > qo * (1 + th.max_quality_increase) + 1e-12:
            flags.append(f"quality {qo:.3g} -> {qn:.3g}")
        # time_ratio = planner / reference; wsplan/planner is its inverse
        ro = 1.0 / r["time_ratio_old"] if _fin(r["time_ratio_old"]) and p != reference else math.nan
        rn = 1.0 / r["time_ratio_new"] if _fin(r["time_ratio_new"]) and p != reference else math.nan
        if _fin(ro) and _fin(rn) and rn > ro * th.max_time_ratio_increase:
            flags.append(f"{reference}/{p} time ratio {ro:.3g} -> {rn:.3g}")
        changed = (flags or not math.isclose(so, sn) or (_fin(qo) != _fin(qn)) or (_fin(qo) and not math.isclose(qo, qn, rel_tol=0.01))
                   or (_fin(ro) and _fin(rn) and not math.isclose(ro, rn, rel_tol=0.1)))
        if not changed and s != ALL:
            continue
        rows.append(f"| {s} | {p} | {so:.0%} → {sn:.0%} | {_f(qo)} → {_f(qn)} | {_f(ro)} → {_f(rn)} | "
                    f"{'**REGRESSION**: ' + '; '.join(flags) if flags else ''} |")
        regressions += [f"{s} / {p}: {f}" for f in flags]
    header = ["| scenario | planner | success old → new | median quality old → new | "
              f"time ratio {reference}/planner old → new | flag |", "|---|---|---|---|---|---|"]
    note = (f"Thresholds: success drop > {th.max_success_drop:g}, median quality increase > "
            f"{th.max_quality_increase:.0%}, {reference}/planner time ratio growth > ×{th.max_time_ratio_increase:g}; "
            f"checked for {'every planner' if th.check_all else reference}. Rows: {ALL} plus scenarios that changed.")
    verdict = f"**{len(regressions)} regression(s)**" if regressions else "No regression."
    return Comparison("\n".join(header + rows + ["", note, "", verdict]) + "\n", regressions)


def compare_dirs(old_dir: str | Path, new_dir: str | Path, reference: str = DEFAULT_REFERENCE,
                 thresholds: Thresholds | None = None) -> Comparison:
    old = summarize(load_frame(old_dir), reference)
    new = summarize(load_frame(new_dir), reference)
    return compare_summaries(old, new, reference, thresholds)


__all__ = ["Thresholds", "Comparison", "compare_summaries", "compare_dirs"]
