"""Ctrl-C and SIGTERM end an unwrap at once, though xatlas holds the GIL: it runs in a forked
child (``bumpkit.mesh.forked``) that the interrupted parent kills."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from bumpkit.mesh import forked
from bumpkit.mesh.meshgen import uv_sphere


def bumpy_sphere_obj(path, n=80):
    """A noisy UV sphere without UVs: one xatlas generate call takes tens of seconds."""
    pos, _, _, tri = uv_sphere(n, 2 * n)
    rng = np.random.default_rng(0)
    pos = pos * (1 + 0.05 * rng.standard_normal((len(pos), 1)))
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in pos] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in tri]
    path.write_text("\n".join(lines) + "\n")
    return path


def _children(pid):
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as fh:
            return fh.read().split()
    except OSError:
        return []


@pytest.mark.skipif(not os.path.exists("/proc/self/task"), reason="needs Linux's /proc")
@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_ends_a_long_unwrap_at_once(tmp_path, signum, status):
    mesh = bumpy_sphere_obj(tmp_path / "sphere.obj")
    # SIGINT as a terminal's Ctrl-C delivers it: a child of a background job (CI started with `&` or
    # nohup) starts with it ignored, and Python then leaves it ignored
    proc = subprocess.Popen([sys.executable, "-m", "bumpkit", "unwrap", str(mesh), "-o", str(tmp_path / "out.obj")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # noqa: PLW1509
    deadline = time.monotonic() + 4  # reading the mesh takes about 1 s
    while not _children(proc.pid) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)  # xatlas's child has started
    time.sleep(0.5)
    assert proc.poll() is None, "the unwrap ended before it could be interrupted"
    sent = time.monotonic()
    proc.send_signal(signum)
    try:
        _, err = proc.communicate(timeout=5)
    finally:
        proc.kill()
    assert time.monotonic() - sent < 5
    assert proc.returncode == status, err.decode()
    assert b"Traceback" not in err
    assert not (tmp_path / "out.obj").exists()


def _raises():
    raise ValueError("bad value")


def test_a_forked_call_answers_or_says_why_not():
    assert forked.run_forked(np.add, np.arange(3), 1).tolist() == [1, 2, 3]
    with pytest.raises(forked.ChildFailed, match="ValueError: bad value"):
        forked.run_forked(_raises)
    with pytest.raises(forked.ChildFailed, match="ended without an answer"):
        forked.run_forked(os._exit, 3)
