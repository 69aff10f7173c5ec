"""One batch task, as a worker process runs it: key, skip or run, hash the outputs.

:func:`run_task` is what the local pool and Dask workers call. Its argument is a small dict of
paths and options (the input bytes are read by the worker from the shared filesystem, never
pickled through the pool); it returns a dict of the same kind. A task whose command refuses its
input (a :class:`bumpkit.BumpkitError`, or a non-zero exit status such as a failed
verification) returns ``status = "failed"`` with the command's message: running it again would
fail again. Anything else (a worker out of memory, a disk error, a bug) is raised, so the
executor's retries apply.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from .. import _native
from .manifest import file_record, outputs_intact, task_key
from .report import output_details
from .thumbnails import make_thumbnails

#: The variable bumpkit's C kernels read for their thread count (bumpkit/csrc/bk.h); scipy.fft
#: and Embree follow the same figure (``bumpkit._native.threads()``).
THREADS_VARIABLE = "BUMPKIT_THREADS"


def threads_per_worker(jobs: int) -> int:
    """Each of ``jobs`` workers' share of the threads this process may use: ``max(1, threads // jobs)``."""
    return max(1, _native.threads() // max(1, jobs))


def use_threads(threads: int) -> None:
    """Start-up of a worker process the batch owns: its kernels use ``threads`` threads."""
    os.environ[THREADS_VARIABLE] = str(int(threads))


def _native_threads() -> int:
    return _native.threads()


def _reset_peak_rss() -> bool:
    """Reset this process's peak RSS (Linux ``clear_refs`` 5) so it measures one task."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _peak_rss_mib() -> float | None:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def input_records(spec: dict, upstream: tuple = ()) -> dict[str, list]:
    """``{path: [size, mtime_ns, sha256]}`` of the task's inputs; known hashes reused."""
    known = dict(spec.get("known") or {})
    for result in upstream:
        known.update(result.get("outputs") or {})
    return {path: file_record(Path(path), known.get(path)) for path in spec["inputs"].values()}


def key_of(spec: dict, records: dict[str, list]) -> str:
    return task_key(spec["op"], spec["options"], [(role, records[path][2]) for role, path in spec["inputs"].items()])


def up_to_date(spec: dict, key: str) -> str | None:
    """None when the recorded run of this task is still good, else why it must run."""
    prev = spec.get("previous")
    if spec.get("force"):
        return "forced"
    if prev is None:
        return "new"
    if prev.get("key") is None:
        return "not finished last time"
    if prev.get("key") != key:
        return "inputs or options changed"
    if prev.get("status") != "done":
        return "failed last time"
    if not outputs_intact(prev, Path(spec["root"])):
        return "an output is missing or modified"
    return None


def _naming_a_file(warning: str, spec: dict) -> str:
    """``FILE: what``: a warning that names none of the task's files is about its source."""
    files = [*spec["inputs"].values(), *spec["outputs"]]
    return warning if any(warning.startswith(f) for f in files) else f"{spec['inputs']['source']}: {warning}"


def run_task(spec: dict, *upstream: dict) -> dict:
    """Run one task described by ``spec`` (built by :mod:`bumpkit.batch.execute`).

    ``upstream`` are the results of the tasks it depends on (Dask passes them in); a failed
    one makes this task fail without running.
    """
    start = time.perf_counter()
    result = {"id": spec["id"], "status": "failed", "outputs": {}, "inputs": {}, "wall_s": 0.0,
              "peak_rss_mib": None, "exit_status": None, "message": "", "warnings": [],
              "worker": f"{os.uname().nodename}:{os.getpid()}", "threads": _native_threads()}
    bad = [u["id"] for u in upstream if u.get("status") not in ("done", "skipped")]
    if bad:
        result["message"] = f"not run: {bad[0]} failed"
        return result
    records = input_records(spec, upstream)
    result["inputs"] = records
    key = key_of(spec, records)
    result["key"] = key
    reason = up_to_date(spec, key)
    if reason is None:
        result.update(status="skipped", outputs=dict(spec["previous"]["outputs_abs"]), message="up to date")
        result["wall_s"] = time.perf_counter() - start
        return result
    result["reason"] = reason
    outputs = [Path(p) for p in spec["outputs"]]
    for out in outputs:
        out.parent.mkdir(parents=True, exist_ok=True)
    # replace this recipe's own earlier outputs (the coordinator's claim found no file it did
    # not make); anything else only with batch --force
    replace = spec.get("force") or spec.get("replace")
    argv = list(spec["argv"]) + (["--force"] if replace else [])
    measured = _reset_peak_rss()
    t0 = time.perf_counter()
    status, message, warnings = spec["operations"].run(argv)
    result["wall_s"] = time.perf_counter() - t0
    result["peak_rss_mib"] = _peak_rss_mib() if measured else None
    result["exit_status"] = status
    result["message"] = message
    result["outputs"] = {str(o): file_record(o) for o in outputs if o.is_file()}
    if status == 0:
        missing = [str(o) for o in outputs if str(o) not in result["outputs"]]
        if missing:
            result["message"] = f"{message}\nbumpkit: error: the command did not write {missing[0]}".strip()
        else:
            result["status"] = "done"
    if spec.get("thumbnails"):  # a failed verification's contact sheet too: what a reviewer looks at
        make_thumbnails(outputs, spec["root"])
    result["details"] = output_details(outputs)
    warnings = [*warnings, *result["details"].pop("notices", ())]
    result["warnings"] = list(dict.fromkeys(_naming_a_file(w, spec) for w in warnings))
    return result
