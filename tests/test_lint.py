"""The code is lint-clean and has no dead code: ruff (pyflakes and pycodestyle errors, the
configuration in pyproject.toml) and vulture (unused code; what only the tests or users call
through the public API is named in tools/vulture_whitelist.py, each with why)."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

from conftest import ROOT

TREES = ["bumpkit", "tests", "tools"]


def _tool(name: str) -> list[str]:
    exe = shutil.which(name, path=str(ROOT / ".venv" / "bin")) or shutil.which(name)
    if exe is None:
        pytest.fail(f"{name} is required (it is in the test extra: pip install -e '.[test]')")
    return [exe]


def test_ruff_is_clean():
    proc = subprocess.run([*_tool("ruff"), "check", "--no-cache", *TREES], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_vulture_finds_no_dead_code():
    proc = subprocess.run([sys.executable, "-m", "vulture", *TREES, "tools/vulture_whitelist.py",
                           "--min-confidence", "60", "--exclude", "tools/node,tools/.bpyvenv"],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
