"""The one budget policy of both pipelines: which share of the planning budget each strategy of the
list gets, and whether a strategy still runs (not in the paper, which gives its one pipeline the whole
budget; the departures are wsplan's fallbacks, :mod:`wsplan.pipelines.strategies`).

All times are ``time.perf_counter()`` seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, replace


@dataclass(frozen=True)
class BudgetPolicy:
    """Every share of the budget, owned in one place.

    t_start: when the ``plan()`` call started.
    end: when the strategies must have stopped (the deadline, or the end of a second opinion).
    attempts_share: where a last resort follows the FindNextState attempts, the share of the budget
        (from ``t_start``) after which the attempts give way to it; None = the attempts may take
        everything up to ``end``.
    passages_share: the share of the time left that the straight-through-passages retry may take,
        so that the last resort after it keeps its chance.
    pool_share: the share of the time left that the subdivision of one trail pool may take (the
        last pool of a round all of it), so that a pool it cannot realize leaves the next ones theirs.
    second_opinion_min_s: a second opinion on a trail path runs for as long again as the trails
        took, but at least this long (seconds).
    """

    t_start: float
    end: float
    attempts_share: float | None = None
    passages_share: float = 0.5
    pool_share: float = 0.5
    second_opinion_min_s: float = 0.5

    def until(self, strategy: str, now: float) -> float | None:
        """The deadline of ``strategy`` (its ``name``) starting at ``now``, or None where it must not
        start.  The trails and the attempts always start (they stop at their first check of the clock);
        the retries after them only while there is time left.

        Examples
        --------
        >>> policy = BudgetPolicy(t_start=0.0, end=10.0, attempts_share=0.5)
        >>> policy.until("trails", 1.0), policy.until("attempts", 1.0), policy.until("passages", 6.0)
        (10.0, 5.0, 8.0)
        >>> policy.until("search", 10.5) is None
        True
        """
        if strategy == "trails":
            return self.end
        if strategy == "attempts":
            if self.attempts_share is None:
                return self.end
            return min(self.end, self.t_start + self.attempts_share * (self.end - self.t_start))
        if now >= self.end:
            return None
        if strategy == "passages":
            return now + self.passages_share * (self.end - now)
        return self.end

    def second_opinion(self, now: float) -> "BudgetPolicy":
        """The policy of a second opinion on a trail path found at ``now``: it ends after as long
        again as the trails took (at least :attr:`second_opinion_min_s`), and no last resort
        follows its attempts.

        Examples
        --------
        >>> BudgetPolicy(t_start=0.0, end=10.0, attempts_share=0.5).second_opinion(0.2).end
        0.7
        """
        return replace(self, end=min(self.end, now + max(self.second_opinion_min_s, now - self.t_start)),
                       attempts_share=None)
