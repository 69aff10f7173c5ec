"""Run the Khronos glTF-Validator (npm ``gltf-validator``) on files the tests write.

``validate(path)`` returns the validator's report for one file; ``assert_valid``
fails a test unless the validator reports 0 errors and 0 warnings, quoting the
offending messages. Infos and hints (e.g. UNUSED_MESH_TANGENT, UNUSED_OBJECT) are
allowed and returned so a test can check them.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

NODE_TOOLS = Path(__file__).resolve().parent.parent / "tools" / "node"
SCRIPT = NODE_TOOLS / "validate.mjs"


def _node() -> str:
    node = shutil.which("node")
    if node is None or not (NODE_TOOLS / "node_modules" / "gltf-validator").is_dir():
        pytest.fail("the Khronos glTF-Validator is required: install node and run "
                    "`npm ci --prefix tools/node`")
    return node


def validate_many(paths) -> list[dict]:
    """Validator reports for several files in one node process (startup is ~0.3 s)."""
    paths = [str(Path(p).resolve()) for p in paths]
    proc = subprocess.run([_node(), str(SCRIPT), *paths], capture_output=True, text=True,
                          cwd=NODE_TOOLS, timeout=300)
    if proc.returncode != 0:
        raise RuntimeError(f"validate.mjs failed: {proc.stderr.strip()}")
    return json.loads(proc.stdout)


def validate(path) -> dict:
    return validate_many([path])[0]


def assert_valid(*paths) -> list[dict]:
    """Assert 0 errors and 0 warnings for every file; return the reports."""
    reports = validate_many(paths)
    for report in reports:
        bad = [m for m in report["messages"] if m["severity"] <= 1]
        assert report["numErrors"] == 0 and report["numWarnings"] == 0, (
            f"{report['path']}: {report['numErrors']} errors, {report['numWarnings']} warnings: "
            + "; ".join(f"{m['code']} at {m['pointer']}: {m['message']}" for m in bad[:10]))
    return reports


def codes(report: dict) -> set[str]:
    return {m["code"] for m in report["messages"]}
