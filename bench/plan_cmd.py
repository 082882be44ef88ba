"""``wsplan plan``: run one registered planner on one scenario, judge it, write a path file.

One invocation is one process and one ``plan()`` call, which is what makes a seeded OMPL run
reproducible (OMPL's RNG is process-global and seeded once).

Exit status: 0 solved and judged valid, 1 not solved (or the judge rejected the path), 2 bad
input.  ``--plot`` draws the scenario, every key point's trail and a few robot poses; a
planner may add layers by defining ``plot_extras(ax, scenario, result)`` in the module of
its ``plan`` function.  ``--animate`` writes a GIF of the robot moving along the path.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import json
import math
import os
from typing import Any, Callable

import numpy as np

import scenarios
from scenarios import (OptionError, PathFile, PlanResult, Scenario, check_options, get_planner, path_metrics,
                       save_path, validate_path)

from .cli import UsageError

EXIT_SOLVED, EXIT_UNSOLVED = 0, 1


def add_commands(subparsers) -> None:
    p = subparsers.add_parser("plan", help="run one planner on one scenario",
                              description="Run one planner on one scenario and judge its path.")
    p.add_argument("scenario", help="scenario file (wsplan-scenario/1 JSON)")
    p.add_argument("--planner", required=True, help="registered planner name (e.g. rrtconnect) or module:function")
    p.add_argument("--budget", type=float, default=10.0, metavar="S", help="time budget in seconds (default 10)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="random seed (default 0)")
    p.add_argument("--option", "-o", action="append", default=[], metavar="KEY=VALUE",
                   help="planner option, VALUE parsed as JSON when it can be (repeatable), e.g. -o max_samples=4000")
    p.add_argument("--out", metavar="PATH.json", help="write a wsplan-path/1 file with the result and stats")
    p.add_argument("--plot", metavar="OUT.png", help="draw the scenario and the path")
    p.add_argument("--animate", metavar="OUT.gif", help="write an animation of the robot along the path")
    p.set_defaults(func=run)


def parse_options(items: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.isidentifier():
            raise UsageError(f"--option {item!r}: expected KEY=VALUE with KEY a name")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError:
            out[key] = value
    return out


def _planner_module(planner: Callable) -> Any:
    while isinstance(planner, functools.partial):  # a variant NAME+key=value
        planner = planner.func
    try:
        return importlib.import_module(planner.__module__)
    except (ImportError, AttributeError, TypeError):
        return None


def summary_line(planner_name: str, scenario: Scenario, result: PlanResult, metrics: dict[str, Any] | None) -> str:
    parts = [f"{planner_name} on {scenario.name}: {result.status}", f"time {result.time_s:.3f} s",
             f"checks {result.collision_checks}", f"waypoints {len(result.waypoints)}"]
    if metrics:
        parts.append(f"sweep_length {metrics['sweep_length']:.3f}")
        q = metrics.get("quality")
        if q is not None and math.isfinite(q):
            parts.append(f"quality {q:.3f}")
    if result.reason:
        parts.append(f"({result.reason})")
    return "  ".join(parts)


def run(args: argparse.Namespace) -> int:
    scenario = scenarios.load(args.scenario)  # ScenarioError -> exit 2 in bench.cli.main
    if not (args.budget > 0 and math.isfinite(args.budget)):
        raise UsageError(f"--budget must be a positive number of seconds, got {args.budget}")
    options = parse_options(args.option)
    try:
        planner = get_planner(args.planner)
        if args.plot:  # a planner may ask for what its plot layer needs (wsplan: its trace)
            options = {**getattr(_planner_module(planner), "PLOT_OPTIONS", {}), **options}
        check_options(planner, options)
    except KeyError as exc:
        raise UsageError(str(exc.args[0]) if exc.args else f"unknown planner {args.planner!r}") from None
    except OptionError as exc:
        raise UsageError(f"planner {args.planner!r}: {exc}") from None
    except ImportError as exc:
        raise UsageError(f"planner {args.planner!r} cannot be loaded: {exc}") from None
    result = planner(scenario, args.budget, args.seed, **options)
    if result.solved:  # the judge decides, whatever the planner (maybe a third-party one) claims
        verdict = validate_path(scenario, result.waypoints)
        if not verdict.valid:
            result.solved, result.status, result.reason = False, "invalid_path", verdict.reason
    metrics = path_metrics(scenario, result.waypoints) if result.solved else None
    if args.out:
        stats = {k: v for k, v in result.to_json().items() if k != "waypoints"}
        stats.update({"seed": args.seed, "budget_s": args.budget, "options": options})
        if metrics:
            stats["metrics"] = metrics
        # an unsolved run still writes a loadable file: its only waypoint is the start
        W = result.waypoints if len(result.waypoints) else np.atleast_2d(scenario.start)
        save_path(PathFile(scenario.name, args.planner, result.solved, W, stats), args.out)
    if args.plot:
        plot(scenario, result, args.plot, planner)
    if args.animate and len(result.waypoints):
        from scenarios.plot import animate_path

        animate_path(scenario, result.waypoints, args.animate)
    print(summary_line(args.planner, scenario, result, metrics))
    return EXIT_SOLVED if result.solved else EXIT_UNSOLVED


def plot(scenario: Scenario, result: PlanResult, out: str | os.PathLike, planner: Callable | None = None) -> None:
    """Scenario, key-point trails, a few poses, then the planner's own ``plot_extras`` layer if any."""
    from scenarios.plot import draw_path, draw_scenario, new_axes, save_figure

    fig, ax = new_axes(scenario)
    draw_scenario(ax, scenario, title=False)
    if len(result.waypoints):
        draw_path(ax, scenario, result.waypoints)
    extras = getattr(_planner_module(planner), "plot_extras", None) if planner is not None else None
    if callable(extras):
        extras(ax, scenario, result)
    ax.set_title(f"{scenario.name}: {result.status}, {result.time_s:.2f} s, {len(result.waypoints)} waypoints")
    save_figure(fig, out)


