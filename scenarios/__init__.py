"""scenarios — the contract shared by every planner and the benchmark.

Scenario format (``wsplan-scenario/1``), planar-chain robot, collision world, path judge and
metrics, the planner interface and registry, scenario generators and the bundled suites.
"""

from .geometry import DiscRoadmap, disc_roadmap
from .judge import (PathFile, Verdict, cspace_length, keypoint_lower_bounds, load_path, lower_bound, min_clearance,
                    path_metrics, save_path, sweep_length, validate_path)
from .model import FORMAT, Robot, Scenario, ScenarioError, atomic_write_text, dumps, from_json, load, loads, save
from .planning import (STATUSES, OptionError, Planner, PlanResult, check_options, finalize, get_planner,
                       planner_names, register)
from .robot import PlanarChain, wrap_angle
from .world import Contact, World, segment_distances
from .generators import GENERATORS, GeneratorError, generate
from .suites import load_suite, suite_names, suite_paths

__all__ = [
    "FORMAT", "Robot", "Scenario", "ScenarioError", "load", "loads", "save", "dumps", "from_json", "atomic_write_text",
    "PlanarChain", "wrap_angle", "World", "Contact", "segment_distances", "DiscRoadmap", "disc_roadmap",
    "Verdict", "validate_path", "sweep_length", "lower_bound", "keypoint_lower_bounds", "cspace_length",
    "min_clearance", "path_metrics", "PathFile", "save_path", "load_path",
    "PlanResult", "Planner", "OptionError", "check_options", "finalize", "get_planner", "planner_names", "register", "STATUSES",
    "GENERATORS", "GeneratorError", "generate", "load_suite", "suite_names", "suite_paths",
]
