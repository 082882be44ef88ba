"""Re-judge the saved paths of a benchmark folder with today's judge, counting per planner the
paths that are valid at the judge's samples but not certified between them.

    .venv/bin/python -m bench.experiments.rejudge DIR [DIR ...]

Reads ``DIR/paths/<scenario>/<planner>-s<seed>-b<budget>.json`` and ``DIR/scenarios/*.json``
(both written by ``wsplan bench``) and prints, per planner: paths, sample-valid ones, certified
ones, and the sample-valid but uncertified ones with the judge's reason for the first few.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

from scenarios import World, load, load_path, validate_path


def rejudge(folder: Path) -> dict[str, dict[str, object]]:
    scenes = {p.stem: load(p) for p in sorted((folder / "scenarios").glob("*.json"))}
    worlds = {name: World(sc) for name, sc in scenes.items()}
    out: dict[str, dict[str, object]] = defaultdict(lambda: {"paths": 0, "sample_valid": 0, "certified": 0,
                                                             "uncertified": []})
    for f in sorted((folder / "paths").glob("*/*.json")):
        pf = load_path(f)
        if not pf.solved or pf.scenario not in scenes or len(pf.waypoints) == 0:
            continue
        v = validate_path(scenes[pf.scenario], pf.waypoints, worlds[pf.scenario])
        row = out[pf.planner]
        row["paths"] += 1
        row["sample_valid"] += v.sample_valid
        row["certified"] += v.certified
        if v.sample_valid and not v.certified:
            row["uncertified"].append(f"{f.parent.name}/{f.name}: {v.reason}")
    return dict(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+", type=Path)
    args = ap.parse_args(argv)
    for folder in args.dirs:
        if not (folder / "paths").is_dir():
            print(f"{folder}: no paths/ folder (written by wsplan bench)", file=sys.stderr)
            return 2
        print(f"## {folder}")
        print(f"{'planner':18s} {'paths':>6s} {'sample-valid':>13s} {'certified':>10s} {'uncertified':>12s}")
        for planner, row in sorted(rejudge(folder).items()):
            print(f"{planner:18s} {row['paths']:6d} {row['sample_valid']:13d} {row['certified']:10d} "
                  f"{len(row['uncertified']):12d}")
            for line in row["uncertified"][:3]:
                print(f"    {line}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
