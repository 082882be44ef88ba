"""The light commands import only what they use; ``--version`` names the code that runs."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOOR = ROOT / "scenarios" / "suites" / "quick" / "quick_door_4r.json"
FAMILY = ROOT / "scenarios" / "suites" / "families" / "door_4r.family.json"

# Runs `wsplan ARGS` in a fresh interpreter and prints the top-level modules loaded at exit (last stderr line).
_REPORT_MODULES = ("import atexit, json, sys\n"
                   "atexit.register(lambda: print(json.dumps(sorted({m.split('.')[0] for m in sys.modules})),"
                   " file=sys.stderr))\n"
                   "from bench.cli import main\n"
                   "sys.exit(main(sys.argv[1:]))\n")


def modules_loaded_by(*args: str) -> tuple[subprocess.CompletedProcess, set[str]]:
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    r = subprocess.run([sys.executable, "-c", _REPORT_MODULES, *args], capture_output=True, text=True, cwd=ROOT,
                       env=env, timeout=120)
    return r, set(json.loads(r.stderr.strip().splitlines()[-1]))


HEAVY = {"ompl", "fcl", "scipy", "trimesh", "numba", "matplotlib", "pandas"}


@pytest.mark.parametrize("args, also_absent", [
    (["--help"], {"numpy", "shapely", "baselines"}),
    (["scenario", "--help"], {"numpy", "shapely"}),
    (["plan", "--help"], {"numpy", "shapely"}),
    (["scenario", "list", "quick"], set()),
    (["scenario", "check", str(DOOR)], set()),
    # family files name their generator and its parameters: checking them imports the generators, not scipy
    (["scenario", "list", "families"], set()),
    (["scenario", "check", str(FAMILY)], set()),
])
def test_light_commands_do_not_import_the_planners_or_the_heavy_libraries(args, also_absent):
    r, loaded = modules_loaded_by(*args)
    assert r.returncode == 0, r.stderr
    unwanted = loaded & (HEAVY | also_absent)
    assert not unwanted, f"wsplan {' '.join(args)} imported {sorted(unwanted)}"


def test_scenario_check_still_checks_the_start_and_goal_states(tmp_path):
    data = json.loads(DOOR.read_text())
    x, y = data["start"]["base"]  # a small square obstacle on the start's base point
    square = [[x - 0.1, y - 0.1], [x + 0.1, y - 0.1], [x + 0.1, y + 0.1], [x - 0.1, y + 0.1]]
    data["obstacles"].append({"polygon": square})
    bad = tmp_path / "start_in_obstacle.json"
    bad.write_text(json.dumps(data))
    r, loaded = modules_loaded_by("scenario", "check", str(bad))
    assert r.returncode == 2
    assert "start: invalid start state" in r.stdout
    assert not loaded & {"ompl", "fcl", "scipy"}


def test_version_names_the_package_version_and_the_commit():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-m", "bench", "--version"], capture_output=True, text=True, cwd=ROOT, env=env,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    line = r.stdout.strip()
    assert re.fullmatch(r"wsplan \d+\.\d+\.\d+\S*( \(commit [0-9a-f]{7,}(\+dirty)?\))?", line), line
    if (ROOT / ".git").exists():
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True, text=True).stdout
        commit = re.search(r"commit ([0-9a-f]+)", line).group(1)
        assert head.startswith(commit)


def test_environment_records_the_version_string():
    from bench.report import environment_info
    from bench.version import version_string

    assert environment_info()["software"]["wsplan_version"] == version_string()
