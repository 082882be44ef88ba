"""Anytime progress of a run and the statistics of time to quality (DESIGN.md "Metrics", Progress).

* :func:`bench.metrics.judged_progress` (in the worker, which must not import pandas: pyarrow
  starts a thread) turns a planner's path snapshots (``PlanResult.progress``) into the row's
  ``progress``: ``[t_s, quality]`` points, the judge's quality (sweep length / lower bound) of
  the best path held at ``t_s``.  It runs after the timed call.  A snapshot counts
  only if its quality is below the best so far and the judge certifies it (the same
  :func:`scenarios.validate_path` as the returned path); the last point is the returned path.
* :func:`time_to_quality`: the first ``t_s`` at which a run's quality is at most ``q`` (∞ if never).
* :func:`median_interval`: the distribution-free interval of a median from order statistics
  (the binomial construction of Planner Developer Tools), with ∞ for runs that never got there.
* :func:`quality_table`: per group (scenario or family) and planner, the median time to each
  quality threshold with that interval, and the fraction of runs that reach it with its
  Wilson interval (:func:`bench.metrics.wilson_interval`).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np
import pandas as pd

DEFAULT_THRESHOLDS: tuple[float, ...] = (1.5, 1.25, 1.15)
REFERENCE_THRESHOLD = "ref"  # the label of "the reference planner's median final quality on that group"
LEVEL = 0.95


def path_times(runs: pd.DataFrame) -> pd.Series:
    """When each run's returned path existed: its ``time_s``, or for an optimizing planner (which
    improves its path until its budget; its ``time_s`` is to its first solution) the budget.

    >>> runs = pd.DataFrame({"time_s": [0.2, 0.01], "budget_s": [5.0, 5.0], "stat_optimizing": [None, True]})
    >>> path_times(runs).tolist()
    [0.2, 5.0]
    """
    if "stat_optimizing" not in runs:
        return runs["time_s"].astype(float)
    optimizing = runs["stat_optimizing"].astype("boolean").fillna(False).to_numpy(dtype=bool)
    return runs["time_s"].astype(float).where(~optimizing, runs["budget_s"].astype(float))


def fallback_progress(solved: bool, quality: float | None, path_time_s: float) -> list[list[float]]:
    """The progress of a row recorded before progress was: its returned path at the time it existed."""
    if not solved or quality is None or not math.isfinite(float(quality)):
        return []
    return [[float(path_time_s), float(quality)]]


def time_to_quality(progress, q: float) -> float:
    """The first ``t_s`` of ``progress`` (``[t_s, quality]`` points) with quality ≤ ``q``; ∞ if none.

    >>> time_to_quality([[0.2, 1.8], [0.5, 1.3], [2.0, 1.1]], 1.25)
    2.0
    >>> time_to_quality([[0.2, 1.8], [0.5, 1.3]], 1.3), time_to_quality([], 2.0)
    (0.5, inf)
    """
    for t, quality in progress or []:
        if quality is not None and quality <= q:
            return float(t)
    return math.inf


@lru_cache(maxsize=512)
def median_ranks(n: int, level: float = LEVEL) -> tuple[int, int, float] | None:
    """Zero-based indices ``(lo, hi)`` into ``n`` sorted values bounding their median at ``level``, and the coverage.

    The binomial construction of Planner Developer Tools: the true median lies between the
    order statistics of ranks ``l < u`` (one-based) with probability ``P(l <= B < u)`` for
    ``B ~ Binomial(n, 1/2)``; of the pairs whose coverage reaches ``level``, the narrowest
    (``u - l`` smallest), then the one most nearly symmetric about the middle rank, then the
    lower one.  None when no pair reaches ``level`` (n < 6 at 95%).

    >>> median_ranks(100)
    (39, 59, 0.9539559330706...)
    >>> median_ranks(5) is None
    True
    """
    from scipy.stats import binom

    if n < 2:
        return None
    cdf = binom.cdf(np.arange(-1, n + 1), n, 0.5)  # cdf[k + 1] = P(B <= k)
    middle = (n + 1) / 2
    best = None
    for width in range(1, n):
        for l in range(1, n - width + 1):
            u = l + width
            coverage = float(cdf[u] - cdf[l])  # P(l <= B <= u - 1)
            if coverage >= level:
                key = (abs((l + u) / 2 - middle), l)
                if best is None or key < best[0]:
                    best = (key, l, u, coverage)
        if best is not None:
            return best[1] - 1, best[2] - 1, best[3]
    return None


def median_interval(values, level: float = LEVEL) -> tuple[float, float, float]:
    """The median of ``values`` (∞ allowed: a run that never got there) and its order-statistic interval.

    No interval (NaN, NaN) while the median is ∞ or when too few values give one.

    >>> median_interval([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, math.inf])
    (4.0, 1.0, inf)
    >>> median_interval([1.0, math.inf, math.inf])
    (inf, nan, nan)
    """
    x = np.sort(np.asarray(values, dtype=float))
    if not len(x):
        return math.nan, math.nan, math.nan
    median = float(np.median(x)) if np.isfinite(x[(len(x) - 1) // 2:len(x) // 2 + 1]).all() else math.inf
    ranks = median_ranks(len(x), level)
    if median == math.inf or ranks is None:
        return median, math.nan, math.nan
    return median, float(x[ranks[0]]), float(x[ranks[1]])


def threshold_label(q: float | str) -> str:
    """The column label of a threshold: ``1.25`` -> ``"1.25"``, the reference's -> ``"ref"``."""
    return q if isinstance(q, str) else f"{q:g}"


def parse_thresholds(text: str) -> tuple[float, ...]:
    """``"1.2,1.1"`` -> ``(1.2, 1.1)``; ValueError naming the first value that is not a number > 1.

    >>> parse_thresholds("1.2, 1.1")
    (1.2, 1.1)
    >>> parse_thresholds("1.2,0.9")
    Traceback (most recent call last):
    ...
    ValueError: --quality: '0.9' is not a number > 1 (a quality is sweep length / lower bound, at least 1)
    """
    out = []
    for part in text.split(","):
        try:
            q = float(part)
        except ValueError:
            q = math.nan
        if not (math.isfinite(q) and q > 1):
            raise ValueError(f"--quality: {part.strip()!r} is not a number > 1 (a quality is sweep length / lower "
                             "bound, at least 1)")
        out.append(q)
    return tuple(out)


def reference_qualities(df: pd.DataFrame, group: str, reference: str) -> pd.Series:
    """Per group, the reference planner's median final quality over its solved runs."""
    ref = df[(df["planner"] == reference) & df["solved"]]
    return pd.to_numeric(ref["quality"], errors="coerce").groupby(ref[group]).median()


def times_to_quality(df: pd.DataFrame, q: float | pd.Series) -> np.ndarray:
    """Each run's time to quality ``q`` (a number, or per run as a Series aligned with ``df``)."""
    qs = q.to_numpy(dtype=float) if isinstance(q, pd.Series) else np.full(len(df), float(q))
    return np.array([time_to_quality(p, qq) if math.isfinite(qq) else math.inf
                     for p, qq in zip(df["progress"], qs)], dtype=float)


def quality_table(df: pd.DataFrame, group: str, reference: str, thresholds=DEFAULT_THRESHOLDS,
                  level: float = LEVEL, ref_by: str | None = None) -> pd.DataFrame:
    """Per (``group``, planner): for each threshold (and ``ref``, the reference's median final quality
    on the run's ``ref_by`` group, default ``group``), ``ttq_<q>_median_s``, ``ttq_<q>_lo_s``,
    ``ttq_<q>_hi_s`` (order-statistic interval) and ``reach_<q>_rate``, ``reach_<q>_lo``,
    ``reach_<q>_hi`` (Wilson: the runs that reach it at all), plus ``ref_quality`` (when
    ``ref_by`` is ``group``), ``progress_errors`` (runs whose progress could not be read) and
    ``progress_rejected`` (snapshots the judge rejected).  ``df`` needs a ``progress`` column
    (:func:`bench.report.load_frame` fills it)."""
    from .metrics import wilson_interval  # bench.metrics imports this module

    if df.empty:
        return pd.DataFrame()
    ref_by = ref_by or group
    ref_q = reference_qualities(df, ref_by, reference)
    run_ref = df[ref_by].map(ref_q).astype(float)
    rows = []
    for (g, planner), part in df.groupby([group, "planner"], sort=True):
        own = float(ref_q.get(g, math.nan)) if ref_by == group else math.nan
        row: dict[str, Any] = {group: g, "planner": planner, "ref_quality": own}
        for q in list(thresholds) + [REFERENCE_THRESHOLD]:
            label = threshold_label(q)
            t = times_to_quality(part, run_ref.loc[part.index] if q == REFERENCE_THRESHOLD else q)
            median, lo, hi = median_interval(t, level)
            k = int(np.isfinite(t).sum())
            r_lo, r_hi = wilson_interval(k, len(t), level)
            row.update({f"ttq_{label}_median_s": median, f"ttq_{label}_lo_s": lo, f"ttq_{label}_hi_s": hi,
                        f"reach_{label}_rate": k / len(t), f"reach_{label}_lo": r_lo, f"reach_{label}_hi": r_hi})
        errors = part["stat_progress_error"] if "stat_progress_error" in part else pd.Series(dtype=object)
        row["progress_errors"] = int(errors.fillna("").astype(str).str.len().gt(0).sum())
        rejected = part["stat_progress_rejected"] if "stat_progress_rejected" in part else pd.Series(dtype=float)
        row["progress_rejected"] = int(pd.to_numeric(rejected, errors="coerce").fillna(0).sum())
        rows.append(row)
    return pd.DataFrame(rows)


def best_so_far(progress, times: np.ndarray) -> np.ndarray:
    """A run's best quality held at each of ``times`` (∞ before its first point)."""
    out = np.full(len(times), math.inf)
    for t, q in progress or []:
        out[times >= t] = np.minimum(out[times >= t], q)
    return out


__all__ = ["fallback_progress", "time_to_quality", "median_ranks", "median_interval",
           "parse_thresholds", "threshold_label", "quality_table", "times_to_quality", "reference_qualities",
           "best_so_far", "path_times", "DEFAULT_THRESHOLDS", "REFERENCE_THRESHOLD", "LEVEL"]
