"""bumpkit batch on Dask: a real LocalCluster of worker processes; a worker killed mid-task."""

import os
import signal
import threading
import time

import pytest

from batch_helpers import RENDER_STEP, make_library, tree_bytes
from bumpkit.cli import main

pytestmark = pytest.mark.slow  # builds/installs or starts a cluster: `pytest -m "not slow"` skips it


def test_dask_local_cluster_writes_what_the_pool_and_the_commands_write(tmp_path, capsys):
    recipe = make_library(tmp_path / "lib", n=2, extra=RENDER_STEP)
    report = tmp_path / "r.json"
    assert main(["batch", str(recipe), "--dask-local", "-j", "2", "--output-root", str(tmp_path / "dask"),
                 "--report", str(report)]) == 0
    err = capsys.readouterr().err
    assert "8 done, 0 skipped (up to date), 0 failed of 8 tasks" in err and "dask LocalCluster x2" in err
    assert main(["batch", str(recipe), "-j", "2", "--output-root", str(tmp_path / "pool")]) == 0
    dask_files = tree_bytes(tmp_path / "dask")
    assert dask_files == tree_bytes(tmp_path / "pool") and len(dask_files) == 8
    # the GL step against the command typed by hand
    single = tmp_path / "single.png"
    assert main(["render", str(tmp_path / "dask" / "a1.glb"), "--size", "48", "--view", "front",
                 "--view=-120,15", "-o", str(single)]) == 0
    assert (tmp_path / "dask" / "a1_render.png").read_bytes() == single.read_bytes()
    # the tasks ran in the cluster's worker processes, not in this one
    import json

    workers = {t["worker"] for t in json.loads(report.read_text())["tasks"]}
    assert f"{os.uname().nodename}:{os.getpid()}" not in workers and len(workers) >= 1


def test_a_worker_killed_mid_task_has_its_task_retried_and_the_outputs_are_whole(tmp_path, capsys):
    from distributed import Client, LocalCluster

    from bumpkit.batch.execute import run_plan
    from bumpkit.batch.graph import build_plan
    from bumpkit.batch.recipe import load_recipe
    from bumpkit.cli.batch_ops import CliOperations

    recipe = make_library(tmp_path / "lib", n=6, size=512, blur=10.0)
    assert main(["batch", str(recipe), "-j", "1", "--output-root", str(tmp_path / "serial")]) == 0
    ops = CliOperations()
    plan = build_plan(load_recipe(recipe), ops)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      resources={"GL": 1}) as cluster, Client(cluster) as client:
        outcome = {}

        def run():
            try:
                outcome["result"] = run_plan(plan, ops, executor="dask", scheduler=cluster.scheduler_address,
                                             retries=1)
            except BaseException as exc:  # noqa: BLE001 - reported by the assertion below
                outcome["error"] = exc

        thread = threading.Thread(target=run)
        thread.start()
        killed = None
        deadline = time.monotonic() + 60
        while killed is None and time.monotonic() < deadline:
            busy = {w: keys for w, keys in client.processing().items() if keys}
            if busy:
                pids = client.run(os.getpid)
                worker = next(iter(busy))
                # let its task get under way, then kill the worker process outright
                time.sleep(0.2)
                if client.processing().get(worker):
                    killed = (worker, list(client.processing()[worker]))
                    os.kill(pids[worker], signal.SIGKILL)
            time.sleep(0.01)
        thread.join(timeout=240)
    assert killed is not None, "no worker was seen running a task"
    assert "error" not in outcome, outcome.get("error")
    result = outcome["result"]
    assert result.counts == {"done": 18, "skipped": 0, "failed": 0}, result.results
    out = recipe.parent / "out"
    assert tree_bytes(out) == tree_bytes(tmp_path / "serial")
    assert not [p for p in out.iterdir() if p.name.startswith(".a")]  # no temporaries left
