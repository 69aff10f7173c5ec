"""The batch report: one JSON record per task and a one-screen summary.

Each record holds the task's step and operation, inputs, outputs (with SHA-256), effective
options, status (done / skipped / failed), exit status and message, its warnings (one clean
line each, ``FILE: what``), wall time, the worker process's peak RSS during the task and the
threads its kernels used, and what the outputs say about themselves: a verification's verdict
and scores, and, when the Khronos glTF-Validator is run (``validate=True``), its counts for every
GLB/glTF the batch wrote. On the console each warning is one ``bumpkit: warning: FILE: what``
line, a task's warnings together (:func:`format_warnings`).
"""

from __future__ import annotations

from ..io.jsontext import json_bytes

import json
import shutil
import subprocess
from pathlib import Path

from ..io.outputs import write_bytes_atomic

SUMMARY_FAILURES = 12
#: the report's layout; 2 added each task's ``asset`` (the review page's cards). Readers take
#: older formats and refuse newer ones (:func:`bumpkit.batch.review.load_report`).
REPORT_FORMAT = 2
#: what the report keeps of each verified view (``failed``: why the view failed, or true; empty when it passed)
VIEW_FIELDS = ("view", "mean_deg", "p95_deg", "judged", "failed")


def output_details(outputs: list[Path]) -> dict:
    """What the outputs report about themselves: a verify report's verdict and scores, and its
    notices (a bounded relief, a convention mismatch) as ``notices``, which are the task's warnings."""
    details = {}
    for out in outputs:
        if out.name == "report.json" and out.is_file():
            try:
                report = json.loads(out.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            if isinstance(report, dict) and "passed" in report:
                details["verify"] = {"passed": report.get("passed"), "threshold_deg": report.get("threshold_deg"),
                                     "criterion": report.get("criterion"), "pooled": report.get("overall"),
                                     "views": [{k: v.get(k) for k in VIEW_FIELDS} for v in report.get("views", [])]}
                details["notices"] = [" ".join(str(n).split()) for n in report.get("notices") or ()]
    return details


def _validator_script() -> tuple[str, Path] | None:
    """node and the validate.mjs of a source checkout's tools/node, when both are there."""
    node = shutil.which("node")
    script = Path(__file__).resolve().parents[2] / "tools" / "node" / "validate.mjs"
    if node and script.is_file() and (script.parent / "node_modules" / "gltf-validator").is_dir():
        return node, script
    return None


def validate_gltf(paths: list[Path]) -> dict[str, dict]:
    """Khronos glTF-Validator counts per file: ``{path: {"errors", "warnings", "infos"}}``, or
    ``{path: {"not_run": why}}`` when the validator (node + gltf-validator) is not installed."""
    if not paths:
        return {}
    found = _validator_script()
    if found is None:
        return {str(p): {"not_run": "the Khronos glTF-Validator (node, tools/node) is not installed"}
                for p in paths}
    node, script = found
    proc = subprocess.run([node, str(script), *[str(Path(p).resolve()) for p in paths]],
                          capture_output=True, text=True, cwd=script.parent, timeout=600, check=False)
    if proc.returncode != 0:
        return {str(p): {"not_run": f"validator failed: {proc.stderr.strip()[:200]}"} for p in paths}
    verdicts = {}
    for path, report in zip(paths, json.loads(proc.stdout)):
        verdicts[str(path)] = {"errors": report.get("numErrors"), "warnings": report.get("numWarnings"),
                               "infos": report.get("numInfos")}
    return verdicts


def task_record(task, result: dict) -> dict:
    details = result.get("details")
    if details is None and result.get("status") == "skipped":  # up to date: what its outputs say still holds
        details = output_details([Path(p) for p in result.get("outputs") or ()])
        details.pop("notices", None)
    return {
        "task": task.id, "asset": task.origin or task.source.stem, "step": task.step.name, "op": task.step.op,
        "line": task.step.line,
        "status": result.get("status"), "reason": result.get("reason"),
        "inputs": {role: str(p) for role, p in task.inputs.items()},
        "outputs": {p: rec[2] for p, rec in (result.get("outputs") or {}).items()},
        "options": task.options,
        "wall_s": round(float(result.get("wall_s") or 0.0), 4),
        "peak_rss_mib": None if result.get("peak_rss_mib") is None else round(result["peak_rss_mib"], 1),
        "exit_status": result.get("exit_status"), "message": result.get("message", ""),
        "warnings": list(result.get("warnings") or []),
        "worker": result.get("worker"), "threads": result.get("threads"), **(details or {}),
    }


def report_data(summary: dict, records: list[dict]) -> dict:
    """The report as written: its format, the summary and the task records."""
    return {"format": REPORT_FORMAT, "summary": summary, "tasks": records}


def write_report(path: str | Path, summary: dict, records: list[dict], *, force: bool = True) -> None:
    data = report_data(summary, records)
    write_bytes_atomic(path, json_bytes(data, where=str(path), nulls=True), force=force)


def format_warnings(records: list[dict]) -> list[str]:
    """Every task's warnings as ``bumpkit: warning: FILE: what`` lines, a task's lines together."""
    return [f"bumpkit: warning: {w}" for r in records for w in r.get("warnings") or ()]


def format_summary(summary: dict, records: list[dict]) -> str:
    """A few lines: counts, wall time, and each failure with its message's last line."""
    c = summary["counts"]
    lines = [(f"bumpkit batch {summary['recipe']}: {c['done']} done, {c['skipped']} skipped (up to date), "
              f"{c['failed']} failed of {summary['tasks']} tasks in {summary['wall_s']:.2f} s "
              f"({summary['executor']}{_threads_text(summary.get('threads_per_worker'))})")]
    if c["done"] == 0 and c["failed"] == 0 and c["skipped"]:
        lines.append("  nothing to do: every output is up to date")
    slow = sorted((r for r in records if r["status"] == "done"), key=lambda r: -r["wall_s"])[:1]
    if slow:
        lines.append(f"  slowest: {slow[0]['task']} ({slow[0]['op']}, {slow[0]['wall_s']:.2f} s, "
                     f"peak {slow[0]['peak_rss_mib']} MiB)")
    failed = [r for r in records if r["status"] == "failed"]
    for r in failed[:SUMMARY_FAILURES]:
        message = (r["message"] or "failed").strip().splitlines()
        lines.append(f"  FAILED {r['task']} (step {r['step']}, line {r['line']}): {message[-1] if message else ''}")
    if len(failed) > SUMMARY_FAILURES:
        lines.append(f"  ... and {len(failed) - SUMMARY_FAILURES} more failures (see the JSON report)")
    verified = [r for r in records if "verify" in r]
    for r in verified[:SUMMARY_FAILURES]:
        v = r["verify"]
        pooled = v.get("pooled") or {}
        lines.append(f"  verify {r['task']}: {'pass' if v.get('passed') else 'FAIL'}"
                     + (f", mean {pooled.get('mean_deg'):.2f} deg, p95 {pooled.get('p95_deg'):.2f} deg"
                        if isinstance(pooled.get("mean_deg"), (int, float)) else ""))
    glbs = [(p, v) for r in records for p, v in (r.get("validator") or {}).items()]
    if glbs:
        bad = [p for p, v in glbs if v.get("errors")]
        unrun = [p for p, v in glbs if "not_run" in v]
        lines.append(f"  glTF-Validator: {len(glbs) - len(unrun)} checked, {len(bad)} with errors"
                     + (f", {len(unrun)} not run ({glbs[0][1].get('not_run')})" if unrun else ""))
    return "\n".join(lines)


def _threads_text(threads) -> str:
    if threads is None:
        return ""
    return f", {threads} thread{'s' if threads != 1 else ''} per worker"
