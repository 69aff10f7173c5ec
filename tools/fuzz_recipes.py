"""Random fuzzer for batch recipes: random paths and placeholders into ``load_recipe`` and
``build_plan``; every recipe is refused at ``RECIPE:LINE`` or plans outputs inside the output root.

Each case writes a recipe over a small folder of inputs (height maps and meshes in
subfolders, a symbolic link loop, a link pointing out of the folder, names with spaces,
``$( )`` and braces) whose steps draw their operation, inputs (globs with ``**``, ``..``,
absolute paths, ``@STEP`` references), output templates (every placeholder, unknown ones,
format specs, conversions, unbalanced braces, ``..`` and absolute paths), options and top
keys (``output_root``, ``manifest``, unknown keys) at random. A case fails when planning
raises anything but one :class:`InputError` (a ``RecipeError`` names the recipe), takes
more than ``--case-seconds``, or plans a task whose output, once links are resolved, lies
outside the output root. Nothing is executed.

    python tools/fuzz_recipes.py [--seed 0] [--iterations 300] [--seconds S]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import traceback
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from fuzzlib import add_budget_arguments, run_cases  # noqa: E402  (tools/, the script's folder)

OPS = ["normals", "height", "tangents", "filter", "maps", "bake", "render", "verify", "unwrap", "nosuchop"]
INPUTS = ["src/*.png", "src/**/*.png", "**/*.obj", "src/a0.png", "../outside/*.png", "/etc/*.conf", "loop/**/*.png",
          "out_link/*.png", "src/*", "src/[a-z]*.png", "src/{stem}.png", "*.nothing", "src/weird*"]
PIECES = ["{stem}", "{name}", "{ext}", "{relpath}", "{reldir}", "{relstem}", "{foo}", "{stem:>9}", "{stem!r}",
          "{stem:{foo}}", "{{", "}}", "{", "}", "{0}", "{}", "../", "/tmp/", "sub/", "_", ".png", ".glb", ".obj",
          "$(touch PWNED)", " ", "..", "\\", "é", "x" * 300]
#: steps that plan as they are: (op, input pattern, output template)
SANE = [("normals", "src/*.png", "{stem}_n.png"), ("normals", "src/**/*.png", "{reldir}/{stem}.png"),
        ("height", "src/*.png", "h/{stem}.png"), ("tangents", "**/*.obj", "{stem}.glb"),
        ("normals", "src/weird*", "{name}"), ("unwrap", "src/*.obj", "u/{relstem}.obj")]
OPTIONS = {"blur": [0.5, -1, "x", 1e300], "op": ["blur", "nosuch"], "normal-map": ["@a", "src/a0.png", "../x.png"],
           "height-range": [1.0, 0, "nan"], "size": [8, 0, 99999999], "convention": ["opengl", "sideways"],
           "high": ["src/a0.obj", "@a", "/dev/zero"], "make": ["curvature", "nope"]}


def make_folder(folder: Path) -> None:
    """Inputs, links and awkward names under ``folder`` (the recipe's), an outside folder beside it."""
    from PIL import Image

    src = folder / "src"
    (src / "deep" / "er").mkdir(parents=True)
    rng = np.random.default_rng(0)
    for path in [src / "a0.png", src / "a1.png", src / "deep" / "er" / "b.png", src / "weird {x} $(y).png"]:
        Image.fromarray(rng.integers(0, 255, (8, 8), dtype=np.uint8)).save(path)
    (src / "a0.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")
    outside = folder.parent / "outside"
    outside.mkdir(exist_ok=True)
    Image.fromarray(np.zeros((4, 4), np.uint8)).save(outside / "o.png")
    (folder / "loop").mkdir()
    os.symlink("..", folder / "loop" / "up")
    os.symlink("../loop", folder / "loop" / "again")
    os.symlink(str(outside), folder / "out_link")


def _toml(value) -> str:
    return json.dumps(value) if not isinstance(value, float) or np.isfinite(value) else "nan"


def random_recipe(rng) -> str:
    lines = []
    if rng.random() < 0.7:
        lines.append(f"output_root = {_toml(str(rng.choice(['out', 'out/deeper', '../escape', '/tmp', '', '.'])))}")
    if rng.random() < 0.03:
        lines.append(f"manifest = {_toml(str(rng.choice(['../../victim.txt', 'm.json'])))}")
    names = ["a", "b", "c"]
    for k in range(int(rng.integers(1, 4))):
        lines.append("[[step]]")
        if rng.random() < 0.95:
            lines.append(f"name = {_toml(names[k] if rng.random() < 0.97 else 'a')}")
        op, inputs, output = SANE[int(rng.integers(len(SANE)))]
        inputs = [inputs]
        if rng.random() < 0.3:
            op = str(rng.choice(OPS))
        if rng.random() < 0.4:
            inputs = [str(rng.choice(INPUTS)) for _ in range(int(rng.integers(1, 3)))]
        if k and rng.random() < 0.3:
            inputs = [f"@{names[int(rng.integers(k))]}"]
        lines.append(f"op = {_toml(op)}")
        lines.append(f"inputs = {_toml(inputs)}")
        if rng.random() < 0.6:
            pieces = [str(rng.choice(PIECES)) for _ in range(int(rng.integers(1, 4)))]
            output = "".join(pieces) + output if rng.random() < 0.5 else output.replace("{stem}", "".join(pieces))
        lines.append(f"output = {_toml(output)}")
        if rng.random() < 0.02:
            lines.append("unknown_key = 1")
        if rng.random() < 0.3:
            lines.append("[step.options]")
            for key in rng.choice(list(OPTIONS), size=int(rng.integers(1, 3)), replace=False):
                values = OPTIONS[str(key)]
                lines.append(f"{key} = {_toml(values[int(rng.integers(len(values)))])}")
    return "\n".join(lines) + "\n"


def check(rng, folder: Path, refused: list, limit: float) -> str | None:
    from bumpkit.batch.graph import build_plan
    from bumpkit.batch.recipe import load_recipe
    from bumpkit.cli.batch_ops import CliOperations
    from bumpkit.errors import InputError

    text = random_recipe(rng)
    recipe_path = folder / "recipe.toml"
    recipe_path.write_text(text, encoding="utf-8")
    t0 = time.perf_counter()
    try:
        recipe = load_recipe(recipe_path)
        plan = build_plan(recipe, CliOperations(), allow_external_inputs=bool(rng.random() < 0.2))
    except InputError as exc:
        refused.append(str(exc))
        if "\n" in str(exc) or len(str(exc)) > 2000:
            return f"a refusal of {len(str(exc))} characters or several lines:\n{text}\n{str(exc)[:500]}"
        return None
    except Exception:  # noqa: BLE001 - the fuzzer reports any other exception
        return f"{text}\n{traceback.format_exc()}"
    finally:
        if time.perf_counter() - t0 > limit:
            return f"planning took {time.perf_counter() - t0:.1f} s:\n{text}"  # noqa: B012
    root = Path(os.path.realpath(plan.recipe.output_root))
    for task in plan.tasks.values():
        for out in task.outputs:
            if not Path(os.path.realpath(out)).is_relative_to(root):
                return f"task {task.id} writes {out}, outside the output root {root}:\n{text}"
    for path in (plan.recipe.manifest,):
        if not Path(os.path.realpath(path)).is_relative_to(root):
            return f"the manifest {path} lies outside the output root {root}:\n{text}"
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_budget_arguments(ap, iterations=300)
    ap.add_argument("--case-seconds", type=float, default=5.0, help="the longest one plan may take")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    refused = []
    with tempfile.TemporaryDirectory(prefix="fuzz_recipes_") as tmp:
        folder = Path(tmp) / "recipes"
        folder.mkdir()
        make_folder(folder)
        i, failures, seconds = run_cases(args, lambda _: check(rng, folder, refused, args.case_seconds))
    print(f"{i} recipes ({i - len(refused)} planned, {len(refused)} refused) in {seconds:.1f} s, "
          f"seed {args.seed}: {failures} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
