"""Ablations of the default wsplan, and the paper's own pipeline.

Runs the default ``wsplan``, each departure from the paper switched off one at a time, and
``wsplan_paper`` (:mod:`wsplan.pipelines.paper`) through the ordinary benchmark runner
(``wsplan bench``: one fresh pinned process per run, every path judged by ``scenarios.finalize``
and re-judged by the runner), then writes a markdown table per suite: success, median CPU time
(an unsolved run counts at its budget, as in ``wsplan report``) and median quality (sweep over
the lower bound, solved runs only), and the per-scenario comparison of wsplan and wsplan_paper.

    python -m bench.experiments.ablations [--suite paper] [--suite DIR ...] [--family-sample FIRST:COUNT]
        [--seeds 3] [--budget 10] [--out DIR] [--resume]

The variants are planner specs (:data:`VARIANTS`), so each can also be run by hand, e.g.
``wsplan bench --suite paper --planners wsplan,wsplan+use_trails=false``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from bench.report import fmt, read_families
from bench.runner import load_runs
from scenarios import atomic_write_text

# (label, planner spec, the departure it removes); the first is the reference
VARIANTS: tuple[tuple[str, str, str], ...] = (
    ("wsplan", "wsplan", "default (every departure on)"),
    ("no trails", "wsplan+use_trails=false", "follow-the-leader trails (and the turn pools)"),
    ("no second opinion", "wsplan+second_opinion_above=0", "FindNextState second opinion on long trail paths"),
    ("no FindNextState pools always", "wsplan+trail.fns_always=false",
     "FindNextState's pools among the trail candidates on every plan (off: only where no trail pool is valid)"),
    ("no corridor ranking", "wsplan+trail.rank_corridors=false", "ranked corridors and blocked-pool test"),
    ("no pool realization", "wsplan+trail.realize_pools=false", "sparse pool realization (run_pool)"),
    ("no shortening", "wsplan+subdivision.shortcut_rounds=0", "final shortening pass (Realizer.shortcut)"),
    ("no local bridge", "wsplan+subdivision.bridge.max_steps=0",
     "joint-space bridge of trail gaps (wsplan.realize.local_bridge)"),
    ("no alpha decay", "wsplan+coordination.alpha_decay=1", "decaying objective step (alpha_decay 0.5)"),
    ("no corridors first", "wsplan+corridors_first=false",
     "FindNextState attempts each in their cheapest corridor first"),
    ("no self-clear placement", "wsplan+fns.avoid_self=false",
     "FindNextState places each link clear of the chain's placed links"),
    ("no enclosing deferral", "wsplan+defer_enclosing=false",
     "a fixed base's corridors whose start-path-goal loop encloses an obstacle tried last"),
    ("no joint-space pool", "wsplan+joint_pool=false",
     "a fixed base's joint-space motion as a pool (gaps subdivided, bridged), ranked against the drag by sweep"),
    ("no drag pools", "wsplan+drag_pools=false",
     "a fixed base's FindNextState states realized as a pool (gaps subdivided, bridged)"),
    ("no straight legs through passages", "wsplan+trail.axis_width=0",
     "the trails' retry straight through narrow passages where trails and FindNextState fail "
     "(wsplan.workspace.passages)"),
    ("no joint-space search", "wsplan+joint_search.restart_steps=0",
     "the last resort: a restarted joint-space RRT-Connect after half the budget (wsplan.realize.local_bridge.search)"),
    ("no joint-space shortcuts", "wsplan+joint_shortcut.tries=0",
     "random joint-space shortcuts over the finished path (wsplan.realize.joint_shortcut)"),
    ("wsplan_paper", "wsplan_paper", "the paper's pipeline alone"),
)


def read_runs(out: Path) -> pd.DataFrame:
    """The rows of a ``wsplan bench`` folder (runs.jsonl and its archive, :func:`bench.runner.load_runs`:
    they keep each failure's reason), with ``group``: the run's family for an instance of one
    (``DIR/families.json``), else its scenario."""
    runs = pd.DataFrame(load_runs(out / "runs.jsonl"))
    family_of = {name: family for family, info in read_families(out).items() for name in info.get("instances", {})}
    return runs.assign(group=[family_of.get(s, s) for s in runs["scenario"]])


TUNING_SEEDS_BELOW = 1000  # the families' held-out instances start here (scenarios/suites/families)
FAMILY_SAMPLE = "families_sample"  # the suite --family-sample writes (out/suites/families_sample)


def family_sample(out: Path, first: int, count: int) -> Path:
    """``out/suites/families_sample``: every bundled family file, its seeds ``first .. first+count-1``.

    The table decides which departures stay, so its sample is made of tuning seeds (below
    :data:`TUNING_SEEDS_BELOW`), never of the held-out instances ``results/families`` reports.
    """
    import json

    from scenarios.suites import family_paths

    if first < 0 or count < 1 or first + count > TUNING_SEEDS_BELOW:
        raise ValueError(f"--family-sample {first}:{count}: the seeds must lie in 0..{TUNING_SEEDS_BELOW - 1} "
                         f"(seeds from {TUNING_SEEDS_BELOW} up are held out)")
    d = out / "suites" / FAMILY_SAMPLE
    d.mkdir(parents=True, exist_ok=True)
    for src in family_paths("families"):
        data = json.loads(src.read_text(encoding="utf-8"))
        data["seeds"] = {"first": first, "count": count}
        atomic_write_text(d / src.name, json.dumps(data, indent=1) + "\n")
    return d


def run_suite(suite: str, out: Path, seeds: int, budget: float, resume: bool = False) -> pd.DataFrame:
    """``wsplan bench`` of every variant on ``suite`` into ``out`` (``resume``: keeping its runs); its rows."""
    from bench.cli import main

    args = ["bench", "--suite", suite, "--planners", ",".join(spec for _, spec, _ in VARIANTS),
            "--seeds", str(seeds), "--budget", str(budget), "--jobs", "1", "--out", str(out), "--no-plots", "--quiet"]
    args += ["--resume"] if resume else []
    code = main(args)
    if code not in (0, None):
        raise SystemExit(f"ablations: wsplan bench {suite} exited with {code}")
    return read_runs(out)


def _cpu_eff(runs: pd.DataFrame) -> pd.Series:
    """CPU seconds of each run, an unsolved one counted at its budget."""
    cpu = pd.to_numeric(runs["cpu_s"], errors="coerce")
    return cpu.where(runs["solved"].astype(bool), pd.to_numeric(runs["budget_s"], errors="coerce"))


def _with_group(runs: pd.DataFrame) -> pd.DataFrame:
    """``runs`` with ``cpu_eff`` (:func:`_cpu_eff`) and ``group`` (scenario, where :func:`read_runs`
    gave none)."""
    return runs.assign(cpu_eff=_cpu_eff(runs), group=runs["group"] if "group" in runs else runs["scenario"])


def _fmt(x: float) -> str:
    return fmt(x, missing="—")


def variant_table(runs: pd.DataFrame) -> str:
    """Success, median CPU time and median quality per variant, over all scenarios of the runs, and
    what the default gains against each ablation (:func:`departure_gain`)."""
    runs = runs.assign(cpu_eff=_cpu_eff(runs))
    reference = runs[runs["planner"] == VARIANTS[0][1]]
    lines = ["| variant | planner spec | removes | solved | scenarios solved in ≥ 95% of runs | median CPU s | "
             "median quality | the default's gain from it |", "|---|---|---|---|---|---|---|---|"]
    for label, spec, removes in VARIANTS:
        g = runs[runs["planner"] == spec]
        if g.empty:
            continue
        solved = g[g["solved"].astype(bool)]
        per = g.groupby("scenario")["solved"].mean()
        gain = "—" if spec == VARIANTS[0][1] or reference.empty else departure_gain(reference, g)
        lines.append(f"| {label} | `{spec}` | {removes} | {int(g['solved'].sum())}/{len(g)} | "
                     f"{int((per >= 0.95).sum())}/{len(per)} | {_fmt(g['cpu_eff'].median())} | "
                     f"{_fmt(pd.to_numeric(solved['quality']).median())} | {gain} |")
    return "\n".join(lines)


# a CPU ratio under this is no gain: the same deterministic runs of one variant spread by about
# as much on this machine (paired per-scenario ratios of variants with identical paths: 0.78-1.79)
CPU_GAIN_AT_LEAST = 1.10


def departure_gain(default: pd.DataFrame, ablated: pd.DataFrame) -> str:
    """What the default planner gains over the ablated one, measured: more runs solved, the median
    CPU time ratio (ablated / default, at least :data:`CPU_GAIN_AT_LEAST`: the default is faster),
    and the largest drop of a scenario's median quality; "none" when it gains in none of the three."""
    def per_scenario_quality(g: pd.DataFrame) -> pd.Series:
        ok = g[g["solved"].astype(bool)]
        return pd.to_numeric(ok["quality"]).groupby(ok["scenario"]).median()

    parts = []
    more = int(default["solved"].sum()) - int(ablated["solved"].sum())
    if more > 0:
        parts.append(f"+{more} solved")
    ratio = ablated["cpu_eff"].median() / default["cpu_eff"].median()
    if ratio >= CPU_GAIN_AT_LEAST:
        parts.append(f"CPU ×{ratio:.2f} faster")
    drop = (per_scenario_quality(ablated) - per_scenario_quality(default)).dropna()
    if len(drop) and drop.max() > 0.005:
        parts.append(f"quality {drop.max():.2f} better on {drop.idxmax()}")
    return "; ".join(parts) or "none"


def matrix_table(runs: pd.DataFrame) -> str:
    """Variant x scenario (x family, for a suite of families): solved/runs, median quality and
    median CPU s of each cell."""
    runs = _with_group(runs)
    scenarios = sorted(runs["group"].unique())
    lines = ["| variant | " + " | ".join(scenarios) + " |", "|---|" + "---|" * len(scenarios)]
    for label, spec, _ in VARIANTS:
        g = runs[runs["planner"] == spec]
        if g.empty:
            continue
        cells = []
        for scen in scenarios:
            h = g[g["group"] == scen]
            ok = h[h["solved"].astype(bool)]
            cells.append(f"{int(h['solved'].sum())}/{len(h)} · q {_fmt(pd.to_numeric(ok['quality']).median())} · "
                         f"{_fmt(h['cpu_eff'].median())} s" if len(h) else "—")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def scenario_table(runs: pd.DataFrame, planners: tuple[str, ...] = ("wsplan", "wsplan_paper")) -> str:
    """Per scenario (per family, for a suite of families): success, median CPU time, median quality
    and what produced the path, for each of ``planners``."""
    runs = _with_group(runs)
    head = ("| scenario | "
            + " | ".join(f"{p} solved | {p} CPU s | {p} quality | {p} solved by" for p in planners) + " |")
    lines = [head, "|---|" + "---|" * (4 * len(planners))]
    for scen, g in runs.groupby("group"):
        row = [str(scen)]
        for p in planners:
            h = g[g["planner"] == p]
            if h.empty:
                row += ["—"] * 4
                continue
            ok = h[h["solved"].astype(bool)]
            how = (ok["stat_solved_by"].dropna().astype(str).value_counts() if "stat_solved_by" in ok
                   else pd.Series())
            why = h.loc[~h["solved"].astype(bool), "reason"].dropna().astype(str)
            by = ", ".join(f"{k} ×{v}" for k, v in how.items()) or (
                why.iloc[0][:80].replace("|", "/") if len(why) else "—")
            row += [f"{int(h['solved'].sum())}/{len(h)}", _fmt(h["cpu_eff"].median()),
                    _fmt(pd.to_numeric(ok["quality"]).median()), by]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def render(results: dict[str, pd.DataFrame]) -> str:
    """ablations.md: per suite, :func:`variant_table`, :func:`matrix_table` and :func:`scenario_table`;
    seeds and budgets are read from the runs (a suite may have been run with its own)."""
    out = ["# Ablations of wsplan and the paper's pipeline (`python -m bench.experiments.ablations`)", "",
           "Seeds per scenario and variant and the budget as stated per suite (every planner here is deterministic: "
           "seeds repeat the timing), one fresh process per run, `--jobs 1`. Success is the judge's "
           "(`scenarios.finalize`, re-judged by the runner). CPU time is the planning call's process time; an "
           "unsolved run counts at its budget. Quality is sweep length over the lower bound, solved runs only. "
           "The default's gain from a departure: more runs solved, a median CPU time at least "
           f"×{CPU_GAIN_AT_LEAST:.2f} lower (smaller ratios are within this machine's timing noise), or a scenario's "
           "median quality better by more than 0.005; \"none\" when it gains in none of the three.", ""]
    for suite, runs in results.items():
        name = Path(suite).name
        n_seeds = int(runs.groupby(["scenario", "planner"]).size().max())
        budgets = ", ".join(f"{b:g}" for b in sorted(pd.to_numeric(runs["budget_s"]).unique()))
        out += [f"## Suite `{name}` ({runs['scenario'].nunique()} scenarios, {n_seeds} seeds, "
                f"budget {budgets} s)", "",
                variant_table(runs), "", f"### Per scenario ({name}): solved · median quality · "
                "median CPU s", "", matrix_table(runs), "", f"### wsplan vs wsplan_paper per scenario ({name})",
                "", scenario_table(runs), ""]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.experiments.ablations", description=__doc__.split("\n\n")[0])
    ap.add_argument("--suite", action="append", default=None,
                    help="suite name or folder (repeatable; default: paper)")
    ap.add_argument("--seeds", type=int, default=3, help="runs per variant and scenario (default 3)")
    ap.add_argument("--budget", type=float, default=10.0, help="time budget per run, s (default 10)")
    ap.add_argument("--out", default="/tmp/wsplan-ablations",
                    help="output folder: one `wsplan bench` folder per suite and ablations.md "
                         "(default /tmp/wsplan-ablations)")
    ap.add_argument("--family-sample", metavar="FIRST:COUNT", default=None,
                    help="also run every bundled family on its tuning seeds FIRST..FIRST+COUNT-1 (below 1000), "
                         "as the suite families_sample, one run per instance")
    ap.add_argument("--resume", action="store_true",
                    help="keep the runs already in --out and do only the rest (an interrupted run)")
    ap.add_argument("--report-only", action="store_true", help="re-read the runs already in --out")
    args = ap.parse_args(argv)
    if args.seeds < 1 or args.budget <= 0:
        print("ablations: --seeds must be >= 1 and --budget > 0", file=sys.stderr)
        return 2
    out = Path(args.out)
    suites = [(suite, args.seeds) for suite in args.suite or ["paper"]]  # (suite, runs per scenario)
    if args.family_sample is not None:
        first, _, count = args.family_sample.partition(":")
        if not (first.isdigit() and count.isdigit()):
            print(f"ablations: --family-sample {args.family_sample}: expected FIRST:COUNT", file=sys.stderr)
            return 2
        try:
            sample = out / "suites" / FAMILY_SAMPLE if args.report_only else family_sample(out, int(first), int(count))
        except ValueError as exc:
            print(f"ablations: {exc}", file=sys.stderr)
            return 2
        suites.append((str(sample), 1))  # its instances are the samples (every planner here is deterministic)
    results = {}
    for suite, seeds in suites:
        d = out / Path(suite).name
        if args.report_only:
            if not (d / "runs.jsonl").is_file():
                print(f"ablations: {d / 'runs.jsonl'}: missing (run without --report-only first)", file=sys.stderr)
                return 2
            results[suite] = read_runs(d)
        else:
            results[suite] = run_suite(suite, d, seeds, args.budget, args.resume)
    text = render(results)
    atomic_write_text(out / "ablations.md", text + "\n")
    sys.stdout.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
