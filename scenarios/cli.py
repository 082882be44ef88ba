"""``wsplan scenario ...``: check, show, generate (new, from-map), expand, list and judge scenario files.

Bad input never produces a traceback: file problems are :class:`ScenarioError` (one line naming
file, field and problem), command-line problems ``bench.cli.UsageError``-like messages; both
exit with status 2 (``check`` prints one line per file and reports its own status).

Only the standard library is imported until a command runs (``wsplan --help`` stays fast); the
generators are imported for ``scenario new`` and its ``--help``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

EXIT_BAD_INPUT = 2


def _usage(what: str, problem: str) -> Exception:
    """A bad command-line value, reported like a file problem (``wsplan: <what>: <problem>``)."""
    from .model import ScenarioError

    return ScenarioError(what, "", problem)


class _GeneratorsHelp(argparse._HelpAction):
    """``scenario new --help``: the generators and their parameters, imported only when asked for."""

    def __call__(self, parser, namespace, values, option_string=None):
        from .generators import GENERATORS

        parser.description = "Generators: " + "; ".join(f"{k}({', '.join(_gen_params(k))})" for k in GENERATORS)
        super().__call__(parser, namespace, values, option_string)


def add_commands(subparsers) -> None:
    p = subparsers.add_parser("scenario",
                              help="check, show, generate (new, from-map), expand, list and judge scenarios")
    sub = p.add_subparsers(dest="scenario_command", required=True, metavar="SUBCOMMAND")

    c = sub.add_parser("check", help="validate scenario and *.family.json files: FILE: ok, or FILE: <field>: <problem>")
    c.add_argument("files", nargs="+", metavar="FILE")
    c.set_defaults(func=cmd_check)

    s = sub.add_parser("show", help="draw a scenario (obstacles, bounds, start green, goal red)")
    s.add_argument("file", metavar="FILE")
    s.add_argument("-o", "--output", required=True, metavar="OUT.png")
    s.add_argument("--path", metavar="PATH.json", help="also draw a wsplan-path/1 file")
    s.add_argument("--map", metavar="MAP", help="the map file of a scenario made from a map (default: found from its "
                   "provenance, beside the scenario or in the bundled suites)")
    s.set_defaults(func=cmd_show)

    n = sub.add_parser("new", help="write a generated scenario", add_help=False)
    n.add_argument("-h", "--help", action=_GeneratorsHelp, help="show this help message (and the generators) and exit")
    n.add_argument("kind", metavar="KIND", help="generator name (listed above)")
    n.add_argument("--seed", type=int, required=True)
    n.add_argument("--links", type=int, default=4, help="1 = rigid rod, 4 = 4R, 6 = 6R (default 4)")
    n.add_argument("--width", type=float, default=None,
                   help="link width (default 0.2, or link_length / 4.5 for links shorter than 0.9)")
    n.add_argument("--base", choices=("mobile", "fixed"), default="mobile")
    n.add_argument("--name", help="scenario name (default <kind>_<links>_s<seed>)")
    n.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                   help="generator parameter; VALUE is JSON (e.g. count=12, size=[14,14]) or a string")
    n.add_argument("-o", "--output", required=True, metavar="FILE")
    n.set_defaults(func=cmd_new)

    m = sub.add_parser("from-map", help="write a scenario on a ROS map_server YAML or MovingAI .map occupancy grid")
    m.add_argument("map", metavar="MAP", help="ROS map_server YAML (.yaml, .yml) or MovingAI .map file")
    m.add_argument("-o", "--output", required=True, metavar="FILE")
    m.add_argument("--seed", type=int, required=True, help="draws the start and goal")
    m.add_argument("--links", type=int, default=4, help="1 = rigid rod, 4 = 4R, 6 = 6R (default 4)")
    m.add_argument("--link-length", type=float, default=0.9, help="length of each link in map units (default 0.9)")
    m.add_argument("--width", type=float, default=None,
                   help="link width (default 0.2, or link_length / 4.5 for links shorter than 0.9)")
    m.add_argument("--base", choices=("mobile", "fixed"), default="mobile")
    m.add_argument("--cell-size", type=float, default=None, help="map units per cell of a MovingAI map (default 1.0)")
    m.add_argument("--crop", metavar="X0,Y0,X1,Y1", help="use only this box of the map (map coordinates)")
    m.add_argument("--tolerance", type=float, default=None,
                   help="simplification tolerance in map units (default 0.75 cells, at most width / 4)")
    m.add_argument("--name", help="scenario name (default map_<file stem>_<links>_s<seed>)")
    m.set_defaults(func=cmd_from_map)

    e = sub.add_parser("expand", help="write the instance files of a family file, DIR/<family>_<seed>.json")
    e.add_argument("family", metavar="FAMILY.json")
    e.add_argument("--out", required=True, metavar="DIR")
    e.set_defaults(func=cmd_expand)

    ls = sub.add_parser("list",
                        help="bundled suites, their scenarios with tags and their families with instance counts")
    ls.add_argument("suites", nargs="*", metavar="SUITE", help="suite names or folders (default: all bundled)")
    ls.set_defaults(func=cmd_list)

    j = sub.add_parser("judge", help="judge a path file: verdict and metrics as JSON (exit 0 valid, 1 invalid)")
    j.add_argument("scenario", metavar="SCENARIO")
    j.add_argument("path", metavar="PATH")
    j.set_defaults(func=cmd_judge)


def _gen_params(kind: str) -> list[str]:
    import inspect

    from .generators import GENERATORS

    return [p for p in inspect.signature(GENERATORS[kind]).parameters if p != "seed"]


def cmd_check(args) -> int:
    from .family import is_family_file, load_family
    from .model import ScenarioError, load

    bad = 0
    for f in args.files:
        try:
            if is_family_file(f):
                fam = load_family(f)
                print(f"{f}: ok (family {fam.name}: {fam.count} instances of {fam.generator})")
            else:
                load(f)
                print(f"{f}: ok")
        except ScenarioError as exc:
            bad += 1
            print(str(exc))  # "<file>: <field>: <problem>"
    sys.stdout.flush()
    return EXIT_BAD_INPUT if bad else 0


def cmd_show(args) -> int:
    from .io import FIGURE_SUFFIXES, check_output
    from .model import ScenarioError, load
    from .plot import draw_path, draw_scene, new_axes, save_figure

    scenario = load(args.file)
    check_output(args.output, "-o", FIGURE_SUFFIXES)
    fig, ax = new_axes(scenario)
    note = draw_scene(ax, scenario, args.file, args.map)
    if note:
        print(f"{args.file}: {note}; drawn without the map", file=sys.stderr)
    ax.set_title(f"{scenario.name}  [{', '.join(scenario.tags)}]" if scenario.tags else scenario.name, fontsize=10)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)  # start (green) / goal (red); square = key point 0
    if args.path:
        from .judge import load_path

        pf = load_path(args.path)
        if pf.waypoints.shape[1] != scenario.robot.dof:
            raise ScenarioError(args.path, "waypoints", f"expected {scenario.robot.dof} values per configuration")
        draw_path(ax, scenario, pf.waypoints)
    save_figure(fig, args.output)
    print(f"wrote {args.output}")
    return 0


def cmd_new(args) -> int:
    from .family import SET_BY_FAMILY
    from .generators import GeneratorError, generate
    from .io import check_output
    from .model import save
    from .options import parse_value

    params = {"links": args.links, "width": args.width, "base": args.base}
    for item in args.param:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise _usage(f"--param {item}", "expected KEY=VALUE")
        if key.strip() in SET_BY_FAMILY:
            raise _usage(f"--param {item}", f"the {key.strip()} is set by --{key.strip()}, not a parameter")
        params[key.strip()] = parse_value(value)
    if args.name:
        params["name"] = args.name
    try:
        scenario = generate(args.kind, args.seed, **params)
    except GeneratorError as exc:
        raise _usage(f"scenario new {args.kind}", str(exc)) from None
    save(scenario, check_output(args.output, "-o"))
    print(f"wrote {args.output}: {scenario.name} [{', '.join(scenario.tags)}]")
    return 0


def cmd_from_map(args) -> int:
    from .generators import GeneratorError, generate
    from .io import check_output
    from .model import save

    params = {"map": args.map, "links": args.links, "link_length": args.link_length, "width": args.width,
              "base": args.base, "cell_size": args.cell_size, "tolerance": args.tolerance}
    if args.crop is not None:
        try:
            crop = [float(v) for v in args.crop.split(",")]
        except ValueError:
            crop = []
        if len(crop) != 4 or not all(math.isfinite(v) for v in crop):
            raise _usage(f"--crop {args.crop}", "expected four numbers x0,y0,x1,y1")
        params["crop"] = crop
    if args.name:
        params["name"] = args.name
    out = check_output(args.output, "-o")  # before any work: nothing is written on bad input
    try:
        scenario = generate("map", args.seed, **params)
    except GeneratorError as exc:
        raise _usage(f"scenario from-map {args.map}", str(exc)) from None
    save(scenario, out)
    print(f"wrote {args.output}: {scenario.name}, {len(scenario.obstacles)} obstacles "
          f"({sum(len(p) for p in scenario.obstacles)} vertices), bounds {list(scenario.bounds)}")
    return 0


def cmd_expand(args) -> int:
    from pathlib import Path

    from .family import expand, load_family
    from .io import atomic_write_text, check_output_folder

    family = load_family(args.family)  # a bad file stops here, before anything is written
    out = check_output_folder(Path(args.out), "--out", create=False)
    result = expand(family)
    for inst in result.instances:
        atomic_write_text(out / f"{inst.scenario.name}.json", inst.text)
    for skip in result.skipped:
        print(f"{args.family}: seed {skip.seed}: skipped: {skip.reason}", file=sys.stderr)
    print(f"wrote {len(result.instances)} instances of {family.name} to {out}"
          + (f" ({len(result.skipped)} seeds skipped)" if result.skipped else ""))
    return 0


def cmd_list(args) -> int:
    from .family import load_family
    from .model import ScenarioError, load
    from .suites import family_paths, suite_names, suite_paths

    names = args.suites or suite_names()
    for suite in names:
        paths, fams = suite_paths(suite), family_paths(suite)
        print(f"{suite} ({len(paths)} scenarios" + (f", {len(fams)} families)" if fams else ")"))
        for p in fams:
            try:
                f = load_family(p)
                links, base = f.params.get("links", 4), f.params.get("base", "mobile")
                print(f"  {f.name:24s} family of {f.count} instances (seeds {f.seeds[0]}-{f.seeds[-1]}), "
                      f"{f.generator}, {links} links {base} [{', '.join(f.tags)}]")
            except ScenarioError as exc:
                print(f"  {p.name:24s} INVALID: {exc.field}: {exc.problem}")
        for p in paths:
            try:
                s = load(p)
                print(f"  {s.name:24s} {s.robot.n_links} links {s.robot.base:6s} [{', '.join(s.tags)}]")
            except ScenarioError as exc:
                print(f"  {p.name:24s} INVALID: {exc.field}: {exc.problem}")
    return 0


def _finite(x):
    return x if not isinstance(x, float) or math.isfinite(x) else str(x)


def cmd_judge(args) -> int:
    from .judge import load_path, path_metrics, validate_path
    from .model import ScenarioError, load

    scenario = load(args.scenario)
    pf = load_path(args.path)
    if pf.scenario != scenario.name:  # a path judged against another scene would be judged wrongly
        raise ScenarioError(args.path, "scenario", f"names {pf.scenario!r}, not {scenario.name!r} ({args.scenario})")
    if pf.waypoints.shape[1] != scenario.robot.dof:  # a file for another robot is bad input, not a bad path
        raise ScenarioError(args.path, "waypoints[0]", f"expected {scenario.robot.dof} numbers per configuration "
                            f"(x, y and {scenario.robot.n_links} angles of {scenario.name}), "
                            f"got {pf.waypoints.shape[1]}")
    verdict = validate_path(scenario, pf.waypoints)
    out = {"scenario": scenario.name, "path": args.path, "planner": pf.planner, "verdict": verdict.to_json(),
           "certified": verdict.certified, "min_clearance": None, "metrics": None}
    if verdict.sample_valid:  # the least clearance over the judge's samples (<= 0 where it collides)
        from .judge import min_clearance

        out["min_clearance"] = _finite(min_clearance(scenario, pf.waypoints))
    if verdict.valid:
        out["metrics"] = {k: _finite(v) for k, v in path_metrics(scenario, pf.waypoints).items()}
    print(json.dumps(out, indent=1))
    return 0 if verdict.valid else 1
