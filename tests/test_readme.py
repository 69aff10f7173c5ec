"""The README's promises: its two commands, its library example, and `bumpkit demo`."""

import json
import re
import shutil
import subprocess
import sys

import pytest

from bumpkit.cli.demo_steps import OUTPUTS
from conftest import FIXTURES, ROOT

README = (ROOT / "README.md").read_text()


def _shell_blocks():
    return re.findall(r"```sh\n(.*?)\n```", README, flags=re.S)


def test_readme_starts_with_the_two_commands():
    head = README.split("\n## ")[0]
    blocks = _shell_blocks()[:2]
    assert blocks[0] in head and blocks[1] in head
    assert "bumpkit demo" in blocks[0]
    assert "pytest" in blocks[1]


def test_ci_runs_the_readme_test_command_verbatim():
    assert _shell_blocks()[1] in (ROOT / ".ci" / "run").read_text()


def test_library_example_runs_and_writes_a_valid_glb(tmp_path, monkeypatch):
    from gltf_validator import validate

    code = re.search(r"```python\n(import bumpkit\n.*?)```", README, flags=re.S).group(1)
    shutil.copy(FIXTURES / "textures/SheetMetal002/SheetMetal002_1K-PNG_Displacement.png",
                tmp_path / "height.png")
    shutil.copy(FIXTURES / "meshes/spot_triangulated.obj", tmp_path / "spot.obj")
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)
    assert scope["n"].shape == (1024, 1024, 3)
    assert scope["per_corner"].shape == (5856, 3, 4)
    report = validate(tmp_path / "spot.glb")
    assert (report["numErrors"], report["numWarnings"]) == (0, 0)


@pytest.mark.slow
def test_demo_writes_every_file_it_lists(tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "bumpkit", "demo", str(out)],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    listed = [line.strip() for line in proc.stdout.splitlines()[1:]]
    assert sorted(listed) == sorted(str(out / name) for name in OUTPUTS)
    for name in OUTPUTS:
        assert (out / name).stat().st_size > 0, name
    report = json.loads((out / "verify" / "report.json").read_text())
    assert report  # verify wrote its measurements
    stamps = {name: (out / name).stat().st_mtime_ns for name in OUTPUTS}
    # a second run refuses to overwrite without --force, and says so in one line
    again = subprocess.run([sys.executable, "-m", "bumpkit", "demo", str(out)],
                           capture_output=True, text=True, cwd=tmp_path)
    assert again.returncode != 0 and "Traceback" not in again.stderr
    assert again.stderr.count("\n") == 1 and "--force" in again.stderr
    # nothing was rewritten: a refused run leaves the earlier outputs as they were
    assert all((out / name).stat().st_mtime_ns == stamps[name] for name in OUTPUTS)
