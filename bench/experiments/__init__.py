"""One-off measurements behind the project's design choices, apart from the product.

Each module is a script, run as ``python -m bench.experiments.NAME --help``:

* ``ab_trees`` -- two checkouts interleaved on the same scenarios: the ratio a change makes;
* ``micro`` -- collision checks per state of the world's backends;
* ``ompl_checks_rate`` -- checks per second through OMPL, kernel and shapely in one run;
* ``decomposition_scaling`` -- the workspace decomposition's time against the obstacle count;
* ``disc_path_speed`` -- corridor disc paths, compiled against the shapely reference, interleaved;
* ``wsplan_targets`` -- wsplan per scenario against its per-scenario targets, in one process;
* ``startup_times`` -- start-up time of the ``wsplan`` command, per code tree;
* ``generation_time`` -- instance generation time of a suite's families;
* ``rejudge`` -- a benchmark folder's saved paths re-judged with today's judge;
* ``ablations`` -- wsplan with each departure from the paper switched off, and ``wsplan_paper``.

The product (``wsplan bench``, ``report``, ``compare``, the paper reproduction) never imports them.
"""

from __future__ import annotations

from pathlib import Path


def scenario_paths(items: list[str], default: str = "smoke") -> list[Path]:
    """Scenario files named on a command line: ``.json`` files as given, anything else a suite."""
    from scenarios.suites import suite_paths

    out: list[Path] = []
    for item in items or [default]:
        out.extend([Path(item)] if item.endswith(".json") else suite_paths(item))
    return out
