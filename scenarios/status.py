"""The status of a run: the one definition the planners, the runner, the metrics and the report share.

Standard library only, so the benchmark's runner can name them before it imports numpy (its
workers pin themselves to a core first).
"""

STATUSES = ("ok", "no_solution", "invalid_path", "timeout", "crash", "error", "out_of_memory")
# a run that failed (as opposed to one that ran and found no solution): the report counts each
FAILED_STATUSES = ("invalid_path", "timeout", "crash", "error", "out_of_memory")
# a run that returned no result at all (killed at a limit, crashed, or an error before planning): the
# benchmark writes its row itself (``bench.metrics.failure_row``)
NO_RESULT_STATUSES = ("timeout", "crash", "error", "out_of_memory")

__all__ = ["STATUSES", "FAILED_STATUSES", "NO_RESULT_STATUSES"]
