"""The benchmark figures (PNG, matplotlib), drawn from the runs table of :mod:`bench.report`.

* ``time_boxplots.png`` — time per planner, one panel per scenario, log scale; an unsolved run
  counts at its budget (dashed line) and is drawn as a cross.
* ``success_vs_time.png`` — the share of runs solved by time t, per scenario and over all scenarios.
* ``quality_boxplots.png`` — quality (sweep length / lower bound) of solved runs.
* ``quality_vs_time.png`` — what a planner's speed buys: quality against time of each solved run,
  one colour per planner, a large marker at its median time and median quality over those runs
  (an optimizing planner's path at its budget).
* ``families/<family>_solved_within_t.png`` — per family, the fraction of its instances solved
  within t, one curve per planner.  In the three figures above a family is one panel.
* ``families/<family>_quality_over_time.png`` and ``quality_over_time_<scenario>.png`` (a scenario
  outside families) — the anytime figure: the median best-so-far quality of each planner's runs
  against time (log axis) with the 95% order-statistic band of that median (:mod:`bench.progress`;
  a run holds ∞ before its first path, so the median shows once half the runs have one), and
  beneath it the fraction of runs holding a path.
* ``gallery/<scenario>.png`` — the scenario with the best (lowest-quality) valid path of each
  planner drawn on it, with :mod:`scenarios.plot`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from scenarios import load, load_path
from scenarios.plot import draw_path, draw_scenario, new_axes, save_figure

from .progress import best_so_far, median_ranks, path_times


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def label(planner: str) -> str:
    """Short display name (``module:function`` test doubles show their function)."""
    return str(planner).split(":")[-1]


def _slanted_labels(ax) -> None:
    """Planner names under a box plot, slanted and ending at their tick (long specs such as
    ``prm+max_samples=4000`` then do not run over their neighbours)."""
    for t in ax.get_xticklabels():
        t.set_rotation(40)
        t.set_ha("right")
        t.set_rotation_mode("anchor")


def _labels(g: pd.DataFrame, planners: list[str]) -> list[str]:
    """The planners' labels in a panel of ``g``, each with its number of runs where the planners ran
    different numbers (``wsplan bench --family-count``), so that pooled curves and boxes say so."""
    runs = [int((g["planner"] == p).sum()) for p in planners]
    if len({n for n in runs if n}) <= 1:
        return [label(p) for p in planners]
    return [f"{label(p)} ({n} runs)" for p, n in zip(planners, runs)]


def _colors(planners: list[str]) -> dict[str, Any]:
    cmap = _plt().get_cmap("tab10")
    return {p: cmap(i % 10) for i, p in enumerate(planners)}


def _grid(n: int, ncols: int = 3, w: float = 4.2, h: float = 3.2):
    plt = _plt()
    ncols = max(1, min(ncols, n))
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(w * ncols, h * nrows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:n])


def time_boxplots(df: pd.DataFrame, path: Path) -> None:
    scen = sorted(df["scenario"].unique())
    planners = sorted(df["planner"].unique())
    fig, axes = _grid(len(scen))
    for ax, s in zip(axes, scen):
        g = df[df["scenario"] == s]
        data = [g.loc[g["planner"] == p, "time_eff"].dropna().clip(lower=1e-4).to_numpy() for p in planners]
        ax.boxplot([d if len(d) else [np.nan] for d in data], tick_labels=_labels(g, planners), showfliers=False)
        rng = np.random.default_rng(0)
        for i, p in enumerate(planners, start=1):
            gp = g[g["planner"] == p]
            x = i + rng.uniform(-0.15, 0.15, len(gp))
            solved = gp["solved"].to_numpy()
            t = gp["time_eff"].clip(lower=1e-4).to_numpy()
            ax.plot(x[solved], t[solved], ".", color="tab:blue", ms=4, alpha=0.7)
            ax.plot(x[~solved], t[~solved], "x", color="tab:red", ms=5, alpha=0.8)
        for b in g["budget_s"].unique():
            ax.axhline(b, ls="--", lw=0.8, color="0.5")
        ax.set_yscale("log")
        t_all = g["time_eff"].dropna().clip(lower=1e-4)
        if len(t_all):  # a decade of room even when every run sits at the budget
            ax.set_ylim(min(t_all.min(), g["budget_s"].max() / 10) / 1.5, max(t_all.max(), g["budget_s"].max()) * 1.5)
        ax.set_title(s)
        ax.set_ylabel("time [s]")
        _slanted_labels(ax)
    fig.tight_layout()
    save_figure(fig, path)


def _solved_curves(ax, g: pd.DataFrame, planners: list[str], colors: dict[str, Any], tmin: float, tmax: float,
                   ylabel: str = "share solved by t") -> None:
    """One step curve per planner: the share of the runs of ``g`` solved by time t."""
    for p, text in zip(planners, _labels(g, planners)):
        gp = g[g["planner"] == p]
        if not len(gp):
            continue
        t = np.sort(gp.loc[gp["solved"], "time_s"].clip(lower=tmin).to_numpy())
        share = np.arange(1, len(t) + 1) / len(gp)
        ax.step(np.r_[tmin, t, tmax], np.r_[0.0, share, share[-1] if len(share) else 0.0], where="post",
                color=colors[p], label=text)
    ax.set_xscale("log")
    from matplotlib.ticker import NullFormatter

    ax.xaxis.set_minor_formatter(NullFormatter())  # under a decade of range, minor labels overlap
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel(ylabel)


def _time_range(df: pd.DataFrame) -> tuple[float, float]:
    tmin = max(1e-4, float(df.loc[df["solved"], "time_s"].min()) if df["solved"].any() else 1e-3)
    return tmin, float(df["budget_s"].max())


def success_vs_time(df: pd.DataFrame, path: Path) -> None:
    scen = ["all scenarios"] + sorted(df["scenario"].unique())
    planners = sorted(df["planner"].unique())
    colors = _colors(planners)
    fig, axes = _grid(len(scen))
    tmin, tmax = _time_range(df)
    for ax, s in zip(axes, scen):
        _solved_curves(ax, df if s == "all scenarios" else df[df["scenario"] == s], planners, colors, tmin, tmax)
        ax.set_title(s)
    axes[0].legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    save_figure(fig, path)


def solved_within_t(df: pd.DataFrame, family: str, path: Path) -> None:
    """The fraction of a family's instances (runs, with several seeds) solved within t, one curve per planner."""
    planners = sorted(df["planner"].unique())
    g = df[df["family"] == family]
    fig, axes = _grid(1, w=5.0, h=3.6)
    tmin, tmax = _time_range(df)
    _solved_curves(axes[0], g, planners, _colors(planners), tmin, tmax, ylabel="fraction of instances solved")
    axes[0].set_title(f"{family}: solved within t ({g['scenario'].nunique()} instances)")
    axes[0].legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    save_figure(fig, path)


def quality_boxplots(df: pd.DataFrame, path: Path) -> None:
    scen = sorted(df["scenario"].unique())
    planners = sorted(df["planner"].unique())
    fig, axes = _grid(len(scen))
    for ax, s in zip(axes, scen):
        g = df[(df["scenario"] == s) & df["solved"]]
        data = [g.loc[g["planner"] == p, "quality"].dropna().to_numpy() for p in planners]
        ax.boxplot([d if len(d) else [np.nan] for d in data], tick_labels=_labels(df[df["scenario"] == s], planners))
        ax.axhline(1.0, ls="--", lw=0.8, color="0.5")
        ax.set_title(s)
        ax.set_ylabel("quality (sweep / lower bound)")
        _slanted_labels(ax)
    fig.tight_layout()
    save_figure(fig, path)


def quality_vs_time(df: pd.DataFrame, path: Path) -> None:
    """Quality against time of the solved runs, one panel per scenario, one colour per planner.

    A large marker sits at each planner's median time and median quality over its solved runs
    (the report's medians count an unsolved run at its budget; here only paths are compared).  An
    optimizing planner returns its path at the end of its budget, so its runs are drawn there
    (its ``time_s`` is to its first solution, whose quality is another one).
    """
    scen = sorted(df["scenario"].unique())
    planners = sorted(df["planner"].unique())
    colors = _colors(planners)
    fig, axes = _grid(len(scen))
    tmin, tmax = _time_range(df)
    for ax, s in zip(axes, scen):
        g = df[(df["scenario"] == s) & df["solved"]]
        for p, text in zip(planners, _labels(df[df["scenario"] == s], planners)):
            gp = g[g["planner"] == p].dropna(subset=["quality"])
            if not len(gp):
                continue
            t = path_times(gp).clip(lower=tmin)
            ax.plot(t, gp["quality"], ".", color=colors[p], ms=3, alpha=0.35)
            ax.plot(t.median(), gp["quality"].median(), "o", color=colors[p], ms=8, mec="k", mew=0.8, label=text)
        ax.axhline(1.0, ls="--", lw=0.8, color="0.5")
        ax.set_xscale("log")
        ax.set_xlim(tmin / 1.5, tmax * 1.5)
        ax.set_title(s)
        ax.set_xlabel("time to the path [s]")
        ax.set_ylabel("quality (sweep / lower bound)")
        if ax.get_legend_handles_labels()[0]:  # a panel where no planner solved a run has none
            ax.legend(fontsize=6, loc="upper right")
    fig.tight_layout()
    save_figure(fig, path)


def quality_over_time(df: pd.DataFrame, title: str, path: Path, points: int = 200) -> None:
    """Median best-so-far quality against time per planner, with its 95% order-statistic band, and
    the fraction of runs holding a path beneath (``df``: the runs of one family or scenario)."""
    plt = _plt()
    planners = sorted(df["planner"].unique())
    colors = _colors(planners)
    firsts = [p[0][0] for p in df["progress"] if p]
    tmax = float(df["budget_s"].max()) * 1.05
    tmin = max(1e-4, min(firsts) if firsts else 1e-3)
    times = np.geomspace(tmin, max(tmax, tmin * 10), points)
    fig, (ax, below) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True, gridspec_kw={"height_ratios": [3, 1.2]})
    tops = []
    for p, text in zip(planners, _labels(df, planners)):
        g = df[df["planner"] == p]
        held = np.sort(np.array([best_so_far(pr, times) for pr in g["progress"]]), axis=0)  # runs x times
        median = np.median(held, axis=0)
        shown = np.isfinite(median)
        ax.plot(times, np.where(shown, median, np.nan), color=colors[p], label=text, lw=1.6)
        ranks = median_ranks(len(g))
        if ranks is not None and shown.any():
            lo, hi = held[ranks[0]], held[ranks[1]]
            ax.fill_between(times, np.where(shown, lo, np.nan), np.where(shown, hi, np.nan), color=colors[p],
                            alpha=0.18, lw=0)
        tops.append(float(np.nanmax(np.where(shown, median, np.nan))) if shown.any() else np.nan)
        below.step(times, np.isfinite(held).mean(axis=0), where="post", color=colors[p])
    top = np.nanmax(tops) if np.isfinite(tops).any() else 2.0
    ax.set_ylim(0.98, max(1.1, top * 1.15))  # an infinite upper bound runs off the top
    ax.axhline(1.0, ls="--", lw=0.8, color="0.5")
    ax.set_xscale("log")
    ax.set_ylabel("best quality so far (median, 95% CI)")
    ax.set_title(title)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper right")
    below.set_ylim(-0.02, 1.02)
    below.set_xlabel("time t [s]")
    below.set_ylabel("fraction solved")
    fig.tight_layout()
    save_figure(fig, path)


def gallery(df: pd.DataFrame, out: Path) -> dict[str, str]:
    """One PNG per scenario: a panel per planner with its best valid path.  Needs DIR/scenarios and DIR/paths."""
    plt = _plt()
    written = {}
    planners = sorted(df["planner"].unique())
    for s in sorted(df["scenario"].unique()):
        try:
            scenario = load(out / "scenarios" / f"{s}.json")
        except Exception:  # noqa: BLE001 - no scenario copy (hand-made runs.jsonl): no gallery for it
            continue
        g = df[(df["scenario"] == s) & df["valid"]]
        rel = f"gallery/{s}.png"
        files = [out / f for f in g.get("path_file", pd.Series(dtype=object)) if isinstance(f, str)]
        if (out / rel).is_file() and files and not any(f.is_file() for f in files):
            written[s] = rel  # the path dumps are not kept (committed results): keep the figure made with them
            continue
        fig0, ax0 = new_axes(scenario, 4.2)  # for the aspect ratio of one panel
        w, h = fig0.get_size_inches()
        plt.close(fig0)
        ncols = min(3, len(planners))
        nrows = math.ceil(len(planners) / ncols)
        fig, axes = plt.subplots(nrows, ncols, figsize=(w * ncols, h * nrows), squeeze=False)
        for ax in axes.flat[len(planners):]:
            ax.set_visible(False)
        for ax, p in zip(axes.flat, planners):
            draw_scenario(ax, scenario, title=False)
            gp = g[g["planner"] == p]
            best = gp.sort_values("quality", na_position="last").head(1)
            title = f"{label(p)}: no valid path"
            if len(best) and isinstance(best.iloc[0].get("path_file"), str):
                r = best.iloc[0]
                try:
                    draw_path(ax, scenario, load_path(out / r["path_file"]).waypoints)
                    title = f"{label(p)}: quality {r['quality']:.3g} (seed {int(r['seed'])})"
                except Exception:  # noqa: BLE001 - a missing path file only loses a drawing
                    title = f"{label(p)}: path file missing"
            ax.set_title(title, fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
        fig.suptitle(s)
        save_figure(fig, out / rel, dpi=100)
        written[s] = rel
    return written


def make_plots(df: pd.DataFrame, out_dir: str | Path) -> dict[str, Any]:
    """Every figure.  Instances of a family are pooled into one panel per family (a family of 50
    instances is one box, not 50) and its gallery shows one example, the instance of lowest seed."""
    out = Path(out_dir)
    plots = {"time": "time_boxplots.png", "success vs time": "success_vs_time.png", "quality": "quality_boxplots.png",
             "quality vs time": "quality_vs_time.png"}
    family = df["family"].astype(str) if "family" in df else pd.Series("", index=df.index)
    pooled = df.assign(scenario=family.where(family != "", df["scenario"]))
    time_boxplots(pooled, out / plots["time"])
    success_vs_time(pooled, out / plots["success vs time"])
    quality_boxplots(pooled, out / plots["quality"])
    quality_vs_time(pooled, out / plots["quality vs time"])
    per_family, examples, family_quality, scenario_quality = {}, {}, {}, {}
    for fam in sorted(set(family) - {""}):
        rel = f"families/{fam}_solved_within_t.png"
        solved_within_t(df, fam, out / rel)
        per_family[fam] = rel
        g = df[family == fam]
        examples[fam] = str(g.sort_values(["instance_seed", "scenario"]).iloc[0]["scenario"])
        if "progress" in g:
            family_quality[fam] = f"families/{fam}_quality_over_time.png"
            quality_over_time(g, f"{fam}: quality over time ({g['scenario'].nunique()} instances)",
                              out / family_quality[fam])
    for s in sorted(df.loc[family == "", "scenario"].unique()) if "progress" in df else []:
        scenario_quality[s] = f"quality_over_time_{s}.png"
        quality_over_time(df[df["scenario"] == s], f"{s}: quality over time", out / scenario_quality[s])
    shown = df[(family == "") | df["scenario"].isin(examples.values())]
    return {"plots": plots, "gallery": gallery(shown, out), "families": per_family, "family_examples": examples,
            "family_quality": family_quality, "scenario_quality": scenario_quality}


__all__ = ["make_plots", "time_boxplots", "success_vs_time", "solved_within_t", "quality_boxplots", "quality_vs_time",
           "quality_over_time",
           "path_times", "gallery", "label"]
