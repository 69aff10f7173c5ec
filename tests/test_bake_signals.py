"""A signal while a bake writes its outputs (maps, a .gltf with its .bin and image, bake.json)
publishes none of them, and removes the output folder the bake made: the result is all or
nothing (``bumpkit.io.outputs.OutputSet``)."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MESHES = ROOT / "fixtures" / "meshes"


@pytest.mark.parametrize("signum, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_while_the_bake_writes_publishes_nothing(tmp_path, signum, status):
    cmd = [sys.executable, "-m", "bumpkit", "bake", str(MESHES / "spot_triangulated.obj"),
           "--high", str(MESHES / "spot_high.obj"), "-o", str(tmp_path / "maps"), "--glb", str(tmp_path / "spot.gltf"),
           "--size", "2048", "--samples", "1", "--maps", "normal,height,object-normal", "--bits", "16"]
    # SIGINT as a terminal's Ctrl-C delivers it: a child of a background job (CI started with `&` or
    # nohup) starts with it ignored, and Python then leaves it ignored
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path,
                            env={**os.environ, "BUMPKIT_THREADS": "2"},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # noqa: PLW1509
    deadline = time.monotonic() + 120
    while not os.listdir(tmp_path) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.001)  # the first output (or the folder for them) appears: writing has begun
    seen = os.listdir(tmp_path)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert seen, "the bake ended before writing anything"
    assert proc.returncode == status, err.decode()
    assert os.listdir(tmp_path) == [], (seen, os.listdir(tmp_path))
