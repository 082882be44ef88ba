"""The paper reproduction: the claims of Wang & Li beside what ``results/paper/runs.csv`` measured.

``python -m bench.paper DIR`` (after ``wsplan bench --suite paper ... --out DIR``; ``make paper``
does both) writes ``DIR/claims.md`` and the figures ``DIR/fig_*.png``.  Every number in
``claims.md`` is computed here from ``DIR/runs.csv``; the figures re-run wsplan on the suite's own
scenario files (deterministic) to draw what the paper draws.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

import scenarios as sc
from scenarios.plot import draw_robot, draw_scenario, save_figure

from .report import fmt as _fmt

PRM_SAMPLES = "prm+max_samples=4000"
SAMPLING = ("prm", "prmstar", "rrt", "rrtconnect")
WORKSPACE = ("wsplan", "wsplan_paper")  # the default planner and the paper's pipeline alone
FAR_FEWER = 10  # claim 4: "far fewer" read as at least this many times fewer


# ----------------------------------------------------------------------------- helpers


def _pct(x) -> str:
    return "–" if x is None or not math.isfinite(x) else f"{100 * x:.0f}%"


def _col(df: pd.DataFrame, name: str) -> pd.Series:
    return df[name] if name in df.columns else pd.Series(np.nan, index=df.index)


def _time_at_budget(df: pd.DataFrame) -> pd.Series:
    """Time of a run, counting an unsolved run at its budget (as the report does)."""
    return np.where(df["solved"], df["time_s"], df["budget_s"])


def load(dirpath: Path) -> tuple[pd.DataFrame, dict[str, sc.Scenario]]:
    runs = pd.read_csv(dirpath / "runs.csv").copy()  # copy: one block, so added columns are cheap
    runs["solved"] = runs["solved"].astype(str).str.lower().eq("true")
    scen = {}
    for f in sorted((dirpath / "scenarios").glob("*.json")):
        s = sc.load(f)
        scen[s.name] = s
    runs["links"] = runs["scenario"].map(lambda n: scen[n].robot.n_links if n in scen else np.nan)
    runs["narrow"] = runs["scenario"].map(lambda n: "narrow_passage" in scen[n].tags if n in scen else False)
    return runs, scen


def _workspace(runs: pd.DataFrame) -> list[str]:
    """The workspace pipelines that have rows, default first."""
    return [p for p in WORKSPACE if p in set(runs["planner"])]


def summary(df: pd.DataFrame) -> dict[str, float]:
    return {
        "runs": len(df),
        "success": float(df["solved"].mean()) if len(df) else math.nan,
        "time": float(np.median(_time_at_budget(df))) if len(df) else math.nan,
        "quality": float(df.loc[df["solved"], "quality"].median()) if df["solved"].any() else math.nan,
    }


# ----------------------------------------------------------------------------- the claims


def claims(runs: pd.DataFrame, scen: dict[str, sc.Scenario]) -> list[str]:
    out: list[str] = []
    env1 = [n for n, s in scen.items() if "env1" in s.tags]
    # 1. narrow passage, env1
    out.append("### 1. Narrow passage (Fig. env1): PRM with 4000 samples finds no path; the workspace method takes "
               "a fraction of a second\n")
    for name in env1:
        prm = runs[(runs["planner"] == PRM_SAMPLES) & (runs["scenario"] == name)]
        ps = summary(prm)
        milestones = _col(prm, "stat_graph_vertices")
        prm_budget = prm["budget_s"].max() if len(prm) else "–"
        out.append(f"* `{name}`, PRM stopped at 4000 milestones or its {prm_budget} s budget: "
                   f"solved {_pct(ps['success'])} of {ps['runs']} runs, median milestones {_fmt(milestones.median())}, "
                   f"median time {_fmt(ps['time'])} s.")
        verdicts = []
        for w_name in _workspace(runs):
            wsum = summary(runs[(runs["planner"] == w_name) & (runs["scenario"] == name)])
            out.append(f"* {w_name} on `{name}`: solved {_pct(wsum['success'])} of {wsum['runs']} runs, median time "
                       f"{_fmt(wsum['time'])} s, median quality {_fmt(wsum['quality'])}.")
            agree = (ps["success"] < 0.5) and (wsum["success"] >= 0.5) and (wsum["time"] < 1.0)
            verdicts.append(f"{w_name} {'agrees' if agree else 'does not agree'}")
        for p in SAMPLING:
            d = summary(runs[(runs["planner"] == p) & (runs["scenario"] == name)])
            out.append(f"  * {p}: solved {_pct(d['success'])} of {d['runs']}, median time {_fmt(d['time'])} s")
        out.append(f"* **Verdict:** {'; '.join(verdicts)} (rule: PRM with 4000 samples solves under half of the runs, "
                   "the workspace pipeline at least half, in a median under 1 s) — see `time_boxplots.png`, "
                   "`fig_env1.png`. Note the paper's 'many minutes' for 4000 samples: with our compiled checker PRM "
                   f"places them in {_fmt(_col(prm, 'time_s').median())} s (median).\n")
    # 2. open space
    openw = runs[~runs["narrow"]]
    out.append("### 2. Open space: sampling planners find a solution fast; PRM* needs time to reach the workspace "
               "method's quality\n")
    out.append("| planner | runs | success | median time s | median quality (end of budget) |")
    out.append("|---|---|---|---|---|")
    for p in _workspace(runs) + list(SAMPLING):
        d = summary(openw[openw["planner"] == p])
        out.append(f"| {p} | {d['runs']} | {_pct(d['success'])} | {_fmt(d['time'])} | {_fmt(d['quality'])} |")
    pstar = openw[openw["planner"] == "prmstar"]
    first_t = _col(pstar, "stat_first_solution_time_s").median()
    wq, pq = summary(openw[openw["planner"] == "wsplan"])["quality"], summary(pstar)["quality"]
    if not math.isfinite(pq):
        verdict = "not measured"
    elif math.isfinite(wq) and pq >= wq * 0.97:
        verdict = "agrees"
    else:
        verdict = "partly: PRM* reaches a better quality than wsplan"
    out.append(f"\nPRM*'s median first solution comes after {_fmt(first_t)} s; after its full budget its median "
               f"quality is {_fmt(pq)} against wsplan's {_fmt(wq)} (lower is better, 1 = the per-key-point disc "
               "lower bound). "
               f"**Verdict:** {verdict} — see `quality_boxplots.png`.\n")
    # 3. convergence
    out.append("### 3. The coordination converges in fewer than 10 iterations for 4R and 6R arms (Fig. x-r-path)\n")
    out += convergence_claim(runs)
    out += states_claim(runs)
    out += reversal_claim(runs, scen)
    return out


def states_claim(runs: pd.DataFrame) -> list[str]:
    """Claim 4 from the runs: the workspace pipelines' intermediate states against the sampling
    planners' graph vertices, with a verdict by a stated rule.  What a sampling planner *needed* is
    its vertex count in solved runs; an unsolved run's count is a lower bound, kept when the
    planner solved nothing; a tree of at most 2 vertices (no motion out of the start was ever
    valid) says nothing about samples and is left out.  It agrees where every workspace pipeline
    uses at least ``FAR_FEWER`` times fewer states than every such sampling count."""
    out = ["### 4. The workspace method needs far fewer intermediate states than PRM/RRT need samples\n"]
    mine = _workspace(runs)
    graphs = ("prm", "rrt", "rrtconnect")
    out.append("| scenario | " + " | ".join(f"{p} intermediate states (median)" for p in mine) + " | "
               + " | ".join(f"{p} graph vertices (median of solved runs)" for p in graphs)
               + " | samples / states |")
    out.append("|---|" + "---|" * (len(mine) + len(graphs) + 1))
    ratios: dict[str, float] = {}
    for name in sorted(runs["scenario"].unique()):
        here = runs[runs["scenario"] == name]
        states = [_col(here[here["planner"] == p], "stat_intermediate_states").median() for p in mine]
        needed = []
        row = [_fmt(x) for x in states]
        for p in graphs:
            d = here[here["planner"] == p]
            v = _col(d, "stat_graph_vertices")
            solved_v = v[d["solved"]].dropna()
            if len(solved_v):
                needed.append(float(solved_v.median()))
                row.append(_fmt(needed[-1]))
            elif len(v.dropna()) and v.median() > 2:
                needed.append(float(v.median()))
                row.append(f"≥ {_fmt(needed[-1])} (none solved)")
            else:
                row.append(f"{_fmt(v.median())} (tree never grew)")
        finite = [x for x in states if math.isfinite(x)]
        if finite and needed:
            ratios[name] = min(needed) / max(max(finite), 1.0)
        row.append(f"{_fmt(ratios[name])}×" if name in ratios else "–")
        out.append(f"| {name} | " + " | ".join(row) + " |")
    far = sorted(n for n, r in ratios.items() if r >= FAR_FEWER)
    near = sorted(n for n, r in ratios.items() if r < FAR_FEWER)
    if not ratios:
        verdict = "not measured (no scenario has both counts)"
    elif not near:
        verdict = "agrees"
    elif far:
        verdict = f"partly: at least {FAR_FEWER}× fewer on {', '.join(far)}; not on {', '.join(near)}"
    else:
        verdict = "does not agree"
    out.append(f"\nThe ratio is the sampling planners' smallest count over the workspace pipelines' largest. "
               f"**Verdict:** {verdict} (rule: at least {FAR_FEWER}× fewer states than samples on every scenario). "
               "A tree of 1 or 2 vertices after the whole budget means that no motion out of the start (or goal) "
               "was ever valid: the chain sits in a corridor where only motions along the corridor axis are free.\n")
    return out


def _reversed(d: pd.DataFrame, planner: str) -> pd.Series:
    """Which solved runs of a workspace pipeline turned the chain around: the default planner's
    path came from a turn (``stat_solved_by`` ``turn...``), the paper pipeline's from its in-place
    reversal at the goal (``stat_reversal_kind``)."""
    if planner == "wsplan_paper":
        return _col(d, "stat_reversal_kind").astype(str).eq("in_place_at_goal") & d["solved"]
    return _col(d, "stat_solved_by").astype(str).str.startswith("turn") & d["solved"]


def reversal_claim(runs: pd.DataFrame, scen: dict[str, sc.Scenario]) -> list[str]:
    """Claim 5 from the runs: on the scenarios tagged ``reversal``, how many runs of each workspace
    pipeline solve them and how many of those turn the chain around.  It agrees when every pipeline
    solves each such scenario in at least half of its runs and every solved run turns."""
    out = ["### 5. The corridor case needs an in-place reversal near the goal\n"]
    verdicts = []
    corridors = [n for n, s in scen.items() if "reversal" in s.tags]
    for planner in _workspace(runs):
        agree, seen = True, False
        for name in corridors:
            d = runs[(runs["planner"] == planner) & (runs["scenario"] == name)]
            if not len(d):
                continue
            seen = True
            turned, solved = int(_reversed(d, planner).sum()), int(d["solved"].sum())
            how = _col(d, "stat_solved_by").dropna().astype(str).value_counts().to_dict()
            out.append(f"* `{name}`, {planner}: solved {solved} of {len(d)} runs, {turned} of them turning the chain "
                       "around (`stat_solved_by`: " + (", ".join(f"{k} × {v}" for k, v in how.items()) or "–") + ")")
            agree &= solved >= len(d) / 2 and turned == solved
        if seen:
            verdicts.append(f"{planner} {'agrees' if agree else 'does not agree'}")
    verdict = "; ".join(verdicts) or "not measured"
    out.append(f"* **Verdict:** {verdict} (rule, per pipeline: it solves each corridor case in at least half of its "
               "runs, and every solved run turns the chain around). The paper turns the chain in place at the "
               "goal, as `wsplan_paper` does; the default planner turns at a roomy spot on the way, because the goal "
               "of a dead-end corridor has no room to turn (the env1-like goal slot here is closed at its far end). "
               "The path and its intermediate states: `fig_env1.png`.\n")
    return out


NOT_MEASURED = (
    ("Lemma 1: a link whose end points follow collision-free simple paths sweeps no obstacle (2D)",
     "not relied on: the judge certifies every motion of every path by conservative advancement instead, so the "
     "lemma's conclusion is checked on each path rather than assumed"),
    ("The coordinated paths are smooth curves (Fig. x-r-path)",
     "no smoothness measure is recorded; `fig_convergence.png` shows the 4R and 6R paths for a visual check only"),
    ("The Hessian of the Lagrangian stays positive semi-definite, so the process always converges",
     "not computed; claim 3 reports how many stretches stop at the iteration cap instead"),
    ("\"Without consuming much memory\"",
     "each run's peak RSS is recorded (`peak_rss_mb` in `runs.csv`) but is dominated by the interpreter and the "
     "libraries loaded in its fresh process, so it does not measure the planner's own memory"),
    ("The 3D discussion (visibility-like shortest paths, swept surfaces)",
     "the benchmark is planar: every scenario is a 2D workspace"),
    ("Velocity and smoothness constraints beyond the distance constraint (Section 4)",
     "the experiments of the paper and of this benchmark use the distance constraints only; the no-side-slip "
     "velocity constraint is reproduced separately (Section 4.2 below)"),
)


def not_measured() -> list[str]:
    """The paper's claims this benchmark does not re-measure, each with its reason."""
    return (["## Claims not re-measured", ""] + [f"* **{claim}**: {why}." for claim, why in NOT_MEASURED] + [""])


def convergence_claim(runs: pd.DataFrame, limit: int = 10) -> list[str]:
    """Claim 3 from the runs: iterations per coordinated stretch of each workspace pipeline (``wsplan``,
    ``wsplan_paper``), how many runs record them, and a verdict by a stated rule: it agrees when the
    median stretch of every pipeline and chain length converges in fewer than ``limit`` iterations.
    Runs made before the per-stretch field existed only record each run's slowest coordination
    (``stat_optimizer_iterations_max``), which is reported beside it but decides nothing."""
    out: list[str] = []
    medians: list[float] = []
    for planner in [p for p in ("wsplan", "wsplan_paper") if p in set(runs["planner"])]:
        d = runs[runs["planner"] == planner]
        per_run = _col(d, "stat_stretch_iterations_median")
        slowest = _col(d, "stat_stretch_iterations_max")
        stretches = _col(d, "stat_coordinated_stretches")
        unconverged = _col(d, "stat_unconverged_stretches")
        covered = per_run.notna()
        out.append(f"* `{planner}`: iterations per stretch are recorded in {int(covered.sum())} of its {len(d)} runs.")
        for n in sorted(d["links"].dropna().unique()):
            sel = covered & (d["links"] == n)
            old = _col(d, "stat_optimizer_iterations_max")[(d["links"] == n)].dropna()
            if sel.any():
                medians.append(float(per_run[sel].median()))
                out.append(f"  * {int(n)} links: median iterations per stretch {_fmt(medians[-1])} (median over "
                           f"runs of each run's median); the slowest stretch of a run: median "
                           f"{_fmt(slowest[sel].median())}, max {_fmt(slowest[sel].max())}; "
                           f"{_fmt(stretches[sel].sum())} stretches, "
                           f"{_fmt(unconverged[sel].sum())} stopped at the iteration cap.")
            elif len(old):
                out.append(f"  * {int(n)} links: no per-stretch record; the slowest coordination of each run needed "
                           f"median {_fmt(old.median())}, max {_fmt(old.max())} iterations over {len(old)} runs.")
    if not medians:
        verdict = ("not measured: no run records iterations per stretch (runs made before the field existed; "
                   "re-run `make paper`)")
    elif max(medians) < limit:
        verdict = f"agrees (rule: the median stretch converges in fewer than {limit} iterations, for every pipeline " \
                  f"and chain length; the largest such median is {_fmt(max(medians))})"
    else:
        verdict = f"does not agree (the median stretch needs {_fmt(max(medians))} iterations somewhere, against " \
                  f"{limit})"
    out.append(f"* **Verdict:** {verdict}; open-space stretches: `fig_convergence.png`.\n")
    return out


def headline(runs: pd.DataFrame) -> list[str]:
    planners = [p for p in WORKSPACE + SAMPLING + (PRM_SAMPLES,) if p in set(runs["planner"])]
    lines = ["| scenario | " + " | ".join(planners) + " |", "|---|" + "---|" * len(planners)]
    for name in sorted(runs["scenario"].unique()):
        cells = []
        for p in planners:
            d = summary(runs[(runs["scenario"] == name) & (runs["planner"] == p)])
            cells.append(f"{_pct(d['success'])} · {_fmt(d['time'])} s · q {_fmt(d['quality'])}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return lines


# ----------------------------------------------------------------------------- figures


def fig_env1(scen: dict[str, sc.Scenario], out: Path) -> None:
    from wsplan.figures.layers import plot_plan
    from wsplan.pipelines.default import plan

    for name, s in scen.items():
        if "env1" in s.tags:
            result = plan(s, 10.0, 1, record_trace=True)
            plot_plan(s, result, out / "fig_env1.png")
            return


def fig_convergence(out: Path) -> None:
    """4R and 6R optimized paths from straight-line initial paths, and the violation per iteration."""
    import matplotlib.pyplot as plt

    from wsplan.core.keypoints import KeypointTree
    from wsplan.realize.coordination import CoordinationOptions, coordinate_stretches

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    for ax, n in zip(axes[:2], (4, 6)):
        robot = sc.Robot(tuple([1.0] * n), 0.2)
        chain = sc.PlanarChain(robot)
        qa = np.r_[1.0, 1.0, 0.3, [0.4] * (n - 1)]
        qb = np.r_[5.0, 3.5, 2.4, [-0.3] * (n - 1)]
        S = coordinate_stretches(chain.keypoints(qa), chain.keypoints(qb), KeypointTree.chain(robot), robot.delta,
                                 CoordinationOptions())
        P = S.P
        cmap = plt.get_cmap("viridis")
        for k in range(n + 1):
            straight = np.stack([P[0, k], P[-1, k]])
            ax.plot(straight[:, 0], straight[:, 1], ":", color="0.6", lw=0.8)
            ax.plot(P[:, k, 0], P[:, k, 1], "-", color=cmap(k / n), lw=1.4)
        ax.set_aspect("equal")
        lo, hi = P.reshape(-1, 2).min(axis=0) - 0.5, P.reshape(-1, 2).max(axis=0) + 0.5
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        for i in np.linspace(0, len(P) - 1, 6).astype(int):
            q = chain.from_keypoints(P[i])[0]
            draw_robot(ax, chain, q, "tab:blue", alpha=0.4, lw_scale=0.4)
        ax.set_title(f"{n}R: straight lines (dotted) → optimized\n{S.iterations} iterations, {len(P)} samples",
                     fontsize=10)
        axes[2].semilogy(range(len(S.violations) + 1), [S.initial_violation] + S.violations, "o-", label=f"{n}R")
    axes[2].axhline(CoordinationOptions().tol_frac * 0.05, color="0.5", ls="--", lw=0.8, label="tolerance")
    axes[2].set_xlabel("iteration")
    axes[2].set_ylabel("largest constraint violation")
    axes[2].legend()
    axes[2].set_title("violation per iteration")
    save_figure(fig, out / "fig_convergence.png")


def fig_self_crossing(out: Path) -> None:
    """A folded 3-link arm: straight-line coordination crosses links; wsplan's unfolded state avoids it."""
    import matplotlib.pyplot as plt

    from wsplan.core.keypoints import KeypointTree
    from wsplan.realize.coordination import CoordinationOptions, coordinate_stretches

    s = sc.from_json({
        "format": "wsplan-scenario/1", "name": "folded", "bounds": [0, 0, 8, 8], "obstacles": [],
        "robot": {"kind": "planar_chain", "links": [1.0, 1.0, 1.0], "width": 0.2, "base": "mobile"},
        "start": {"base": [3.5, 4.0], "angles": [0.0, 2.8, -2.8]},
        "goal": {"base": [3.5, 4.0], "angles": [0.0, -2.8, 2.8]}})
    chain = sc.PlanarChain(s.robot)
    world = sc.World(s)
    S = coordinate_stretches(chain.keypoints(s.start), chain.keypoints(s.goal), KeypointTree.chain(s.robot),
                             s.robot.delta, CoordinationOptions())
    before = chain.from_keypoints(S.P, reference=s.start)
    bad = ~world.is_valid_batch(before)
    import time

    from wsplan.realize.subdivision import Realizer, SubdivisionOptions
    from wsplan.states.find_next_state import FNSOptions, KeypointSpace

    # the subdivision stage on this one stretch, as the planner runs it: it detects the crossing
    # and inserts an unfolded intermediate state (carpenter's-rule style)
    tree = KeypointTree.chain(s.robot).with_root(0)
    realizer = Realizer(world, tree, KeypointSpace(world, 0.01), sc.disc_roadmap(s, conservative=True).shortest_path,
                        CoordinationOptions(), FNSOptions(), SubdivisionOptions(), None, {}, time.perf_counter() + 10)
    res = realizer.run(chain.keypoints(np.stack([s.start, s.goal])), s.start, s.goal)
    result = sc.finalize(s, res.ok, res.waypoints, 0.0, 0.0, 0, {"self_collision_fixes": res.self_collision_fixes})
    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    for ax, (Q, title) in zip(axes, ((before, f"straight-line coordination: {int(bad.sum())} self-crossing states"),
                                     (sc.PlanarChain(s.robot).densify(result.waypoints) if result.solved else before,
                                      f"wsplan: {result.status}, {result.stats.get('self_collision_fixes', 0)} "
                                      "unfolded state(s) added"))):
        draw_scenario(ax, s, title=False)
        for i in np.linspace(0, len(Q) - 1, 9).astype(int):
            color = "tab:red" if not world.is_valid(Q[i]) else "tab:blue"
            draw_robot(ax, chain, Q[i], color, alpha=0.45)
        ax.set_xlim(1.0, 7.0)
        ax.set_ylim(1.5, 6.5)
        ax.set_title(title, fontsize=9)
    save_figure(fig, out / "fig_self_crossing.png")


# ----------------------------------------------------------------------------- main


def invocations(dirpath: Path) -> list[str]:
    """How the runs were made, from environment.json: one line per ``wsplan bench`` invocation."""
    import json

    try:
        env = json.loads((dirpath / "environment.json").read_text())
    except (OSError, ValueError):
        return []
    out = [f"* {inv.get('started_at', '?')}: `wsplan bench` with {', '.join(inv.get('planners', []))} "
           f"({inv.get('jobs', '?')} pinned workers)" for inv in env.get("invocations", [])]
    if len(out) > 1:
        out.append("* Runs of different invocations were not interleaved, so machine drift between them is not "
                   "shuffled away as DESIGN.md's fairness rule asks; `make paper` into an empty folder runs them all "
                   "in one shuffled run.")
    return out


def companion_sections(dirpath: Path) -> list[str]:
    """Sections for the reports other scripts write into this folder, so regenerating
    ``claims.md`` keeps them: ``nonholonomic.md`` (``python -m bench.nonholonomic``: linked, with its
    verdict lines) and ``ablations.md`` (``python -m bench.experiments.ablations``: embedded, its
    headings one level down)."""
    lines: list[str] = []
    nonholonomic = dirpath / "nonholonomic.md"
    if nonholonomic.is_file():
        text = nonholonomic.read_text().splitlines()
        verdicts = [t for t in text if t.startswith("**Verdict")] + [""]
        verdicts += [t.split(" (rule:")[0] for t in text if t.startswith("* *")]
        lines += ["## Section 4.2: the nonholonomic constraint", "",
                  "Reproduced in [`nonholonomic.md`](nonholonomic.md) (figure `fig_nonholonomic.png`, made by "
                  "`python -m bench.nonholonomic --out results/paper`; every verdict there is computed from the runs "
                  "by a stated rule).", ""] + verdicts + [""]
    ablations = dirpath / "ablations.md"
    if ablations.is_file():
        body = ablations.read_text().splitlines()
        if body and body[0].startswith("# "):
            body = body[1:]
        lines += ["## Ablations", "",
                  "From [`ablations.md`](ablations.md): the `ablations.md` that `python -m bench.experiments.ablations "
                  "--out DIR` writes, copied here."] + [("#" + t) if t.startswith("#") else t for t in body] + [""]
    return lines


def write(dirpath: Path, figures: bool = True, note: str = "") -> Path:
    runs, scen = load(dirpath)
    lines = ["# Reproducing the paper's comparison", "",
             "Wang & Li, *Planning through Workspace Constraint Satisfaction and Optimization*: each claim of the "
             "paper beside what this benchmark measured. Every number below is computed by `bench/paper.py` from "
             "`runs.csv` in this folder; the full tables are in `report.md`.", "",
             f"{len(runs)} runs: {runs['scenario'].nunique()} scenarios × {runs['planner'].nunique()} planners × up to "
             f"{runs['seed'].nunique()} seeds; budgets {sorted(runs['budget_s'].unique().tolist())} s "
             "(30 s for scenarios tagged `narrow_passage`).", "",
             "Regenerate: `make paper` (runs `wsplan bench --suite paper ... --resume`, then "
             "`python -m bench.paper results/paper`).",
             ""]
    how = invocations(dirpath)
    caveats = dirpath / "caveats.md"  # what the runs cannot tell about themselves, kept with them
    if note:
        sc.atomic_write_text(caveats, note.strip() + "\n")
    caveat_lines = caveats.read_text().splitlines() if caveats.is_file() else []
    notes = [f"* {line.strip()}" for line in caveat_lines if line.strip()]
    if how or notes:
        lines += ["## How these runs were made", ""] + how + notes + [""]
    lines += ["## Headline (success · median time, unsolved counted at the budget · median quality)", ""]
    lines += headline(runs)
    lines += ["", "## The claims", ""]
    lines += claims(runs, scen)
    lines += not_measured()
    if figures:
        fig_env1(scen, dirpath)
        fig_convergence(dirpath)
        fig_self_crossing(dirpath)
    lines += companion_sections(dirpath)
    shown = [f for f in ("fig_env1.png", "fig_convergence.png", "fig_self_crossing.png") if (dirpath / f).is_file()]
    if shown:
        lines += ["## Figures", ""] + [f"![{f[4:-4]}]({f})\n" for f in shown]
    path = dirpath / "claims.md"  # README.md is written by hand: what was run, headline, verdicts
    sc.atomic_write_text(path, "\n".join(lines) + "\n")
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.paper", description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path, help="benchmark folder of the paper suite (holds runs.csv)")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--note", default="", help="a caveat about how the runs were made; kept in DIR/caveats.md")
    args = ap.parse_args(argv)
    if not (args.dir / "runs.csv").is_file():
        print(f"python -m bench.paper: {args.dir / 'runs.csv'}: missing (run wsplan bench --suite paper first)",
              file=sys.stderr)
        return 2
    print(f"wrote {write(args.dir, not args.no_figures, args.note)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
