"""Threads: every worker's kernels, scipy.fft and Embree share the CPUs among the --jobs workers.

``bumpkit._native.threads()`` is the figure the C kernels use (``BUMPKIT_THREADS``, else the
CPUs this process may run on); the FFT kernels pass it to scipy.fft, and a batch gives each of
its ``jobs`` workers ``max(1, threads // jobs)``, which the report records as each worker saw it.
"""

import json

import numpy as np
import pytest
from batch_helpers import make_library

from bumpkit import _native
from bumpkit.cli import main


@pytest.mark.parametrize("value", ["1", "3", "7"])
def test_the_kernels_thread_count_is_bumpkit_threads(value, monkeypatch):
    monkeypatch.setenv("BUMPKIT_THREADS", value)
    assert _native.threads() == int(value)


def test_scipy_fft_gets_the_kernels_thread_count(monkeypatch):
    from scipy import fft

    from bumpkit.maps.integrate import normal_to_height
    from bumpkit.maps.normalmap import height_to_normal

    seen = []
    for name in ("rfft2", "irfft2", "dctn", "idctn"):
        real = getattr(fft, name)
        monkeypatch.setattr(fft, name, lambda *a, _real=real, **k: seen.append(k.get("workers")) or _real(*a, **k))
    monkeypatch.setenv("BUMPKIT_THREADS", "3")
    y, x = np.mgrid[0:32, 0:32] / 32.0
    normals = height_to_normal(np.sin(2 * np.pi * x) * np.cos(2 * np.pi * y), kernel="spectral")
    normal_to_height(normals, method="fft")  # rfft2, irfft2
    normal_to_height(normals, method="lsq")  # its start: dctn, idctn
    assert len(seen) >= 3 + 2 + 2 and set(seen) == {3}


@pytest.mark.parametrize("jobs, threads, where", [("2", 2, []), ("1", 5, []), ("2", 2, ["--dask-local"])],
                         ids=["pool", "serial", "dask"])
def test_each_worker_gets_its_share_and_the_report_says_so(jobs, threads, where, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("BUMPKIT_THREADS", "5")  # this process may use 5: 2 workers get 2 each
    recipe = make_library(tmp_path / "lib", n=2)
    rep = tmp_path / "r.json"
    assert main(["batch", str(recipe), "-j", jobs, *where, "--report", str(rep)]) == 0
    err = capsys.readouterr().err
    data = json.loads(rep.read_text())
    assert data["summary"]["threads_per_worker"] == threads
    assert [t["threads"] for t in data["tasks"]] == [threads] * 6  # as each worker process saw it
    assert f"{threads} threads per worker)" in err
