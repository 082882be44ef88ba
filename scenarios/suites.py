"""Bundled scenario suites and scenario folders.

A suite is a folder of ``*.json`` scenario files.  The bundled ones live in
``scenarios/suites/<suite>/`` (package data; regenerate them with ``tools/make_suites.py``).
Everywhere a suite name is accepted, a folder path works too, so adding a scenario is dropping
a JSON file into a folder.
"""

from __future__ import annotations

import os
from pathlib import Path

from .model import Scenario, ScenarioError, load

SUITES_DIR = Path(__file__).resolve().parent / "suites"


def suite_names() -> list[str]:
    """Names of the bundled suites (folders of ``scenarios/suites`` holding scenario files)."""
    if not SUITES_DIR.is_dir():
        return []
    return sorted(p.name for p in SUITES_DIR.iterdir() if p.is_dir() and any(p.glob("*.json")))


def suite_dir(name_or_dir: str | os.PathLike) -> Path:
    """The folder of a bundled suite name, or ``name_or_dir`` itself when it is a folder."""
    text = str(name_or_dir)
    if (SUITES_DIR / text).is_dir() and os.sep not in text and "/" not in text:
        return SUITES_DIR / text
    path = Path(name_or_dir)
    if path.is_dir():
        return path
    known = ", ".join(suite_names()) or "none"
    raise ScenarioError(text, "", f"no such suite or folder (bundled suites: {known})")


def suite_paths(name_or_dir: str | os.PathLike) -> list[Path]:
    """The scenario files of a suite, sorted by file name."""
    folder = suite_dir(name_or_dir)
    paths = sorted(folder.glob("*.json"))
    if not paths:
        raise ScenarioError(str(name_or_dir), "", f"folder {folder} holds no *.json scenario files")
    return paths


def load_suite(name_or_dir: str | os.PathLike) -> list[Scenario]:
    """Load and validate every scenario of a suite (the first bad file raises ScenarioError)."""
    return [load(p) for p in suite_paths(name_or_dir)]


__all__ = ["SUITES_DIR", "suite_names", "suite_dir", "suite_paths", "load_suite"]
