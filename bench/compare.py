"""``wsplan compare OLD NEW``: what changed between two benchmark folders, and whether it is a regression.

The default gates are hardware-neutral, so that OLD and NEW may come from different machines (a
committed baseline against a CI run): a regression is, for the reference planner (or for every
planner with ``check_all``),

* its success rate dropping by more than ``max_success_drop`` (absolute, default 0.2),
* its median quality growing by more than ``max_quality_increase`` (relative, default 10 %),
* its median collision checks to a solution (``checks_to_solution_median`` of :mod:`bench.report`:
  optimizing planners to their first solution, unsolved runs all of their checks) growing by more
  than ``max_checks_increase`` (relative, default 25 %).

With ``time_gates`` (one fixed machine, where times mean something across runs) also

* its median time (unsolved runs count at the budget) growing by more than a factor ``max_time_increase`` (default 1.5),
* the time ratio reference/planner, measured inside each benchmark, growing by more than a factor
  ``max_time_ratio_increase`` (default 2).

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
    """Regression gates; the hardware-neutral ones always apply, the time gates only with ``time_gates``."""

    max_success_drop: float = 0.2  # absolute drop of the success rate (0.2 = 20 points)
    max_quality_increase: float = 0.10  # relative growth of the median quality (sweep length / lower bound)
    max_checks_increase: float = 0.25  # relative growth of the median collision checks to a solution
    time_gates: bool = False  # also gate on times: only meaningful when OLD and NEW ran on the same machine
    max_time_increase: float = 1.5  # growth factor of the median time, with time_gates
    max_time_ratio_increase: float = 2.0  # growth factor of the time ratio reference/planner, with time_gates
    check_all: bool = False  # gate every planner, not only the reference


@dataclass
class Comparison:
    markdown: str
    regressions: list[str]


def _fin(v) -> bool:
    return v is not None and isinstance(v, (int, float)) and math.isfinite(v)


def _f(v, digits: int = 3) -> str:
    return f"{v:.{digits}g}" if _fin(v) else "–"


def _grew(old, new, allowed: float) -> bool:
    """``new`` exceeds ``old`` by more than the relative ``allowed`` (both finite)."""
    return _fin(old) and _fin(new) and new > old * (1 + allowed) + 1e-12


def _moved(old, new, rel_tol: float) -> bool:
    return _fin(old) != _fin(new) or (_fin(old) and _fin(new) and not math.isclose(old, new, rel_tol=rel_tol))


def compare_summaries(old: pd.DataFrame, new: pd.DataFrame, reference: str = DEFAULT_REFERENCE,
                      thresholds: Thresholds | None = None) -> Comparison:
    th = thresholds or Thresholds()
    key = ["scenario", "planner"]
    cols = ["success_rate", "quality_median", "checks_to_solution_median", "time_median_s", "time_ratio"]
    merged = pd.merge(old[key + cols], new[key + cols], on=key, how="outer", suffixes=("_old", "_new"),
                      indicator=True)
    merged["_all"] = merged["scenario"] != ALL  # ALL rows first
    merged = merged.sort_values(["_all", "scenario", "planner"])
    rows, regressions = [], []
    for _, r in merged.iterrows():
        s, p = r["scenario"], r["planner"]
        if r["_merge"] != "both":
            rows.append(f"| {s} | {p} | {'only in new' if r['_merge'] == 'right_only' else 'only in old'} | | | | | |")
            continue
        checked = th.check_all or p == reference
        flags = []
        so, sn = r["success_rate_old"], r["success_rate_new"]
        if checked and _fin(so) and _fin(sn) and so - sn > th.max_success_drop + 1e-9:
            flags.append(f"success {so:.0%} -> {sn:.0%}")
        qo, qn = r["quality_median_old"], r["quality_median_new"]
        if checked and _grew(qo, qn, th.max_quality_increase):
            flags.append(f"quality {qo:.3g} -> {qn:.3g}")
        co, cn = r["checks_to_solution_median_old"], r["checks_to_solution_median_new"]
        if checked and _grew(co, cn, th.max_checks_increase):
            flags.append(f"checks to solution {co:.3g} -> {cn:.3g}")
        to, tn = r["time_median_s_old"], r["time_median_s_new"]
        if th.time_gates and checked and _grew(to, tn, th.max_time_increase - 1):
            flags.append(f"median time {to:.3g} -> {tn:.3g} s")
        # time_ratio = planner / reference; reference/planner is its inverse
        ro = 1.0 / r["time_ratio_old"] if _fin(r["time_ratio_old"]) and p != reference else math.nan
        rn = 1.0 / r["time_ratio_new"] if _fin(r["time_ratio_new"]) and p != reference else math.nan
        if th.time_gates and _grew(ro, rn, th.max_time_ratio_increase - 1):
            flags.append(f"{reference}/{p} time ratio {ro:.3g} -> {rn:.3g}")
        changed = (flags or not math.isclose(so, sn) or _moved(qo, qn, 0.01) or _moved(co, cn, 0.01)
                   or _moved(to, tn, 0.1) or _moved(ro, rn, 0.1))
        if not changed and s != ALL:
            continue
        rows.append(f"| {s} | {p} | {so:.0%} → {sn:.0%} | {_f(qo)} → {_f(qn)} | {_f(co)} → {_f(cn)} | "
                    f"{_f(to)} → {_f(tn)} | {_f(ro)} → {_f(rn)} | "
                    f"{'**REGRESSION**: ' + '; '.join(flags) if flags else ''} |")
        regressions += [f"{s} / {p}: {f}" for f in flags]
    header = ["| scenario | planner | success old → new | median quality old → new | "
              "median checks to solution old → new | median time s old → new | "
              f"time ratio {reference}/planner old → new | flag |", "|---|---|---|---|---|---|---|---|"]
    gates = (f"success drop > {th.max_success_drop:g}, median quality increase > {th.max_quality_increase:.0%}, "
             f"median checks to solution increase > {th.max_checks_increase:.0%}")
    if th.time_gates:
        gates += (f", median time growth > ×{th.max_time_increase:g}, {reference}/planner time ratio growth > "
                  f"×{th.max_time_ratio_increase:g}")
    else:
        gates += " (hardware-neutral; times are listed, not gated: --time-gates on a fixed machine)"
    note = (f"Gates: {gates}; checked for {'every planner' if th.check_all else reference}. "
            f"Rows: {ALL} plus scenarios that changed.")
    only = (merged["_merge"] != "both") & (merged["scenario"] != ALL)
    if only.any():  # the ALL rows then pool different scenarios: part of their change is the sample's
        note += (f" {int(only.sum())} (scenario, planner) rows are in one folder only, so the {ALL} rows pool "
                 "different scenarios; compare the per-scenario rows.")
    verdict = f"**{len(regressions)} regression(s)**" if regressions else "No regression."
    return Comparison("\n".join(header + rows + ["", note, "", verdict]) + "\n", regressions)


def compare_dirs(old_dir: str | Path, new_dir: str | Path, reference: str = DEFAULT_REFERENCE,
                 thresholds: Thresholds | None = None) -> Comparison:
    """:func:`compare_summaries` of two benchmark folders; :class:`bench.cli.UsageError` when one has
    no runs or no runs of ``reference`` (its regressions would go unseen)."""
    from .cli import UsageError

    frames = []
    for folder in (old_dir, new_dir):
        df = load_frame(folder)
        planners = sorted(set(df["planner"])) if len(df) else []
        if not planners:
            raise UsageError(f"{folder}: no runs to compare")
        if reference not in planners:
            raise UsageError(f"{folder}: --reference {reference!r} has no runs here (planners: {', '.join(planners)})")
        frames.append(summarize(df, reference))
    return compare_summaries(*frames, reference, thresholds)


__all__ = ["Thresholds", "Comparison", "compare_summaries", "compare_dirs"]
