"""wsplan's plot layers: the primary's disc paths, the intermediate states drawn as in the paper's
Fig. env1 (a faint robot per state, darker towards the goal), the final key-point trajectories
in colour (one colour per key point, as in Fig. x-r-path).  The GIF of the arm moving is the
shared ``scenarios.plot.animate_path``.

The planner internals come from ``PlanResult.stats["trace"]``, recorded when ``plan`` is called
with ``record_trace=True``; without a trace only the path is drawn.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from scenarios import PlanarChain, PlanResult, Scenario
from scenarios.plot import draw_path, draw_robot, draw_scenario, new_axes, save_figure


def draw_disc_paths(ax, trace: dict) -> None:
    for i, poly in enumerate(trace.get("disc_paths", [])):
        poly = np.asarray(poly)
        if len(poly):
            ax.plot(poly[:, 0], poly[:, 1], "--", color="tab:orange", lw=1.2, alpha=0.9,
                    label="primary disc path" if i == 0 else None)


def draw_intermediate_states(ax, chain: PlanarChain, trace: dict, max_states: int = 40) -> None:
    S = np.asarray(trace.get("intermediate_states", []))
    if not len(S):
        return
    idx = np.unique(np.linspace(0, len(S) - 1, min(max_states, len(S))).astype(int))
    for n, i in enumerate(idx):
        q = chain.from_keypoints(S[i])
        draw_robot(ax, chain, q, "tab:purple", alpha=0.15 + 0.5 * n / max(1, len(idx) - 1), lw_scale=0.6,
                   label="intermediate states" if n == 0 else None)


def plot_plan(scenario: Scenario, result: PlanResult, path: str | Path | None = None, ax=None):
    """Scenario, disc paths, intermediate states and key-point trajectories; saved if ``path``."""
    fig = None
    if ax is None:
        fig, ax = new_axes(scenario)
    draw_scenario(ax, scenario)
    chain = PlanarChain(scenario.robot)
    trace = result.stats.get("trace") or {}
    draw_disc_paths(ax, trace)
    draw_intermediate_states(ax, chain, trace)
    if len(result.waypoints):
        draw_path(ax, scenario, result.waypoints, poses=0, cmap="turbo", label_trails=True)
    elif trace.get("waypoints"):  # a failed attempt: what it got to
        draw_path(ax, scenario, np.asarray(trace["waypoints"]), poses=0, cmap="turbo", label_trails=True)
    q = result.stats.get("quality")
    ax.set_title(f"{scenario.name}: wsplan {result.status}, {result.time_s:.3f} s"
                 + (f", quality {q:.3f}" if q else "") + (f"\n{result.reason[:90]}" if result.reason else ""),
                 fontsize=9)
    ax.legend(fontsize=6, loc="best", framealpha=0.6)
    if path is not None and fig is not None:
        save_figure(fig, path)
    return ax
