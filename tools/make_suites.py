#!/usr/bin/env python
"""Regenerate the bundled scenario suites (scenarios/suites/<suite>/*.json) from the generators.

    python tools/make_suites.py            # write every suite (stale files of a suite are removed)
    python tools/make_suites.py --check    # exit 1 when a committed file differs from its generator
    python tools/make_suites.py --png DIR  # also draw every scenario to DIR/<suite>/<name>.png
    python tools/make_suites.py --verify rrtconnect --budget 1   # plan each scenario, report (slow)

The table SUITES below is the single source of the bundled suites: suite, file name, generator,
seed and parameters.  Generators are deterministic, so a rerun reproduces every file byte for byte.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from scenarios import dumps
from scenarios.family import is_family_file
from scenarios.generators import generate
from scenarios.suites import SUITES_DIR

W4 = dict(links=4, width=0.2, link_length=0.9)
W6 = dict(links=6, width=0.2, link_length=0.8)

# (suite, name, generator, seed, params)
SUITES: list[tuple[str, str, str, int, dict]] = [
    # smoke: tiny and easy, for tests (each solved by RRTConnect in well under a second)
    ("smoke", "smoke_open_rod", "random_polygons", 1, dict(links=1, size=(8.0, 8.0), count=3, gap=1.0)),
    ("smoke", "smoke_open_4r", "random_polygons", 1, dict(W4, size=(10.0, 10.0), count=4, gap=1.0)),
    ("smoke", "smoke_door_4r", "door", 1, dict(W4, gap=1.6, thickness=0.2, size=(9.0, 6.0))),
    # quick: the benchmark's everyday suite
    ("quick", "quick_rp_4r_a", "random_polygons", 11, dict(W4, count=10)),
    ("quick", "quick_rp_4r_b", "random_polygons", 12, dict(W4, size=(14.0, 14.0), count=16, gap=0.7)),
    ("quick", "quick_rp_6r", "random_polygons", 13, dict(W6, size=(14.0, 14.0), count=12)),
    ("quick", "quick_rp_4r_fixed", "random_polygons", 14, dict(W4, base="fixed", count=14, gap=0.6)),
    ("quick", "quick_rp_narrow_4r", "random_polygons", 15, dict(W4, count=16, gap=0.45)),
    ("quick", "quick_door_rod", "door", 16, dict(links=1, link_length=1.0)),
    ("quick", "quick_door_4r", "door", 17, dict(W4)),
    ("quick", "quick_door_6r", "door", 18, dict(W6)),
    ("quick", "quick_corridor_4r", "corridor", 19, dict(W4)),
    ("quick", "quick_zigzag_4r", "zigzag", 20, dict(W4)),
    # paper: the paper's experiment -- random polygon worlds and narrow passages for a 4R arm
    # with a moving base, the Fig. env1-like corridor with a reversal, plus 6R.  Sized for the
    # reproduction run (20 seeds, 10 s / 30 s budgets, 5 planners) to take about 80 minutes on
    # 2 cores: failing sampling runs spend their whole 30 s in each narrow passage, so there are
    # three of those.  The zigzag and narrow random worlds are in `quick`.
    ("paper", "paper_rp_4r_1", "random_polygons", 101, dict(W4, size=(14.0, 14.0), count=16, gap=0.6)),
    ("paper", "paper_rp_4r_2", "random_polygons", 102, dict(W4, size=(14.0, 14.0), count=18, gap=0.6)),
    ("paper", "paper_door_4r", "door", 105, dict(W4)),
    ("paper", "paper_env1_4r", "corridor", 107, dict(W4, clutter=3, tags=["env1"])),
    ("paper", "paper_rp_6r", "random_polygons", 108, dict(W6, size=(14.0, 14.0), count=14, gap=0.6)),
    ("paper", "paper_corridor_6r", "corridor", 109, dict(W6)),
]


def build() -> dict[str, dict[str, str]]:
    """{suite: {file name: text}} for every bundled scenario."""
    out: dict[str, dict[str, str]] = {}
    for suite, name, kind, seed, params in SUITES:
        scenario = generate(kind, seed, name=name, **params)
        out.setdefault(suite, {})[f"{name}.json"] = dumps(scenario)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="only compare with the committed files")
    ap.add_argument("--png", type=Path, help="also draw every scenario into this folder")
    ap.add_argument("--verify", metavar="PLANNER", help="plan every scenario with this planner and report")
    ap.add_argument("--budget", type=float, default=1.0, help="planning budget for --verify, seconds")
    args = ap.parse_args(argv)
    from scenarios import atomic_write_text, loads

    suites = build()
    stale = 0
    for suite, files in suites.items():
        folder = SUITES_DIR / suite
        for fname, text in files.items():
            path = folder / fname
            same = path.exists() and path.read_text(encoding="utf-8") == text
            if args.check:
                if not same:
                    print(f"{path}: differs from its generator", file=sys.stderr)
                    stale += 1
            elif not same:
                atomic_write_text(path, text)
                print(f"wrote {path}")
        plain = (p.name for p in folder.glob("*.json") if not is_family_file(p))  # family files are hand-written
        for extra in sorted(set(plain) - set(files)):
            if args.check:
                print(f"{folder / extra}: not produced by tools/make_suites.py", file=sys.stderr)
                stale += 1
            else:
                (folder / extra).unlink()
                print(f"removed stale {folder / extra}")
    if args.png:
        from scenarios.plot import draw_scenario, new_axes, save_figure

        for suite, files in suites.items():
            for fname, text in files.items():
                s = loads(text, fname)
                fig, ax = new_axes(s)
                draw_scenario(ax, s)
                save_figure(fig, args.png / suite / fname.replace(".json", ".png"))
    if args.verify:
        from scenarios import get_planner

        plan = get_planner(args.verify)
        for suite, files in suites.items():
            for fname, text in files.items():
                s = loads(text, fname)
                t = time.perf_counter()
                res = plan(s, args.budget, 1)
                print(f"{suite}/{fname}: {res.status} solved={res.solved} {time.perf_counter() - t:.2f}s")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
