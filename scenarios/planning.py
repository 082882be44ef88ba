"""The one planner interface of the project and the registry that finds planners by name.

A planner is a callable ``plan(scenario, budget_s, seed, **options) -> PlanResult``, declared
by a :class:`PlannerDeclaration` (its name, function, options dataclass and capabilities) that
:func:`declare` attaches to the function as ``plan.declaration``.  Planners
register as entry points in the group ``wsplan.planners`` (see pyproject.toml), so ``scenarios``
never imports a planner package and third-party planners plug in the same way.  A planner can
also be named directly as ``"package.module:function"`` (test doubles, experiments).

:func:`finalize` is what every planner calls last: it turns the planner's claim into the
judge's verdict, so a path ``validate_path`` rejects is reported as ``invalid_path``.
"""

from __future__ import annotations

import functools
import importlib
import time
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from typing import TYPE_CHECKING, Any, Callable, Protocol

import numpy as np

from .options import OptionError, build_options, parse_settings

if TYPE_CHECKING:
    from .model import Scenario
    from .world import World



Snapshot = tuple[float, np.ndarray]  # (t_s from the start of the planning call, waypoints (N, 2+n))


@dataclass
class PlanResult:
    """What a planner returns.  ``solved`` is True only when the judge accepted ``waypoints``.

    ``progress`` is the planner's anytime record: a :data:`Snapshot` ``(t_s, waypoints)`` each
    time the best path it holds improves by its own measure, in time order, ``t_s`` in seconds
    from the start of the call.  The planner only copies paths (cheap, inside its timed call);
    the benchmark judges them after the call and turns them into ``[t_s, quality]`` points
    (``bench.progress``), so no planner is trusted with its own quality.  The returned
    ``waypoints`` are the last point whether or not they are also the last snapshot; a planner
    that records nothing leaves it empty.
    """

    solved: bool
    waypoints: np.ndarray  # (N, 2+n); first = start, last = goal when solved; may be empty
    time_s: float  # wall time of the planning call
    cpu_s: float = 0.0
    collision_checks: int = 0
    status: str = "ok"  # one of scenarios.status.STATUSES
    reason: str = ""
    stats: dict[str, Any] = field(default_factory=dict)
    progress: list[Snapshot] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {"solved": self.solved, "status": self.status, "reason": self.reason, "time_s": self.time_s,
                "cpu_s": self.cpu_s, "collision_checks": self.collision_checks,
                "waypoints": np.asarray(self.waypoints, dtype=float).tolist(), "stats": self.stats,
                "progress": [[float(t), np.asarray(W, dtype=float).tolist()] for t, W in self.progress]}


class Planner(Protocol):
    def __call__(self, scenario: Scenario, budget_s: float, seed: int, **options: Any) -> PlanResult: ...


def finalize(scenario: Scenario, claimed: bool, waypoints, time_s: float, cpu_s: float, collision_checks: int,
             stats: dict[str, Any] | None = None, reason: str = "", world: World | None = None,
             progress: list[Snapshot] | None = None) -> PlanResult:
    """Judge a planner's claimed path and build its :class:`PlanResult`.

    ``progress``: the planner's path snapshots (see :class:`PlanResult`), kept as they are,
    solved or not (a run that ends unsolved keeps them too; the benchmark ignores them then).

    The judge's own checks do not count toward ``collision_checks``, and its time is in the
    stats as ``judge_s`` and ``judge_cpu_s`` (they are the referee's, the same for every planner;
    the benchmark takes that time off the call it times, ``bench.metrics``).

    Examples
    --------
    >>> import numpy as np
    >>> from scenarios import Robot, Scenario
    >>> s = Scenario("open", (0, 0, 4, 2), [], Robot((0.5, 0.5), 0.2), np.r_[0.5, 1, 0, 0], np.r_[2.5, 1, 0, 0])
    >>> finalize(s, True, [s.start, s.goal], 0.1, 0.1, 10).status  # the judge accepts the straight path
    'ok'
    >>> r = finalize(s, True, [s.start, s.start], 0.1, 0.1, 10)  # a claim the judge rejects
    >>> r.solved, r.status, r.reason
    (False, 'invalid_path', 'last waypoint is not the goal')
    """
    from .judge import validate_path
    from .world import World

    stats = dict(stats or {})
    empty = waypoints is None or not len(waypoints)
    W = np.zeros((0, scenario.robot.dof)) if empty else np.asarray(waypoints, dtype=float)
    snapshots = list(progress or [])
    if not claimed:
        return PlanResult(False, W, time_s, cpu_s, collision_checks, "no_solution", reason or "no solution", stats,
                          snapshots)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    verdict = validate_path(scenario, W, World(scenario))
    # the referee's time, not the planner's: the benchmark takes it off the call it times (bench.metrics)
    stats["judge_s"], stats["judge_cpu_s"] = time.perf_counter() - wall0, time.process_time() - cpu0
    stats["judge_dense_states"] = verdict.dense_states
    if not verdict.valid:
        return PlanResult(False, W, time_s, cpu_s, collision_checks, "invalid_path", verdict.reason, stats, snapshots)
    return PlanResult(True, W, time_s, cpu_s, collision_checks, "ok", "", stats, snapshots)


# ----------------------------------------------------------------------------- declarations


@dataclass(frozen=True)
class PlannerDeclaration:
    """What a planner declares about itself; the option checks and ``--help-options`` read it.

    name: the registered name (its entry point in the group ``wsplan.planners``).
    function: ``plan(scenario, budget_s, seed, **options) -> PlanResult``.
    options: the options dataclass: one field per option with its documented default and unit,
        ranges and choices declared with :func:`scenarios.options.option`.
    optimizing: spends its whole budget improving the path (else it stops at its first solution).
    deterministic: the same scenario and seed give the same path (when the budget does not cut
        the run short).
    """

    name: str
    function: Callable[..., PlanResult]
    options: type
    optimizing: bool
    deterministic: bool

    def check(self, options: dict[str, Any]) -> Any:
        """The options dataclass built from ``options``; :class:`OptionError` naming a bad one."""
        return build_options(self.options, dict(options), self.name)


def declare(function: Callable[..., PlanResult], name: str, options: type, *, optimizing: bool,
            deterministic: bool) -> PlannerDeclaration:
    """Declare ``function`` as the planner ``name`` (attached as ``function.declaration``).

    Examples
    --------
    >>> from dataclasses import make_dataclass
    >>> DemoOptions = make_dataclass("DemoOptions", [("tries", int, 1)])
    >>> def demo(scenario, budget_s, seed, **options):
    ...     return finalize(scenario, False, None, 0.0, 0.0, 0)
    >>> declaration = declare(demo, "demo", DemoOptions, optimizing=False, deterministic=True)
    >>> demo.declaration is declaration, declaration.check({"tries": 3})
    (True, DemoOptions(tries=3))
    """
    declaration = PlannerDeclaration(name, function, options, optimizing, deterministic)
    function.declaration = declaration
    return declaration


def declaration_of(planner: Planner) -> tuple[PlannerDeclaration | None, dict[str, Any]]:
    """The declaration behind ``planner`` (None if it has none) and the options a variant fixes.

    Examples
    --------
    >>> declaration, fixed = declaration_of(get_planner("rrtconnect+range=0.5"))
    >>> declaration.name, declaration.optimizing, fixed
    ('rrtconnect', False, {'range': 0.5})
    """
    fixed: dict[str, Any] = {}
    while isinstance(planner, functools.partial):
        fixed = {**planner.keywords, **fixed}
        planner = planner.func
    return getattr(planner, "declaration", None), fixed


# ----------------------------------------------------------------------------- registry

_EXTRA: dict[str, Planner] = {}


def register(name: str, planner: Planner) -> None:
    """Register a planner in this process (entry points are the persistent way).

    Examples
    --------
    >>> def demo(scenario, budget_s, seed, **options):
    ...     return finalize(scenario, False, None, 0.0, 0.0, 0)
    >>> register("demo_planner", demo)
    >>> get_planner("demo_planner") is demo, "demo_planner" in planner_names()
    (True, True)
    >>> del _EXTRA["demo_planner"]  # this example's clean-up
    """
    _EXTRA[name] = planner


def check_options(planner: Planner, options: dict[str, Any]) -> None:
    """Raise :class:`OptionError` if ``planner`` would reject ``options``, without planning.

    A declared planner's options are checked against its declaration (name, type, range, see
    :func:`declare`); an undeclared one (a test double, ``module:function``) accepts whatever it
    is given.

    Examples
    --------
    >>> check_options(get_planner("rrt"), {"range": 0.5})
    >>> check_options(get_planner("rrt"), {"range": -1})
    Traceback (most recent call last):
    ...
    scenarios.options.OptionError: rrt option range: expected a number > 0, or null, got -1
    """
    declaration, fixed = declaration_of(planner)
    if declaration is not None:
        declaration.check({**fixed, **options})


def planner_names() -> list[str]:
    """The registered planner names (entry points of the group ``wsplan.planners`` and :func:`register`), sorted.

    Examples
    --------
    >>> {"wsplan", "rrtconnect", "prm"} <= set(planner_names())
    True
    """
    names = {ep.name for ep in entry_points(group="wsplan.planners")} | set(_EXTRA)
    return sorted(names)


def get_planner(name: str) -> Planner:
    """Look a planner up by registered name, or load ``module:function``.  KeyError if unknown.

    A *variant* fixes options in the name: ``"prm+max_samples=4000"`` is ``prm`` called with
    ``max_samples=4000`` (values parsed as JSON when they can be), so a benchmark can run and
    label several settings of one planner side by side.  A dotted key sets one field of a nested
    options dataclass: ``"wsplan+coordination.alpha_decay=1"``.

    Examples
    --------
    >>> get_planner("rrtconnect").declaration.name
    'rrtconnect'
    >>> get_planner("nope")
    Traceback (most recent call last):
    ...
    KeyError: "unknown planner 'nope'; known: ..."
    """
    base, *settings = name.split("+")
    if settings:
        try:
            options = parse_settings(settings, f"planner variant {name!r}")
        except OptionError as exc:
            raise KeyError(str(exc)) from None
        planner = get_planner(base)
        check_options(planner, options)
        return functools.partial(planner, **options)
    if name in _EXTRA:
        return _EXTRA[name]
    for ep in entry_points(group="wsplan.planners"):
        if ep.name == name:
            return ep.load()
    if ":" in name:
        mod, _, fn = name.partition(":")
        try:
            return getattr(importlib.import_module(mod), fn)
        except (ImportError, AttributeError) as exc:
            raise KeyError(f"cannot load planner {name!r}: {exc}") from None
    raise KeyError(f"unknown planner {name!r}; known: {', '.join(planner_names())}")
