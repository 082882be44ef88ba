"""The paper's Section 4.2 (nonholonomic constraint), reproduced: figure and verdict.

    python -m bench.nonholonomic [--out results/paper] [--iterations 200]

Runs :mod:`wsplan.analysis.nonholonomic` (the coordination's update plus the paper's no-side-slip velocity
update on a two-point Dubins-like body) from a straight initial path and perturbed ones, and writes

* ``fig_nonholonomic.png``: the single-step update for every initial slip angle (the paper's
  Fig. arm_opt), the (v, omega) scatter of every iteration per initial condition (the paper's
  Fig. vel_plot, right), the final paths and the flip-backs per iteration;
* ``nonholonomic.md``: the verdict on the paper's three statements (translation is unstable;
  the controls drift towards rotation and a turn-drive-turn; they oscillate between iterations),
  each decided by the stated rule from the computed numbers, and the numbers.

Both files are written whole to a temporary name and renamed.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from scenarios import atomic_write_text
from scenarios.plot import save_figure
from wsplan.analysis.nonholonomic import (
    Case,
    CaseSummary,
    NonholonomicOptions,
    NonholonomicRun,
    Verdict,
    body,
    decide,
    flip_backs,
    linearized_growth,
    run_case,
    single_step_fan,
    standard_cases,
    summarize,
)
from wsplan.realize.coordination import CoordinationOptions

VARIANTS = {
    "paper": "the update as derived (dC/dy1_dot = x1 - x2 - x2_dot dt)",
    "printed": "the gradient as printed in the paper (+ x2_dot dt)",
    "no objective": "no length objective (alpha = 0): side-slip update and distance constraint only",
}


def variant_options(name: str, iterations: int) -> NonholonomicOptions:
    opts = NonholonomicOptions(iterations=iterations)
    if name == "printed":
        return replace(opts, printed_gradient=True)
    if name == "no objective":
        return replace(opts, coord=CoordinationOptions(alpha=0.0))
    return opts


def run_all(iterations: int) -> dict[str, tuple[list[Case], list[NonholonomicRun], list[CaseSummary], Verdict, tuple]]:
    """Per variant: the cases, their runs and summaries, the verdict, and the linearized radii
    (along, across) at exact translation."""
    out = {}
    for name in VARIANTS:
        opts = variant_options(name, iterations)
        cases = standard_cases(opts.link)
        runs = [run_case(c, opts) for c in cases]
        summaries = [summarize(c, r, opts) for c, r in zip(cases, runs)]
        exact = next(c for c in cases if c.kind == "translation" and not c.noise)
        radii = linearized_growth(body((0.0, 0.0), 0.0, opts.link), exact.goal, opts)
        out[name] = (cases, runs, summaries, decide(summaries, across_radius=radii[1]), radii)
    return out


# ----------------------------------------------------------------------------- figure

V_LIM, W_LIM = (-0.5, 2.0), (-2.0, 2.0)


def _control_box(ax) -> None:
    ax.plot([0, 1, 1, 0], [1, 1, -1, -1], color="0.6", lw=0.8, ls="--")
    ax.plot([1, 1], [1, -1], "o", color="0.3", ms=4, label="Dubins corners (1, ±1)")
    ax.axhline(0, color="0.85", lw=0.6, zorder=0)
    ax.axvline(0, color="0.85", lw=0.6, zorder=0)
    ax.set_xlim(*V_LIM)
    ax.set_ylim(*W_LIM)
    ax.set_xlabel("v (scaled)")
    ax.set_ylabel("ω (scaled)")


def figure(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    cases, runs, summaries, _, _ = results["paper"]
    fig, axes = plt.subplots(2, 4, figsize=(19, 9.2))
    ax = axes[0, 0]
    phi = np.radians(np.linspace(-90, 90, 37))
    fan = single_step_fan(phi, step=0.25)
    sc = ax.scatter(fan.v, fan.omega, c=np.degrees(phi), cmap="coolwarm", s=22, zorder=3)
    fig.colorbar(sc, ax=ax, label="initial slip angle (deg)")
    _control_box(ax)
    ax.plot([1], [0], "k+", ms=12, mew=2, zorder=4, label="before the update (any angle: ω = 0)")
    ax.set_title("(a) one side-slip update of one step (paper Fig. arm_opt):\nupdated (v, ω) per initial slip angle",
                 fontsize=10)
    ax.legend(fontsize=7, loc="lower left")

    shown = ["translation + noise 0.1", "off-axis 5 deg", "off-axis 20 deg", "goal turned 30 deg", "sideways by 2 l"]
    slots = [axes[0, 1], axes[0, 2], axes[0, 3], axes[1, 0], axes[1, 1]]
    cmap = plt.get_cmap("viridis")
    for ax, name, letter in zip(slots, shown, "bcdef"):
        k = [c.name for c in cases].index(name)
        r, s = runs[k], summaries[k]
        its = len(r.v)
        for it in range(1, its):
            ax.scatter(r.v[it], r.omega[it], color=cmap(it / (its - 1)), s=6, alpha=0.5, lw=0)
        ax.scatter(r.v[0], r.omega[0], marker="x", color="tab:red", s=30, label="initial path", zorder=4)
        ax.scatter(r.v[-1], r.omega[-1], marker="o", facecolor="none", edgecolor="k", s=28,
                   label=f"iteration {its - 1}", zorder=5)
        _control_box(ax)
        outside = int(((r.v < V_LIM[0]) | (r.v > V_LIM[1]) | (r.omega < W_LIM[0]) | (r.omega > W_LIM[1])).sum())
        note = f"; {outside} of {r.v.size} points off the axes" if outside else ""
        ax.set_title(f"({letter}) {name}: (v, ω) of every step and iteration\n"
                     f"deviation x{_f(s.amplification)}, ends/middle turn {_f(s.ends_to_middle_last)}, "
                     f"flip-backs {_pct(s.flip_back_share)}\n{note.lstrip('; ')}", fontsize=9)
        ax.legend(fontsize=7, loc="lower left")
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, len(runs[0].v) - 1))
    fig.colorbar(sm, ax=axes[1, 1], label="iteration")

    ax = axes[1, 2]
    for name, color in (("off-axis 20 deg", "tab:blue"), ("goal turned 30 deg", "tab:green"),
                        ("sideways by 2 l", "tab:purple")):
        r = runs[[c.name for c in cases].index(name)]
        P = r.paths[-1]
        ax.plot(P[:, 0, 0], P[:, 0, 1], "-", color=color, lw=1.2, label=f"{name}: p1")
        ax.plot(P[:, 1, 0], P[:, 1, 1], ":", color=color, lw=1.0)
        for i in range(0, len(P), 3):
            ax.plot(P[i, :, 0], P[i, :, 1], "-", color=color, lw=2.2, alpha=0.35)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("(g) the last iteration's key-point paths\n(p1 solid, p2 dotted, the body every 3rd step)", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")

    ax = axes[1, 3]
    for k, (c, r) in enumerate(zip(cases, runs)):
        if c.kind != "off-axis":
            continue
        fb = flip_backs(r, 1e-3).astype(float)
        window = 10
        rate = np.convolve(fb, np.ones(window) / window, mode="valid")
        ax.plot(np.arange(len(rate)) + window + 1, rate, label=c.name)
    ax.set_xlabel("iteration")
    ax.set_ylabel(f"share of flip-back iterations (running, {window})")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title("(h) oscillation between iterations: the controls change by > 0.001\n"
                 "and return towards the iteration before (0.5 = every other one)", fontsize=9)
    ax.legend(fontsize=7)
    fig.suptitle("Section 4.2, nonholonomic constraint: the coordination update plus the no-side-slip update "
                 "on a two-point Dubins-like body (v scaled by the straight step, ω by step / l)", fontsize=12)
    fig.tight_layout()
    save_figure(fig, path)


# ----------------------------------------------------------------------------- text

def _f(x: float, digits: int = 3) -> str:
    if isinstance(x, float) and math.isnan(x):
        return "-"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x:.{digits}g}"


def _list(summaries: list[CaseSummary], value, fmt=_f) -> str:
    return ", ".join(f"{s.name} {fmt(value(s))}" for s in summaries)


def _pct(x: float) -> str:
    return "-" if math.isnan(x) else f"{100 * x:.0f}%"


def markdown(results: dict, iterations: int) -> str:
    """The verdict paragraph and the table; every statement in it is decided from ``results``."""
    cases, runs, summaries, verdict, radii = results["paper"]
    noisy = [s for s in summaries if s.kind == "translation" and not math.isnan(s.amplification)]
    exact = [s for s in summaries if s.kind == "translation" and math.isnan(s.amplification)]
    off = [s for s in summaries if s.kind == "off-axis"]
    angles = np.array([5.0, 20.0])
    fan = single_step_fan(np.radians(angles), step=0.25)
    yes = {True: "agrees", False: "disagrees"}
    tdt = [s for s in off if s.ends_to_middle_last >= verdict.ends_ratio]
    osc = [s for s in off if s.flip_back_share > verdict.flip_share]
    settled = [s for s in osc if s.change_last < 1e-3]
    noobj_noisy = [s for s in results["no objective"][2] if s.kind == "translation" and not math.isnan(s.amplification)]
    grown = [s for s in off if s.slip_last > s.slip_first]

    def flips(variant: str) -> float:
        return float(sum(s.flip_back_share for s in results[variant][2] if s.kind == "off-axis"))

    fixed_point = all(s.deviation_last <= 1e-12 for s in exact)
    single = "; ".join(f"{a:g} deg: slip {_f(math.sin(math.radians(a)))} -> {_f(sl)}, turn 0 -> {_f(w)}"
                       for a, sl, w in zip(angles, fan.slip, fan.omega))
    compare = {True: "fewer", False: "no fewer"}
    lines = [
        "## Section 4.2: the nonholonomic analysis, reproduced",
        "",
        f"`python -m bench.nonholonomic --iterations {iterations}` (module `wsplan.analysis.nonholonomic`); figure "
        "`fig_nonholonomic.png`.  A two-point body (p1 may not slip sideways, p2 at l = 1) starts on the "
        f"coordination's straight-line key-point paths ({runs[0].v.shape[1]} steps); every iteration applies the "
        "paper's velocity update for the constraint p1_dot ∥ p1p2 (Eq. constraint_control, the least-norm step as "
        "for the distance constraint), then one iteration of `wsplan.realize.coordination` (length objective, velocity "
        "limit, distance constraint; no `alpha_decay`).  Controls are scaled as in the paper: v by the straight "
        "step, ω by step / l, so the Dubins corners are (1, ±1).",
        "",
        f"**Verdict: {verdict.agreement}** with the paper's three statements.",
        "",
        f"* *Translation is not stable*: **{yes[verdict.translation_unstable]}** (rule: some perturbed translation "
        f"grows, or the iteration linearized at exact translation has a growing mode across the path).  Exact "
        f"translation {'is a fixed point' if fixed_point else 'is not even a fixed point'}.  Linearized there, "
        f"perturbations across the path (they turn the body and make it slip) have spectral radius "
        f"{radii[1]:.6f} per iteration ({'some grow' if radii[1] > 1 + 1e-6 else 'none grows'}; as printed "
        f"{results['printed'][4][1]:.6f}, without the length objective {results['no objective'][4][1]:.6f}), "
        f"perturbations along it (speed only) {radii[0]:.6f}.  Noise on "
        f"its samples, measured as the RMS of ω and side slip, is multiplied after {iterations} iterations by "
        f"{_list(noisy, lambda s: s.amplification, lambda x: 'x' + _f(x))} "
        f"(without the length objective {_list(noobj_noisy, lambda s: s.amplification, lambda x: 'x' + _f(x))}).  "
        f"The straight paths that are not along the body (the off-axis starts below) do move away from "
        f"translation: {_list(off, lambda s: s.amplification, lambda x: 'x' + _f(x))}.  "
        f"The single-step statement holds: one update turns a slip into a turn ({single}; panel a).",
        f"* *The controls drift towards rotation, near a turn-drive-turn*: **{yes[verdict.turn_drive_turn]}** "
        f"(rule: every off-axis start ends turning at least {_f(verdict.ends_ratio)} times more per step in its first "
        f"and last quarter than in its middle half; {len(tdt)} of {len(off)} do: "
        f"{_list(off, lambda s: s.ends_to_middle_last)}).  Steps dominated by rotation (|ω| > |v|) at the end: "
        f"{_list(off, lambda s: s.rotation_share_last, _pct)}.  The side-slip constraint is "
        f"{'met' if all(s.slip_last < 0.05 for s in off) else 'not met'} (largest slip, the sine of the slip angle, "
        f"first -> last: {', '.join(f'{s.name} {_f(s.slip_first)} -> {_f(s.slip_last)}' for s in off)}; it grows in "
        f"{len(grown)} of {len(off)}), and the largest slip sits at step fraction "
        f"{_list(off, lambda s: s.slip_position_last)} (0 = first step, 1 = last), next to the fixed goal state, "
        "which cannot take the correction: the paper's closing remark that the update must account for "
        "reaching the goal.",
        f"* *Oscillating between iterations*: **{yes[verdict.oscillates]}** (rule: some off-axis start flips back, "
        f"i.e. its controls change by more than 0.001 and return towards the iteration before, in more than "
        f"{_pct(verdict.flip_share)} of the iterations; {len(osc)} of {len(off)} do: "
        f"{_list(off, lambda s: s.flip_back_share, _pct)}; panel h).  The flipping step sits at "
        f"step fraction {_list(osc, lambda s: s.flip_position)}; {len(settled)} of {len(osc)} had stopped "
        f"flipping by the last iteration.  Flip-back share summed over the off-axis starts: {_f(flips('paper'))} "
        f"here, {_f(flips('printed'))} with the gradient as printed, {_f(flips('no objective'))} without the length "
        f"objective ({compare[flips('no objective') < flips('paper')]} than with it).",
        "",
        "| variant | case | deviation first -> last (x) | ends/middle turn | rotation-dominated steps "
        "| largest slip first -> last (where) | flip-back iterations | last change |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for vname, (_, _, summ, _, _) in results.items():
        for s in summ:
            lines.append(f"| {vname} | {s.name} | {_f(s.deviation_first)} -> {_f(s.deviation_last)} "
                         f"(x{_f(s.amplification)}) | {_f(s.ends_to_middle_last)} | {_pct(s.rotation_share_last)} | "
                         f"{_f(s.slip_first)} -> {_f(s.slip_last)} ({_f(s.slip_position_last)}) | "
                         f"{_pct(s.flip_back_share)} | {_f(s.change_last)} |")
    lines += ["", "Variants: " + "; ".join(f"*{k}*: {v}" for k, v in VARIANTS.items()) + ".  "
              "The paper prints dC/dy1_dot = x1 - x2 + x2_dot dt; differentiating its C gives - x2_dot dt.", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.nonholonomic", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("results/paper"), help="output folder (default results/paper)")
    ap.add_argument("--iterations", type=int, default=200, help="analysis iterations (default 200)")
    args = ap.parse_args(argv)
    if args.iterations < 3:
        ap.exit(2, f"{ap.prog}: --iterations: must be at least 3, got {args.iterations}\n")
    results = run_all(args.iterations)
    args.out.mkdir(parents=True, exist_ok=True)
    figure(results, args.out / "fig_nonholonomic.png")
    atomic_write_text(args.out / "nonholonomic.md", markdown(results, args.iterations))
    print(f"wrote {args.out / 'fig_nonholonomic.png'} and {args.out / 'nonholonomic.md'}: "
          f"{results['paper'][3].agreement}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
