"""scenarios — the contract shared by every planner and the benchmark.

Scenario format (``wsplan-scenario/1``), planar-chain robot, collision world, path judge and
metrics, the planner interface and registry, scenario generators and the bundled suites.

The names below are imported on first use (a module ``__getattr__``), so a command that only
reads a scenario file does not pay for the collision engine, scipy or the generators.

Examples
--------
A scenario, the collision world every planner and the judge share, and the judge's verdict:

>>> import numpy as np
>>> import scenarios
>>> s = scenarios.load(scenarios.suite_paths("smoke")[0])
>>> world = scenarios.World(s)
>>> world.is_valid(s.start), world.is_valid(s.goal)
(True, True)
>>> straight = np.vstack([s.start, s.goal])
>>> scenarios.validate_path(s, straight).valid  # the door's wall is in the way
False
"""

from __future__ import annotations

import importlib
from typing import Any

_NAMES = {
    "geometry": ("DiscRoadmap", "disc_roadmap"),
    "judge": ("PathFile", "Verdict", "cspace_length", "keypoint_lower_bounds", "load_path", "lower_bound",
              "min_clearance", "path_metrics", "save_path", "sweep_length", "validate_path"),
    "io": ("atomic_write_bytes", "atomic_write_text", "check_output", "check_output_folder", "dumps_json", "jsonable",
           "replacing"),
    "model": ("FORMAT", "Robot", "Scenario", "ScenarioError", "dumps", "from_json", "load", "loads", "save"),
    "options": ("OptionError",),
    "status": ("STATUSES", "FAILED_STATUSES", "NO_RESULT_STATUSES"),
    "planning": ("Planner", "PlannerDeclaration", "PlanResult", "check_options", "declaration_of",
                 "declare", "finalize", "get_planner", "planner_names", "register"),
    "robot": ("PlanarChain", "wrap_angle"),
    "world": ("Contact", "World"),
    "capsules": ("link_distances", "segment_distances"),
    "generators": ("GENERATORS", "GeneratorError", "generate"),
    "suites": ("load_suite", "suite_names", "suite_paths"),
}
_MODULE_OF = {name: module for module, names in _NAMES.items() for name in names}

__all__ = list(_MODULE_OF)


def __getattr__(name: str) -> Any:
    module = _MODULE_OF.get(name)
    if module is None:
        if not name.startswith("__"):  # a submodule not imported yet: ``scenarios.plot``
            try:
                return importlib.import_module(f".{name}", __name__)
            except ModuleNotFoundError as exc:
                if exc.name != f"{__name__}.{name}":
                    raise
        raise AttributeError(f"module 'scenarios' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

