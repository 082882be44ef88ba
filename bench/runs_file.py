"""The run log of a benchmark folder: ``runs.jsonl``, one JSON row per finished run, appended and
fsynced as each run ends, and its compressed archive ``runs.jsonl.gz``; every reader takes both,
the first row of each run key kept (so ``--resume`` and a torn last line are safe).

A run's key is (scenario, planner, seed, budget): two rows with the same key are the same run.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from scenarios.io import dumps_json

RUNS_FILE = "runs.jsonl"


def run_key(scenario: str, planner: str, seed: int, budget_s: float) -> tuple[str, str, int, float]:
    return (str(scenario), str(planner), int(seed), round(float(budget_s), 6))


def row_key(row: dict[str, Any]) -> tuple[str, str, int, float]:
    return run_key(row["scenario"], row["planner"], row["seed"], row["budget_s"])


def archive_path(path: str | os.PathLike) -> Path:
    """The compressed archive beside a runs.jsonl (``runs.jsonl.gz``), written by :func:`archive_runs`."""
    return Path(path).with_name(Path(path).name + ".gz")


def has_runs(path: str | os.PathLike) -> bool:
    """A runs.jsonl or its archive exists."""
    return Path(path).exists() or archive_path(path).exists()


def load_runs(path: str | os.PathLike, skipped: list[int] | None = None) -> list[dict[str, Any]]:
    """Rows of a runs.jsonl and of its archive (``runs.jsonl.gz``, read first), first occurrence of each key kept.

    A line that is not a run row is skipped, and its number (from 1, in its own file) appended to
    ``skipped``: a killed writer tears its last line, and after ``--resume`` that line sits among
    the others."""
    import gzip

    rows: list[dict[str, Any]] = []
    seen: set = set()
    for p, opener in ((archive_path(path), gzip.open), (Path(path), open)):
        if not p.exists():
            continue
        with opener(p, "rt", encoding="utf-8") as fh:
            for number, line in enumerate(fh, 1):
                line = line.strip()
                if not line:
                    continue
                try:
                    row = json.loads(line)
                    key = row_key(row)
                except (json.JSONDecodeError, KeyError, TypeError, ValueError):
                    if skipped is not None:
                        skipped.append(number)
                    continue
                if key not in seen:
                    seen.add(key)
                    rows.append(row)
    return rows


def archive_runs(path: str | os.PathLike) -> int:
    """Move every row of a runs.jsonl into its archive ``runs.jsonl.gz`` (merged with the archive's
    rows, one per key, written to a temporary file and renamed), then remove the runs.jsonl; returns
    the rows archived.  A results folder kept in git stays small this way, and every command reads
    the archive as it reads runs.jsonl (``--resume`` appends new runs to a fresh runs.jsonl)."""
    import gzip

    rows = load_runs(path)
    target = archive_path(path)
    tmp = target.with_name(target.name + ".tmp")
    with tmp.open("wb") as raw, gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as gz:
        gz.write("".join(dumps_json(r) + "\n" for r in rows).encode("utf-8"))  # no name, no time: same rows, same bytes
    os.replace(tmp, target)
    Path(path).unlink(missing_ok=True)
    return len(rows)


class RunLog:
    """Append-only ``runs.jsonl``: one JSON object per line, fsynced per run, never a duplicate key."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.keys = {row_key(r) for r in load_runs(self.path)}
        self._fh = self.path.open("a", encoding="utf-8")
        if self.path.stat().st_size:
            with self.path.open("rb") as fh:
                fh.seek(-1, os.SEEK_END)
                if fh.read(1) != b"\n":  # a torn line from a killed run: end it so the next row parses
                    self._fh.write("\n")

    def append(self, row: dict[str, Any]) -> bool:
        key = row_key(row)
        if key in self.keys:
            return False
        self._fh.write(dumps_json(row) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.keys.add(key)
        return True

    def close(self) -> None:
        self._fh.close()


__all__ = ["RUNS_FILE", "RunLog", "archive_path", "archive_runs", "has_runs", "load_runs", "row_key", "run_key"]
