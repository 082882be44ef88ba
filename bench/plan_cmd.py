"""``wsplan plan``: run one registered planner on one scenario, judge it, write a path file.

One invocation is one process and one ``plan()`` call, which is what makes a seeded OMPL run
reproducible (OMPL's RNG is process-global and seeded once).

Exit status: 0 solved and judged valid, 1 not solved (or the judge rejected the path), 2 bad
input.  ``--plot`` draws the scenario, every key point's trail and a few robot poses; a
planner may add layers by defining ``plot_extras(ax, scenario, result)`` in the module of
its ``plan`` function.  ``--animate`` writes a GIF of the robot moving along the path.  Each
file written is named on stdout (``wrote path FILE``), before the summary line.

``--help-options`` lists the planner's declared options (:class:`scenarios.PlannerDeclaration`)
with their defaults, what each expects and what it means.  Options are checked against that
declaration before anything runs; a bad one is bad input (exit 2).

``wsplan planners [NAME ...]`` lists every registered planner (or the ones named) the same way:
whether it optimizes and is deterministic, then its options with defaults, ranges and choices,
all read from the declarations.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import math
import os
from typing import TYPE_CHECKING, Any, Callable

from .cli import UsageError

if TYPE_CHECKING:  # imported when a command runs, so that `wsplan --help` starts fast
    from scenarios import PlanResult, Scenario

EXIT_SOLVED, EXIT_UNSOLVED = 0, 1


def add_commands(subparsers) -> None:
    p = subparsers.add_parser("plan", help="run one planner on one scenario",
                              description="Run one planner on one scenario and judge its path.")
    p.add_argument("scenario", nargs="?", help="scenario file (wsplan-scenario/1 JSON)")
    p.add_argument("--planner", required=True, help="registered planner name (e.g. rrtconnect) or module:function")
    p.add_argument("--help-options", action="store_true",
                   help="list the planner's options (-o KEY=VALUE) with their defaults and meaning, and exit")
    p.add_argument("--budget", type=float, default=10.0, metavar="S", help="time budget in seconds (default 10)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="random seed (default 0)")
    p.add_argument("--option", "-o", action="append", default=[], metavar="KEY=VALUE",
                   help="planner option, VALUE parsed as JSON when it can be (repeatable), e.g. -o max_samples=4000")
    p.add_argument("--out", metavar="PATH.json", help="write a wsplan-path/1 file with the result and stats")
    p.add_argument("--plot", metavar="OUT.png", help="draw the scenario and the path")
    p.add_argument("--animate", metavar="OUT.gif", help="write an animation of the robot along the path")
    p.set_defaults(func=run)

    q = subparsers.add_parser("planners", help="list the registered planners with their options and capabilities",
                              description="List every registered planner (or the ones named): whether it optimizes "
                                          "and is deterministic, and its options with their defaults, ranges and "
                                          "choices, as each planner declares them.")
    q.add_argument("names", nargs="*", metavar="NAME", help="planners to list (default: every registered one)")
    q.set_defaults(func=list_planners)


def parse_options(items: list[str]) -> dict[str, Any]:
    from scenarios import OptionError
    from scenarios.options import parse_settings

    try:
        return parse_settings(items, "--option")
    except OptionError as exc:
        raise UsageError(str(exc)) from None


def load_planner(name: str, options: dict[str, Any] | None = None, plot: bool = False) -> tuple[Callable, dict]:
    """The planner ``name`` and its options, checked against its declaration (bad ones: :class:`UsageError`).

    With ``plot``, the options a planner's plot layer needs (its module's ``PLOT_OPTIONS``) are
    added unless given.
    """
    from scenarios import OptionError, check_options, get_planner

    options = dict(options or {})
    try:
        planner = get_planner(name)
        if plot:  # a planner may ask for what its plot layer needs (wsplan: its trace)
            options = {**getattr(_planner_module(planner), "PLOT_OPTIONS", {}), **options}
        check_options(planner, options)
    except KeyError as exc:
        raise UsageError(str(exc.args[0]) if exc.args else f"unknown planner {name!r}") from None
    except OptionError as exc:
        raise UsageError(str(exc)) from None  # names the planner, the option and what it expects
    except ImportError as exc:
        raise UsageError(f"planner {name!r} cannot be loaded: {exc}") from None
    return planner, options


def options_help(name: str) -> str:
    """``--help-options``: the declared options of planner ``name`` (a variant shows what it fixes)."""
    from scenarios import declaration_of
    from scenarios.options import describe_options, iter_options

    planner, _ = load_planner(name)
    declaration, fixed = declaration_of(planner)
    if declaration is None:
        return f"{name}: declares no options; whatever -o KEY=VALUE it is given is passed on unchecked"
    kind = "optimizing (uses its whole budget)" if declaration.optimizing else "stops at its first solution"
    repeat = "deterministic for a seed" if declaration.deterministic else "not reproducible run to run"
    nested = any("." in option for option, *_ in iter_options(declaration.options))
    lines = [f"{declaration.name}: {kind}, {repeat}.",
             "Options, set with -o KEY=VALUE (VALUE as JSON"
             + ("; an option a.b by its dotted name, -o a.b=1, or inside the object a: -o a='{\"b\": 1}'"
                if nested else "") + "):",
             describe_options(declaration.options)]
    if fixed:
        lines.append(f"{name} fixes: " + ", ".join(f"{k}={v!r}" for k, v in fixed.items()))
    return "\n".join(lines)


def list_planners(args: argparse.Namespace) -> int:
    """``wsplan planners``: :func:`options_help` of every registered planner (or of those named)."""
    from scenarios import planner_names

    names = args.names or planner_names()
    blocks = []
    for name in names:
        try:
            blocks.append(options_help(name))
        except UsageError as exc:
            if args.names:  # a name asked for that is unknown or cannot be loaded: bad input, exit 2
                raise
            blocks.append(f"{name}: {exc}")  # a registered planner that does not load (e.g. a missing package)
    print(f"{len(names)} planner{'s' if len(names) != 1 else ''}; run one with "
          f"wsplan plan SCENARIO --planner NAME [-o KEY=VALUE ...]\n")
    print("\n\n".join(blocks))
    return 0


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
    if args.help_options:
        print(options_help(args.planner))
        return 0
    if args.scenario is None:
        raise UsageError("plan: a scenario file is required (see wsplan plan --help)")
    import numpy as np

    from scenarios import PathFile, check_output, load, path_metrics, save_path, validate_path
    from scenarios.io import FIGURE_SUFFIXES

    scenario = load(args.scenario)  # ScenarioError -> exit 2 in bench.cli.main
    if not (args.budget > 0 and math.isfinite(args.budget)):
        raise UsageError(f"--budget must be a positive number of seconds, got {args.budget}")
    for given, option, suffixes in ((args.out, "--out", ()), (args.plot, "--plot", FIGURE_SUFFIXES),
                                    (args.animate, "--animate", (".gif",))):
        if given:  # before planning: an output that cannot be written is bad input, not a lost run
            check_output(given, option, suffixes)
    planner, options = load_planner(args.planner, parse_options(args.option), plot=bool(args.plot))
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
        print(f"wrote path {args.out}")
    if args.plot:
        plot(scenario, result, args.plot, planner)
        print(f"wrote plot {args.plot}")
    if args.animate:
        if len(result.waypoints):
            from scenarios.plot import animate_path

            animate_path(scenario, result.waypoints, args.animate)
            print(f"wrote animation {args.animate}")
        else:
            print(f"animation {args.animate} not written: the planner returned no waypoints")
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


