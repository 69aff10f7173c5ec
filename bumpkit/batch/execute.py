"""Run a plan: skip what is up to date, run the rest on a local pool or a Dask cluster.

The coordinator (this module, in the ``bumpkit batch`` process) owns the manifest; workers only
read inputs and write outputs (:func:`bumpkit.batch.worker.run_task`). It first settles every
task whose inputs are all known -- sources, and outputs of tasks that are up to date -- by
comparing keys with the manifest, so a run with nothing to do starts no pool and no cluster.
The rest run on one of three executors:

``serial`` (``jobs=1``)
    In this process, one task after another: the reference a parallel run must equal.
``local`` (default)
    A :class:`concurrent.futures.ProcessPoolExecutor` of ``jobs`` processes (forkserver: the
    coordinator may hold a display thread, which ``fork`` would copy mid-state). A task is
    submitted once its dependencies are done; a worker that dies takes the pool with it, so the
    pool is rebuilt and the tasks in flight are submitted again (up to ``retries`` times).
``dask``
    ``distributed``: a :class:`~distributed.LocalCluster` (``dask_local``) or an existing
    scheduler (``scheduler="tcp://host:8786"``). The whole set of tasks is submitted at once as
    a Dask graph -- each future takes its upstream futures as arguments, so Dask orders them --
    with Dask's ``retries`` and, for tasks that render, ``resources={"GL": 1}``. A worker
    killed mid-task has its tasks rescheduled by the scheduler. Outputs must be on a path that
    every worker sees (a shared filesystem): workers read inputs and write outputs by path.

Threads: a worker process the batch starts (pool or LocalCluster) gets ``BUMPKIT_THREADS`` =
``max(1, threads // jobs)`` (:func:`~bumpkit.batch.worker.threads_per_worker`, from the figure
this process may use), so the C kernels, scipy.fft and Embree in ``jobs`` workers share the CPUs
instead of each starting a thread per CPU. The serial executor keeps this process's figure; the
workers of a running scheduler keep theirs (set ``BUMPKIT_THREADS`` where they start).

Results are merged into the manifest as they arrive (at most once a second), so an interrupted
batch (Ctrl-C, SIGTERM) keeps what finished and the next run resumes there; outputs are
published atomically by the commands, so no output file is ever partial.
"""

from __future__ import annotations

import os
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import BumpkitError
from .graph import Plan, Task
from .manifest import Manifest
from .worker import (
    THREADS_VARIABLE,
    input_records,
    key_of,
    run_task,
    threads_per_worker,
    up_to_date,
    use_threads,
)

FLUSH_INTERVAL_S = 1.0
DEFAULT_RETRIES = 2


class Interrupted(BumpkitError):
    """The batch was stopped (Ctrl-C or SIGTERM); what finished is in the manifest."""


@dataclass
class BatchResult:
    plan: Plan
    results: dict[str, dict]
    executor: str
    wall_s: float
    dry_run: bool = False
    interrupted: bool = False
    counts: dict = field(default_factory=dict)
    threads_per_worker: int | None = None  #: None: a running scheduler's workers choose

    @property
    def failed(self) -> list[str]:
        return [i for i, r in self.results.items() if r["status"] == "failed"]


def _spec(task: Task, manifest: Manifest, operations, *, force: bool, known: dict, thumbnails: bool) -> dict:
    prev = manifest.tasks.get(task.id)
    if prev is not None:
        prev = dict(prev, outputs_abs={str(manifest.root / rel): rec for rel, rec in prev.get("outputs", {}).items()})
    inputs = {role: str(p) for role, p in task.inputs.items()}
    return {
        "id": task.id, "op": task.step.op, "argv": task.argv, "options": task.options, "inputs": inputs,
        "outputs": [str(p) for p in task.outputs], "previous": prev, "root": str(manifest.root),
        "known": {p: known.get(p) or manifest.known(Path(p)) for p in inputs.values()},
        "force": force, "replace": False, "thumbnails": thumbnails,
        "operations": operations,
    }


def _manifest_entry(task: Task, result: dict, manifest: Manifest) -> dict:
    return {"key": result.get("key"), "status": result["status"], "step": task.step.name, "op": task.step.op,
            "outputs": {manifest.file_name(Path(p)): rec for p, rec in result.get("outputs", {}).items()},
            "time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}


class _Coordinator:
    def __init__(self, plan: Plan, operations, *, force: bool, progress, thumbnails: bool = False):
        self.plan = plan
        self.thumbnails = thumbnails
        self.operations = operations
        self.force = force
        self.progress = progress
        self.manifest = Manifest(plan.recipe.manifest).load()
        self.results: dict[str, dict] = {}
        self.known: dict[str, list] = {}       # output path -> record, of tasks settled in this run
        self.pending_tasks: dict[str, dict] = {}
        self.pending_files: dict[str, list] = {}
        self.last_flush = time.monotonic()
        self.running = 0

    # -- bookkeeping -----------------------------------------------------------------------
    def counts(self) -> dict:
        c = {"done": 0, "skipped": 0, "failed": 0}
        for r in self.results.values():
            c[r["status"]] += 1
        return c

    def tick(self) -> None:
        if self.progress is not None:
            c = self.counts()
            self.progress(sum(c.values()), len(self.plan.tasks), skipped=c["skipped"], failed=c["failed"],
                          running=self.running)

    def record(self, task: Task, result: dict) -> None:
        self.results[task.id] = result
        self.known.update(result.get("outputs") or {})
        for path, rec in (result.get("inputs") or {}).items():
            name = self.manifest.file_name(Path(path))
            if self.manifest.files.get(name) != list(rec):  # a no-change run writes nothing
                self.pending_files[name] = rec
        if result["status"] in ("done", "failed") and result.get("key"):
            self.pending_tasks[task.id] = _manifest_entry(task, result, self.manifest)
        if result["status"] == "failed":
            for down in self.plan.downstream(task.id):
                if down not in self.results:
                    self.results[down] = {"id": down, "status": "failed", "outputs": {}, "wall_s": 0.0,
                                          "message": f"not run: {task.id} failed"}
        if time.monotonic() - self.last_flush >= FLUSH_INTERVAL_S:
            self.flush()
        self.tick()

    def flush(self) -> None:
        self.manifest.update(self.pending_tasks, self.pending_files)
        self.pending_tasks, self.pending_files = {}, {}
        self.last_flush = time.monotonic()

    def claim(self, tasks: list[Task], specs: list[dict]) -> None:
        """Claim the tasks' outputs in the manifest before they run (:meth:`Manifest.claim`): a run
        killed before it could record them leaves outputs the next run rebuilds, not foreign
        files it must refuse to replace."""
        refused = self.manifest.claim({t.id: t.outputs for t in tasks}, force=self.force,
                                      describe={t.id: {"step": t.step.name, "op": t.step.op} for t in tasks})
        for task, spec in zip(tasks, specs):
            spec["replace"] = task.id not in refused

    def spec(self, task: Task) -> dict:
        return _spec(task, self.manifest, self.operations, force=self.force, known=self.known,
                     thumbnails=self.thumbnails)

    # -- the settle pass -------------------------------------------------------------------
    def settle(self, *, dry_run: bool) -> list[Task]:
        """Skip every task that is up to date and whose inputs are known; return the rest."""
        to_run = []
        for task in self.plan.tasks.values():
            if task.id in self.results:
                continue
            if any(d not in self.results or self.results[d]["status"] != "skipped" for d in task.deps):
                reason = "after " + next(d for d in task.deps if self.results.get(d, {}).get("status") != "skipped")
                if dry_run:
                    self.results[task.id] = {"id": task.id, "status": "would run", "reason": reason, "outputs": {}}
                to_run.append(task)
                continue
            spec = self.spec(task)
            try:
                records = input_records(spec)
            except OSError as exc:
                self.record(task, {"id": task.id, "status": "failed", "outputs": {}, "wall_s": 0.0,
                                   "message": f"bumpkit: error: cannot read an input: {exc}"})
                continue
            key = key_of(spec, records)
            reason = up_to_date(spec, key)
            if reason is None:
                self.record(task, {"id": task.id, "status": "skipped", "key": key, "inputs": records,
                                   "outputs": spec["previous"]["outputs_abs"], "message": "up to date",
                                   "wall_s": 0.0})
            else:
                if dry_run:
                    self.results[task.id] = {"id": task.id, "status": "would run", "reason": reason, "outputs": {}}
                for path, rec in records.items():
                    self.known[path] = rec
                to_run.append(task)
        return to_run


def _sigterm_as_interrupt():
    def handler(signum, frame):
        raise KeyboardInterrupt
    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread
        return None


def run_plan(plan: Plan, operations, *, jobs: int | None = None, executor: str = "local",
             scheduler: str | None = None, force: bool = False, dry_run: bool = False,
             retries: int = DEFAULT_RETRIES, progress=None, thumbnails: bool = False) -> BatchResult:
    """Run (or, with ``dry_run``, only settle) every task of ``plan``.

    Parameters
    ----------
    plan : from :func:`bumpkit.batch.graph.build_plan`
    operations : the :class:`~bumpkit.batch.graph.Operations` the plan was built with
    jobs : worker processes (default: the CPU count); 1 runs the tasks in this process
    executor : {"local", "dask"}
        ``"dask"`` with ``scheduler=None`` starts a LocalCluster of ``jobs`` workers.
    force : run every task, replacing existing outputs
    retries : times a task whose worker died or raised unexpectedly is tried again
    progress : callable ``progress(done, total, skipped=, failed=, running=)`` (:mod:`bumpkit.progress`)
    thumbnails : the workers also write a small preview of each image they make
        (:mod:`bumpkit.batch.thumbnails`), for the review page

    Raises
    ------
    Interrupted
        On Ctrl-C / SIGTERM, after recording what finished.
    """
    jobs = jobs or os.cpu_count() or 1
    if executor not in ("local", "dask"):
        raise BumpkitError(f"executor {executor!r}: expected 'local' or 'dask'")
    name = "serial" if executor == "local" and jobs == 1 else executor
    if name == "dask":
        name = f"dask {scheduler}" if scheduler else f"dask LocalCluster x{jobs}"
    elif name == "local":
        name = f"local pool x{jobs}"
    threads = None if executor == "dask" and scheduler else threads_per_worker(jobs)
    start = time.perf_counter()
    coord = _Coordinator(plan, operations, force=force, progress=progress, thumbnails=thumbnails)
    previous_handler = _sigterm_as_interrupt()
    interrupted = False
    try:
        to_run = coord.settle(dry_run=dry_run)
        coord.tick()
        if to_run and not dry_run:
            if executor == "dask":
                _run_dask(coord, to_run, jobs=jobs, scheduler=scheduler, retries=retries, threads=threads)
            elif jobs == 1:
                _run_serial(coord, to_run)
            else:
                _run_local(coord, to_run, jobs=jobs, retries=retries, threads=threads)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if previous_handler is not None:
            signal.signal(signal.SIGTERM, previous_handler)
        if not dry_run:
            coord.flush()
    coord.running = 0
    coord.tick()
    result = BatchResult(plan, coord.results, name, time.perf_counter() - start, dry_run=dry_run,
                         interrupted=interrupted, counts=coord.counts() if not dry_run else {},
                         threads_per_worker=threads)
    if interrupted:
        exc = Interrupted(f"{plan.recipe.path}: interrupted; {result.counts.get('done', 0)} tasks done and "
                          "recorded, the next run resumes from there")
        exc.result = result
        raise exc
    return result


def _ready(coord: _Coordinator, waiting: list[Task]) -> list[Task]:
    ready = [t for t in waiting if all(d in coord.results and coord.results[d]["status"] != "failed"
                                       for d in t.deps) and t.id not in coord.results]
    return ready


def _run_serial(coord: _Coordinator, to_run: list[Task]) -> None:
    for task in to_run:
        if task.id in coord.results:  # failed upstream
            continue
        coord.running = 1
        spec = coord.spec(task)
        coord.claim([task], [spec])
        coord.record(task, run_task(spec))
    coord.running = 0


def _run_local(coord: _Coordinator, to_run: list[Task], *, jobs: int, retries: int, threads: int) -> None:
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    context = multiprocessing.get_context("forkserver")
    modules = sorted({f"bumpkit.cli.{t.step.op}" for t in to_run})
    context.set_forkserver_preload(["bumpkit.batch.worker", "bumpkit.cli.batch_ops", "numpy", *modules])
    pool = ProcessPoolExecutor(max_workers=min(jobs, len(to_run)), mp_context=context,
                               initializer=use_threads, initargs=(threads,))
    waiting = list(to_run)
    by_future, attempts = {}, {}
    try:
        while waiting or by_future:
            ready = _ready(coord, waiting)
            specs = [coord.spec(task) for task in ready]
            if ready:
                coord.claim(ready, specs)
            for task, spec in zip(ready, specs):
                waiting.remove(task)
                by_future[pool.submit(run_task, spec)] = task
            waiting = [t for t in waiting if t.id not in coord.results]  # dropped: upstream failed
            if not by_future:
                break
            coord.running = min(len(by_future), jobs)
            coord.tick()
            finished, _ = wait(by_future, return_when=FIRST_COMPLETED)
            broken = False
            for future in finished:
                task = by_future.pop(future)
                try:
                    coord.record(task, future.result())
                    continue
                except BrokenProcessPool:
                    broken = True
                    error = "its worker process died"
                except Exception as exc:  # noqa: BLE001 - a task's unexpected failure is reported, not fatal
                    error = f"{type(exc).__name__}: {exc}"
                attempts[task.id] = attempts.get(task.id, 0) + 1
                if attempts[task.id] <= retries:
                    waiting.insert(0, task)
                else:
                    coord.record(task, {"id": task.id, "status": "failed", "outputs": {}, "wall_s": 0.0,
                                        "message": f"bumpkit: error: {error} (tried {attempts[task.id]} times)"})
            if broken:
                # every future of a broken pool fails: submit those still in flight again
                for future, task in list(by_future.items()):
                    waiting.insert(0, task)
                by_future.clear()
                pool.shutdown(wait=False, cancel_futures=True)
                pool = ProcessPoolExecutor(max_workers=jobs, mp_context=context,
                                           initializer=use_threads, initargs=(threads,))
    except KeyboardInterrupt:
        # let the tasks under way finish (their outputs are published whole) and record them
        pool.shutdown(wait=True, cancel_futures=True)
        for future, task in by_future.items():
            if future.done() and not future.cancelled() and future.exception() is None:
                coord.record(task, future.result())
        raise
    finally:
        coord.running = 0
        pool.shutdown(wait=True, cancel_futures=True)


def _run_dask(coord: _Coordinator, to_run: list[Task], *, jobs: int, scheduler: str | None,
              retries: int, threads: int | None) -> None:
    import logging

    # the scheduler's and workers' INFO lines would bury the progress display; a farm's own
    # logging config (DASK_LOGGING__DISTRIBUTED) still wins
    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "warning")
    from distributed import Client, LocalCluster, as_completed

    logging.getLogger("distributed").setLevel(os.environ["DASK_LOGGING__DISTRIBUTED"].upper())

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                               resources={"GL": 1}, dashboard_address=None,
                               env={THREADS_VARIABLE: str(threads)})
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        if any(t.gl for t in to_run):
            workers = client.scheduler_info()["workers"].values()
            if not any(w.get("resources", {}).get("GL") for w in workers):
                raise BumpkitError(f"{scheduler}: no worker offers the GL resource that rendering tasks need; "
                                   "start the workers with `--resources GL=1` where they have an OpenGL context")
        futures, tasks = {}, {}
        specs = [coord.spec(task) for task in to_run]
        coord.claim(to_run, specs)
        for task, spec in zip(to_run, specs):  # in dependency order
            upstream = [futures[d] for d in sorted(task.deps) if d in futures]
            future = client.submit(run_task, spec, *upstream, key=f"bumpkit-{task.id}-{os.urandom(4).hex()}",
                                   pure=False, retries=retries, resources={"GL": 1} if task.gl else None)
            futures[task.id] = future
            tasks[future.key] = task
        coord.running = min(len(futures), jobs)
        for future in as_completed(list(futures.values())):
            task = tasks[future.key]
            try:
                result = future.result()
            except Exception as exc:  # noqa: BLE001 - raised after Dask's retries, or its upstream did
                if task.id in coord.results:
                    continue
                result = {"id": task.id, "status": "failed", "outputs": {}, "wall_s": 0.0,
                          "message": f"bumpkit: error: {type(exc).__name__}: {exc}"}
            if task.id in coord.results:  # already marked failed through its upstream
                continue
            coord.record(task, result)
    except KeyboardInterrupt:
        client.cancel(list(futures.values()) if "futures" in locals() else [])
        raise
    finally:
        coord.running = 0
        client.close()
        if cluster is not None:
            cluster.close()

