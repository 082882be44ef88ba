"""wsplan's sub-commands for the ``wsplan`` console script (assembled by ``bench/cli.py``).

* ``wsplan decompose SCENARIO --out DIR``: the workspace decomposition of Section 3 of the paper
  (see :mod:`wsplan.figures.decomposition`): ``DIR/decomposition.png`` and ``DIR/decomposition.json``.
"""

from __future__ import annotations

import json
from pathlib import Path


def add_commands(subparsers) -> None:
    p = subparsers.add_parser("decompose", help="triangulate the free space, build the region graph, draw it",
                              description="Workspace decomposition of one scenario: triangles, free regions and "
                                          "their Gödel labels, the region graph, the chosen topological path and the "
                                          "disc paths of all key points.  Writes DIR/decomposition.png and "
                                          "DIR/decomposition.json.")
    p.add_argument("scenario", help="a wsplan-scenario/1 file")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    p.set_defaults(func=cmd_decompose)


def cmd_decompose(args) -> int:
    from scenarios import atomic_write_text, check_output_folder, load
    from scenarios.plot import save_figure
    from wsplan.figures.decomposition import analyse, draw_decomposition

    scenario = load(args.scenario)
    out = check_output_folder(Path(args.out), "--out", create=False)
    report = analyse(scenario)
    data = report.to_json(scenario)
    fig = draw_decomposition(scenario, report)
    check_output_folder(out, "--out")
    save_figure(fig, out / "decomposition.png")
    atomic_write_text(out / "decomposition.json", json.dumps(data, indent=1) + "\n")
    path = data["topological_path"]
    print(f"{scenario.name}: {data['counts']['triangles']} triangles, {data['counts']['regions']} regions, "
          f"{data['counts']['edges']} portals; topological path "
          f"{'none' if path is None else '-'.join(map(str, path))}; wrote {out}/decomposition.png, .json")
    return 0
