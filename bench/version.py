"""Which wsplan ran: the package version and, in a git checkout, the commit (``wsplan --version``).

The same string goes into a benchmark's ``environment.json`` so a result names its code.
"""

from __future__ import annotations

import re
import subprocess
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]  # the source tree (repository root) this package runs from


def git(*args: str) -> str | None:
    """``git -C ROOT ARGS`` stdout, stripped; None when git or the checkout is missing."""
    try:
        res = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return res.stdout.strip() if res.returncode == 0 else None


def package_version() -> str:
    """The version of the tree that runs: its pyproject.toml when run from source, else the installed metadata."""
    pyproject = ROOT / "pyproject.toml"
    if pyproject.is_file():
        match = re.search(r'(?m)^version\s*=\s*"([^"]+)"', pyproject.read_text(encoding="utf-8"))
        if match:
            return match.group(1)
    try:
        return metadata.version("wsplan")
    except metadata.PackageNotFoundError:
        return "unknown"


def version_string() -> str:
    """``0.1.0``, or ``0.1.0 (commit ebe587d)`` in a git checkout, ``ebe587d+dirty`` when tracked files changed."""
    version = package_version()
    if not (ROOT / ".git").exists():  # an installed package, or an unpacked source archive
        return version
    commit = git("rev-parse", "--short", "HEAD")
    if commit is None:
        return version
    dirty = git("status", "--porcelain", "--untracked-files=no")
    return f"{version} (commit {commit}{'+dirty' if dirty else ''})"
