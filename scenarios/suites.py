"""Bundled scenario suites and scenario folders.

A suite is a folder of ``*.json`` scenario files and ``*.family.json`` family files
(:mod:`scenarios.family`).  The bundled ones live in ``scenarios/suites/<suite>/`` (package
data; regenerate the plain scenario files with ``tools/make_suites.py``).  Everywhere a suite
name is accepted, a folder path works too, so adding a scenario is dropping a JSON file into a
folder, and adding a hundred generated ones is dropping a family file.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from .family import FAMILY_SUFFIX, Expansion, Family, SkippedSeed, expand, is_family_file, load_family
from .model import Scenario, ScenarioError, load

SUITES_DIR = Path(__file__).resolve().parent / "suites"


def suite_names() -> list[str]:
    """Names of the bundled suites (folders of ``scenarios/suites`` holding scenario or family files).

    Examples
    --------
    >>> {"smoke", "quick", "paper", "families"} <= set(suite_names())
    True
    """
    if not SUITES_DIR.is_dir():
        return []
    return sorted(p.name for p in SUITES_DIR.iterdir() if p.is_dir() and any(p.glob("*.json")))


def suite_dir(name_or_dir: str | os.PathLike) -> Path:
    """The folder of a bundled suite name, or ``name_or_dir`` itself when it is a folder.

    Examples
    --------
    >>> suite_dir("smoke") == SUITES_DIR / "smoke"
    True
    >>> suite_dir("no_such_suite")
    Traceback (most recent call last):
    ...
    scenarios.model.ScenarioError: no_such_suite: no such suite or folder (bundled suites: ...)
    """
    text = str(name_or_dir)
    if (SUITES_DIR / text).is_dir() and os.sep not in text and "/" not in text:
        return SUITES_DIR / text
    path = Path(name_or_dir)
    if path.is_dir():
        return path
    known = ", ".join(suite_names()) or "none"
    raise ScenarioError(text, "", f"no such suite or folder (bundled suites: {known})")


def _files(name_or_dir: str | os.PathLike) -> tuple[list[Path], list[Path]]:
    folder = suite_dir(name_or_dir)
    every = sorted(folder.glob("*.json"))
    if not every:
        raise ScenarioError(str(name_or_dir), "", f"folder {folder} holds no *.json scenario or family files")
    return [p for p in every if not is_family_file(p)], [p for p in every if is_family_file(p)]


def suite_paths(name_or_dir: str | os.PathLike) -> list[Path]:
    """The plain scenario files of a suite, sorted by file name (family files are :func:`family_paths`).

    Examples
    --------
    >>> [p.name for p in suite_paths("smoke")]
    ['smoke_door_4r.json', 'smoke_open_4r.json', 'smoke_open_rod.json']
    """
    return _files(name_or_dir)[0]


def family_paths(name_or_dir: str | os.PathLike) -> list[Path]:
    """The ``*.family.json`` files of a suite, sorted by file name.

    Examples
    --------
    >>> len(family_paths("families")), family_paths("smoke")
    (12, [])
    """
    return _files(name_or_dir)[1]


@dataclass(frozen=True)
class SuiteEntry:
    """One scenario of an expanded suite: a plain file, or a family instance (``family`` and ``seed`` set)."""

    scenario: Scenario
    data: bytes  # the exact file bytes (read, or generated)
    source: str  # the file, or "<family file>[seed <s>]"
    family: str = ""
    seed: int | None = None


@dataclass
class Suite:
    """A suite with its families expanded; ``skipped`` lists the seeds no instance could be built for."""

    entries: list[SuiteEntry] = field(default_factory=list)
    families: list[Family] = field(default_factory=list)
    skipped: list[SkippedSeed] = field(default_factory=list)


def expand_suite(name_or_dir: str | os.PathLike) -> Suite:
    """Load every plain scenario and expand every family of a suite (bad files raise ScenarioError).

    Family files are all validated before any instance is generated, so a bad family fails fast.

    Examples
    --------
    >>> suite = expand_suite("smoke")
    >>> [entry.scenario.name for entry in suite.entries], suite.skipped
    (['smoke_door_4r', 'smoke_open_4r', 'smoke_open_rod'], [])
    """
    plain, family_files = _files(name_or_dir)
    families = [load_family(p) for p in family_files]
    suite = Suite(families=families)
    for p in plain:
        suite.entries.append(SuiteEntry(load(p), p.read_bytes(), str(p)))
    for fam in families:
        exp: Expansion = expand(fam)
        for inst in exp.instances:
            suite.entries.append(SuiteEntry(inst.scenario, inst.text.encode("utf-8"),
                                            f"{fam.source}[seed {inst.seed}]", fam.name, inst.seed))
        suite.skipped.extend(exp.skipped)
    return suite


def load_suite(name_or_dir: str | os.PathLike) -> list[Scenario]:
    """Every scenario of a suite, families expanded (skipped seeds: :func:`expand_suite`).

    Examples
    --------
    >>> [s.robot.n_links for s in load_suite("smoke")]
    [4, 4, 1]
    """
    return [e.scenario for e in expand_suite(name_or_dir).entries]


__all__ = ["SUITES_DIR", "FAMILY_SUFFIX", "suite_names", "suite_dir", "suite_paths", "family_paths", "expand_suite",
           "load_suite", "Suite", "SuiteEntry"]
