"""The time budget of one ``plan()`` call as a hard limit.

Every stage checks the deadline (:meth:`Deadline.check`) between its steps and raises
:class:`BudgetExhausted` with its name; :func:`wsplan.pipelines.default.plan` turns that into
``no_solution`` with the stage in ``reason`` and ``stats["budget_exhausted_in"]``.

A check between steps cannot stop one long step: a GEOS call (the union of thousands of
overlapping polygons, a triangulation with tens of thousands of vertices) runs for as long as it
takes.  :meth:`Deadline.bounded` runs such a piece of work in a worker thread (GEOS releases the
GIL) and returns at the deadline whether or not it has finished; the abandoned worker stops at
its own next check (it shares the deadline), so what runs on after ``plan()`` has returned is at
most the rest of one GEOS call.

Paper: no step of it; the paper sets no time limit.  The budget is the benchmark's contract, the
same hard limit for every planner.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable

BUDGET_EXHAUSTED = "time budget exhausted in stage "
INLINE_VERTICES = 2000  # Deadline.bounded runs work on at most this many polygon vertices inline


def exhausted(stage: str) -> str:
    """The ``reason`` of a plan that ran out of time in ``stage``."""
    return f"{BUDGET_EXHAUSTED}{stage}"


class BudgetExhausted(Exception):
    """The deadline passed during ``stage``."""

    def __init__(self, stage: str):
        super().__init__(exhausted(stage))
        self.stage = stage


@dataclass(frozen=True)
class Deadline:
    """A point in ``time.perf_counter()`` time (s) after which work stops; ``inf`` = none."""

    at: float = math.inf

    @classmethod
    def after(cls, seconds: float) -> "Deadline":
        return cls(time.perf_counter() + float(seconds))

    def remaining(self) -> float:
        return self.at - time.perf_counter()

    def expired(self) -> bool:
        return time.perf_counter() > self.at

    def check(self, stage: str) -> None:
        """Raise :class:`BudgetExhausted` for ``stage`` once the deadline has passed."""
        if self.at != math.inf and time.perf_counter() > self.at:
            raise BudgetExhausted(stage)

    def bounded(self, stage: str, work: Callable[[], Any], size: float = math.inf) -> Any:
        """``work()``, but raise :class:`BudgetExhausted` for ``stage`` at the deadline even if it
        is still running (module docstring).  Without a deadline, or for work on at most
        :data:`INLINE_VERTICES` vertices (``size``: a few milliseconds of GEOS, well within the
        slack; a worker thread costs ~0.3 ms), it simply runs here and the deadline is checked after."""
        self.check(stage)
        if self.at == math.inf or size <= INLINE_VERTICES:
            out = work()
            self.check(stage)
            return out
        outcome: list = []

        def run() -> None:
            try:
                outcome.append((True, work()))
            except BaseException as exc:  # handed to the caller below
                outcome.append((False, exc))

        worker = threading.Thread(target=run, name=f"wsplan-{stage}", daemon=True)
        worker.start()
        worker.join(max(0.0, self.remaining()))
        if not outcome:
            raise BudgetExhausted(stage)
        ok, value = outcome[0]
        if isinstance(value, BudgetExhausted):
            raise BudgetExhausted(stage) from None  # a check inside the work: this call's stage
        if not ok:
            raise value
        return value


NO_DEADLINE = Deadline()
