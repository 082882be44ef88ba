"""The import-linter contracts of pyproject.toml hold (the project's layers, wsplan's stages, the
paper's pipeline apart from the default one), and a broken contract is reported as broken."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


def _lint(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(LINT_IMPORTS), "--no-cache", *args], cwd=ROOT, capture_output=True, text=True)


def test_contracts_are_kept():
    res = _lint()
    assert res.returncode == 0, res.stdout + res.stderr
    assert "0 broken" in res.stdout


def test_a_layer_imported_from_below_is_reported(tmp_path):
    # wsplan.core.keypoints imports scenarios, so a contract that puts scenarios above wsplan breaks
    config = tmp_path / "contracts.toml"
    config.write_text('[tool.importlinter]\nroot_packages = ["scenarios", "wsplan"]\n\n'
                      '[[tool.importlinter.contracts]]\nname = "inverted"\ntype = "layers"\n'
                      'layers = ["scenarios", "wsplan"]\n')
    res = _lint("--config", str(config))
    assert res.returncode != 0
    assert "BROKEN" in res.stdout and "wsplan.core.keypoints -> scenarios" in res.stdout
