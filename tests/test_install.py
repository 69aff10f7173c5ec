"""Installation: the sdist carries every source, its wheel runs without a compiler, and a
source build without a compiler stops with one sentence.

One sdist is made and one wheel is built from it (the only compile here, about 20 s);
the wheel is installed with ``--no-deps`` into a target folder that runs with this
environment's numpy. Every child runs with ``CC=/nonexistent`` and outside the
repository, so nothing can be compiled or imported from the source tree.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tarfile
import textwrap
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # builds/installs or starts a cluster: `pytest -m "not slow"` skips it

ROOT = Path(__file__).resolve().parent.parent
CSRC = ROOT / "bumpkit" / "csrc"
NO_COMPILER = "needs a C compiler (gcc or clang)"


def _run(argv, cwd, compiler=False, **env):
    """Run a child; without ``compiler`` its CC points nowhere."""
    env = {**os.environ, "CC": "/nonexistent", **env}
    if compiler:
        env.pop("CC")
    return subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=300, env=env)


@pytest.fixture(scope="module")
def sdist(tmp_path_factory):
    """The sdist, unpacked: (its folder, the member names)."""
    tmp = tmp_path_factory.mktemp("sdist")
    # setup.py sdist writes only the archive and the egg-info the editable install
    # already keeps in the tree
    proc = subprocess.run([sys.executable, "setup.py", "-q", "sdist", "-d", str(tmp)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (archive,) = tmp.glob("bumpkit-*.tar.gz")
    with tarfile.open(archive) as tar:
        names = tar.getnames()
        tar.extractall(tmp, filter="data")
    (top,) = {n.split("/")[0] for n in names}
    return tmp / top, names


def test_the_sdist_carries_every_c_source(sdist):
    _, names = sdist
    carried = {n.split("/", 1)[1] for n in names if "/" in n}
    sources = {str(p.relative_to(ROOT)) for p in CSRC.rglob("*") if p.suffix in (".c", ".h")}
    assert sources and sources <= carried, sorted(sources - carried)


def test_the_wheel_installs_and_runs_without_a_compiler(sdist, tmp_path):
    src, _ = sdist
    wheels = tmp_path / "wheels"
    build = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                  "-q", str(src), "-w", str(wheels)], cwd=tmp_path, compiler=True)
    assert build.returncode == 0, build.stderr[-3000:]
    (wheel,) = wheels.glob("bumpkit-*.whl")
    site = tmp_path / "site"
    inst = _run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "-q",
                 "--target", str(site), str(wheel)], cwd=tmp_path)
    assert inst.returncode == 0, inst.stderr[-3000:]
    assert not list(site.rglob("*.c")), "the wheel carries C sources it does not need"

    # the installed kernels against the ones this suite runs: same bytes
    script = textwrap.dedent("""
        import hashlib, sys, numpy as np, bumpkit
        from bumpkit import _native
        from bumpkit.mesh import meshgen
        h = np.linspace(0, 1, 64 * 48, dtype=np.float32).reshape(48, 64) ** 2
        t = bumpkit.compute_tangents(*meshgen.uv_sphere(12, 24)).tangents
        print(bumpkit.__file__, _native.__file__, sep="\\n")
        print(hashlib.sha256(bumpkit.height_to_normal_map(h).tobytes() + t.tobytes()).hexdigest())
    """)
    here = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120)
    # -I: no PYTHONPATH, no user site, no current directory on sys.path
    there = _run([sys.executable, "-I", "-c", f"import sys; sys.path.insert(0, {str(site)!r}); "
                  f"exec({script!r})"], cwd=tmp_path)
    assert there.returncode == 0, there.stderr[-3000:]
    where = there.stdout.split("\n")
    assert where[0].startswith(str(site)) and where[1].startswith(str(site)), where
    assert here.returncode == 0, here.stderr[-3000:]
    assert there.stdout.split("\n")[2] == here.stdout.split("\n")[2]


def test_a_source_build_without_a_compiler_says_so_in_one_sentence(sdist, tmp_path):
    src, _ = sdist
    proc = _run([sys.executable, "setup.py", "-q", "build_ext", "--build-temp", str(tmp_path),
                 "--build-lib", str(tmp_path)], cwd=src)
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    last = proc.stderr.strip().split("\n")[-1]
    assert last.startswith("bumpkit: ") and NO_COMPILER in last, proc.stderr[-2000:]
