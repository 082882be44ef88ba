"""Who reaches a path quality first: the verdict on the paper's open-world claim, from a report's tables.

Reads ``DIR/family_summary.csv`` (or ``DIR/summary.csv`` for plain scenarios), written by
``wsplan report`` with its time-to-quality columns, and prints a Markdown table per threshold:
for each family (or scenario) and planner, the median time to the quality with its 95%
order-statistic interval, and the share of runs that reach it with its Wilson 95% interval.
The last column applies the rule

* a planner is **before wsplan** where its whole interval of the median time lies below
  wsplan's (``hi < wsplan's lo``);
* **wsplan** is first where its median time is below every other planner's and its share of runs
  that reach the quality lies above every other's, Wilson intervals disjoint (with the threshold
  at wsplan's own median quality, half of wsplan's runs stop short of it, so the upper end of
  wsplan's interval of the median is often ∞ and the shares settle it);
* otherwise **not settled**.

    python -m bench.experiments.anytime_verdict results/families/anytime --threshold ref
    python -m bench.experiments.anytime_verdict results/paper/anytime --threshold 1.25
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from bench.report import md_table
from bench.report.render import ttq_cells

REFERENCE = "wsplan"


def verdict(rows: pd.DataFrame, th: str, reference: str = REFERENCE) -> str:
    """The rule of the module docstring on one group's rows (indexed by planner)."""
    w, others = rows.loc[reference], rows.drop(reference)
    faster = [p for p, o in others.iterrows() if o[f"ttq_{th}_hi_s"] < w[f"ttq_{th}_lo_s"]]
    if faster:
        return ", ".join(faster) + f" before {reference}"
    below = all(w[f"ttq_{th}_median_s"] < o[f"ttq_{th}_median_s"] for _, o in others.iterrows())
    above = all(w[f"reach_{th}_lo"] > o[f"reach_{th}_hi"] for _, o in others.iterrows())
    return reference if below and above else "not settled"


def verdict_table(summary: pd.DataFrame, th: str, reference: str = REFERENCE) -> str:
    """The Markdown table of one threshold (``ref``: the reference's median quality, or a number)."""
    key = "family" if "family" in summary and summary["family"].notna().any() else "scenario"
    summary = summary[summary[key].notna() & (summary[key] != "ALL")]
    planners = [reference] + sorted(set(summary["planner"]) - {reference})
    header = [key] + (["wsplan's median quality"] if th == "ref" else []) + planners + ["first"]
    body = []
    for group, rows in summary.groupby(key):
        rows = rows.set_index("planner")
        cells = [" · ".join(ttq_cells(rows.loc[p], th)) for p in planners]
        ref = [f"{rows.loc[reference, 'ref_quality']:.3g}"] if th == "ref" else []
        body.append([group] + ref + cells + [verdict(rows, th, reference)])
    return md_table(header, body)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path)
    ap.add_argument("--threshold", default="ref", help="'ref' (wsplan's median quality) or a quality like 1.25")
    args = ap.parse_args(argv)
    path = args.dir / "family_summary.csv"
    if not path.exists():
        path = args.dir / "summary.csv"
    if not path.exists():
        print(f"anytime_verdict: {args.dir}: no family_summary.csv or summary.csv (run wsplan report first)",
              file=sys.stderr)
        return 2
    summary = pd.read_csv(path)
    if f"ttq_{args.threshold}_median_s" not in summary:
        print(f"anytime_verdict: {path}: no time-to-quality columns for threshold {args.threshold}", file=sys.stderr)
        return 2
    print(verdict_table(summary, args.threshold))
    return 0


if __name__ == "__main__":
    sys.exit(main())
