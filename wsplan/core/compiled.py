"""The one-off cost of wsplan's compiled stages (numba).

Each module with compiled functions compiles them, or loads them from numba's on-disk cache, at
import, through :func:`at_import`, so that nothing compiles inside a timed ``plan()`` call (as
:mod:`scenarios.kernel` does for the collision kernel).  :func:`compile_seconds` says what that
cost per module in this process; the benchmark records it in ``environment.json``.

Paper: no step of it (how the stages run, not what they do).
"""

from __future__ import annotations

import time
from typing import Callable

_SECONDS: dict[str, float] = {}


def at_import(module: str, warm_up: Callable[[], None]) -> None:
    """Run ``warm_up`` (calls that compile or load the module's functions) and keep its time."""
    t0 = time.perf_counter()
    warm_up()
    _SECONDS[module] = _SECONDS.get(module, 0.0) + time.perf_counter() - t0


def compile_seconds() -> dict[str, float]:
    """Seconds each module's warm-up took in this process, by module name (imported modules only)."""
    return dict(_SECONDS)
