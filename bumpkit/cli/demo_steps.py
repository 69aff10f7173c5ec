"""What ``bumpkit demo`` runs: the bundled recipe ``fixtures/recipes/demo.toml``, then the course sheet.

The recipe is an ordinary ``bumpkit batch`` recipe: each of its steps is a real bumpkit command
with the arguments a user would type, so the demo exercises exactly what the commands do, on the
batch runner users run their libraries with.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..batch.execute import run_plan
from ..batch.graph import build_plan
from ..batch.recipe import load_recipe
from ..batch.report import format_summary, format_warnings, task_record
from ..demo.course_sheet import write_course_sheet
from ..errors import BumpkitError
from ..progress import ProgressDisplay
from .batch_ops import CliOperations

RECIPE = "recipes/demo.toml"


def run_recipe(fx: Path, out: Path, force: bool) -> list[Path]:
    """Run the bundled recipe with its outputs in ``out``; its files, as the recipe names them."""
    recipe = load_recipe(fx / RECIPE, output_root=out)
    operations = CliOperations()
    plan = build_plan(recipe, operations)
    with ProgressDisplay(f"demo ({RECIPE})", total=len(plan.tasks)) as progress:
        result = run_plan(plan, operations, force=force, progress=progress)
    records = [task_record(plan.tasks[i], result.results[i]) for i in plan.tasks]
    summary = {"recipe": str(recipe.path), "tasks": len(plan.tasks), "counts": result.counts,
               "executor": result.executor, "wall_s": result.wall_s}
    for line in format_warnings(records):
        print(line, file=sys.stderr)
    print(format_summary(summary, records), file=sys.stderr)
    if result.failed:
        first = records[[r["task"] for r in records].index(result.failed[0])]
        raise BumpkitError(f"demo step {first['step']} failed: {first['message'].strip().splitlines()[-1]}")
    return [p for task in plan.tasks.values() for p in task.outputs]


def course_sheet(fx: Path, out: Path, force: bool) -> list[Path]:
    return [write_course_sheet(out / "course_sheet.png", force=force)]


#: Every file the demo writes, relative to OUT_DIR: checked before the first step runs,
#: so a second run without --force refuses at once instead of stopping half-way.
OUTPUTS = (
    "sheetmetal_normal_gl.png", "sheetmetal_normal_dx.png", "sheetmetal_height_from_normals.png",
    "spot.glb", "cow_unwrapped.glb", "spot_render.png", "verify/report.json",
    "verify/contact_sheet.png", "sheetmetal_sobel.png", "spot_star.png", "spot_bake/normal.png",
    "spot_bake/ao.png", "spot_bake/bake.json", "spot_baked.glb", "verify_bake/report.json",
    "verify_bake/contact_sheet.png",
    "course_sheet.png",
)

STEPS = (
    (f"the bundled batch recipe ({RECIPE}): normal maps, height, tangents, unwrap, render, verify, "
     "filters, a pattern bake, a high-poly bake and its check", run_recipe),
    ("course contact sheet", course_sheet),
)
