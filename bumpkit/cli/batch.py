"""``bumpkit batch RECIPE.toml``: a recipe of commands over many files, incremental, local or on Dask.

Thin layer: load the recipe (:mod:`bumpkit.batch.recipe`), plan it with the commands' own parsers
(:class:`bumpkit.cli.batch_ops.CliOperations`), run it (:mod:`bumpkit.batch.execute`) under a
progress display, print the summary, write the JSON report.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from ..batch.execute import Interrupted, run_plan
from ..batch.graph import build_plan
from ..batch.recipe import load_recipe
from ..batch.report import (
    format_summary,
    format_warnings,
    report_data,
    task_record,
    validate_gltf,
    write_report,
)
from ..batch.review import fill_thumbnails, write_review
from ..progress import ProgressDisplay
from .argtypes import int_in
from .batch_ops import CliOperations


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "batch", formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        help="run a TOML recipe of commands over many files (incremental; local pool or Dask)",
        description="Run the steps of RECIPE (bumpkit operations over input globs, with the commands' own "
                    "option names) as one task per file. Only tasks whose input bytes, options or bumpkit "
                    "version changed, or whose outputs are missing or modified, run again; the manifest "
                    "beside the outputs records what was made. Tasks run on a local process pool, or on "
                    "Dask: --dask-local starts a LocalCluster, --scheduler joins a running one (outputs "
                    "must then be on a path every worker sees).")
    p.add_argument("recipe", metavar="RECIPE", type=Path, help="recipe (.toml)")
    p.add_argument("-j", "--jobs", type=int_in(1, 1024), default=None, metavar="N",
                   help="worker processes (default: the number of CPUs; 1 runs the tasks in this process)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--dask-local", action="store_true", help="run on a Dask LocalCluster of --jobs workers")
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="run on the Dask scheduler at ADDRESS (e.g. tcp://host:8786)")
    p.add_argument("-n", "--dry-run", action="store_true", help="print what would run and why; run nothing")
    p.add_argument("-f", "--force", action="store_true",
                   help="run every task and overwrite existing outputs, also ones the recipe did not make")
    p.add_argument("--output-root", metavar="DIR", type=Path, default=None,
                   help="write the outputs (and the manifest) under DIR instead of the recipe's output_root")
    p.add_argument("--allow-external-inputs", action="store_true",
                   help="read inputs that a symbolic link places outside the folder their glob names")
    p.add_argument("--report", metavar="REPORT.json", type=Path, default=None,
                   help="write the per-task JSON report (replaced each run)")
    p.add_argument("--review", metavar="REVIEW.html", type=Path, default=None,
                   help="write the review page of the results (bumpkit review), with image previews made by "
                        "the workers in OUTPUT_ROOT/.bumpkit-thumbnails (replaced each run)")
    p.add_argument("--validate", action="store_true",
                   help="run the Khronos glTF-Validator on every glTF/GLB written and put its verdict in the report")
    p.add_argument("--retries", type=int_in(0, 20), default=2, metavar="N",
                   help="tries again for a task whose worker died or failed unexpectedly")
    p.set_defaults(func=run_batch)


def run_batch(args) -> int:
    start = time.perf_counter()
    recipe = load_recipe(args.recipe, output_root=args.output_root)
    operations = CliOperations()
    plan = build_plan(recipe, operations, allow_external_inputs=args.allow_external_inputs)
    jobs = args.jobs or os.cpu_count() or 1
    executor = "dask" if (args.dask_local or args.scheduler) else "local"
    if args.dry_run:
        result = run_plan(plan, operations, jobs=jobs, executor=executor, force=args.force, dry_run=True)
        runs = 0
        for task_id, r in result.results.items():
            task = plan.tasks[task_id]
            verb = "run " if r["status"] == "would run" else "skip"
            runs += verb == "run "
            why = r.get("reason") or r.get("message", "")
            print(f"{verb} {task.step.name}: {task.source.name} -> {task_id} ({why})")
        print(f"bumpkit batch {recipe.path} (dry run): {runs} of {len(plan.tasks)} tasks would run")
        return 0
    status = 0
    with ProgressDisplay(f"batch {recipe.path.name}", total=len(plan.tasks)) as progress:
        try:
            result = run_plan(plan, operations, jobs=jobs, executor=executor, scheduler=args.scheduler,
                              force=args.force, retries=args.retries, progress=progress,
                              thumbnails=args.review is not None)
        except Interrupted as exc:
            result, status = exc.result, 130
    records = [task_record(plan.tasks[i], result.results[i]) for i in plan.tasks if i in result.results]
    if args.validate:
        gltf = [Path(p) for r in records if r["status"] == "done" for p in r["outputs"]
                if p.lower().endswith((".glb", ".gltf"))]
        verdicts = validate_gltf(gltf)
        for r in records:
            found = {p: verdicts[p] for p in r["outputs"] if p in verdicts}
            if found:
                r["validator"] = found
    summary = {"recipe": str(recipe.path), "tasks": len(plan.tasks), "counts": result.counts,
               "executor": result.executor, "threads_per_worker": result.threads_per_worker,
               "wall_s": time.perf_counter() - start,
               "interrupted": result.interrupted, "manifest": str(recipe.manifest)}
    for line in format_warnings(records):
        print(line, file=sys.stderr)
    print(format_summary(summary, records), file=sys.stderr)
    if args.report is not None:
        write_report(args.report, summary, records)
    if args.review is not None:
        report = report_data(summary, records)
        fill_thumbnails(report)
        size = write_review(report, args.review, force=True)
        print(f"wrote {args.review} ({size / 1e6:.2f} MB)", file=sys.stderr)
    if status:
        print(f"bumpkit: interrupted; {result.counts.get('done', 0)} tasks finished and are recorded, "
              "the next run resumes from there", file=sys.stderr)
        return status
    return 1 if result.failed else 0
