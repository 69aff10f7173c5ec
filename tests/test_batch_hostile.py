"""bumpkit batch on hostile recipes and planted files: every path a task writes stays in the
output root, the batch's own state (manifest, lock) is only ever a regular file of its own, globs
end on link loops, links out of an input folder are refused, placeholders are bare."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bumpkit.cli import main
from bumpkit.io.images import write_image

ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
MANIFEST = ".bumpkit-manifest.json"

RECIPE = """\
output_root = "out"
{top}
[[step]]
name = "normals"
op = "normals"
inputs = ["{inputs}"]
output = "{output}"
"""


def small_library(folder: Path, *, top: str = "", inputs: str = "src/*.png", output: str = "{stem}_normal.png",
                  names=("a", "b")) -> Path:
    """Two 16x16 height maps ``src/a.png``, ``src/b.png`` and a one-step normals recipe over them."""
    src = folder / "src"
    src.mkdir(parents=True, exist_ok=True)
    for k, name in enumerate(names):
        y, x = np.mgrid[0:16, 0:16]
        write_image(src / f"{name}.png", ((np.sin(x / (2 + k)) + 1) * 30000).astype(np.uint16), force=True)
    recipe = folder / "recipe.toml"
    recipe.write_text(RECIPE.format(top=top, inputs=inputs, output=output))
    return recipe


def batch(recipe, *extra, capsys):
    status = main(["batch", str(recipe), *extra])
    return status, capsys.readouterr()


def batch_process(recipe, *extra, timeout=60):
    """The batch in a child process, so a hang is a failed test and not a stuck run."""
    return subprocess.run([sys.executable, "-m", "bumpkit", "batch", str(recipe), *extra], capture_output=True,
                          text=True, env=ENV, timeout=timeout, check=False)


def assert_recipe_error(out, recipe, line, *words):
    assert out.err.startswith(f"bumpkit: error: {recipe}:{line}: "), out.err
    assert out.err.count("\n") == 1 and "Traceback" not in out.err
    for word in words:
        assert word in out.err, out.err


# -- outputs stay inside the output root ----------------------------------------------------------

def test_a_manifest_key_is_refused_and_the_file_it_names_untouched(tmp_path, capsys):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    recipe = small_library(tmp_path / "lib", top=f'manifest = "{victim}"\n')
    status, out = batch(recipe, capsys=capsys)
    assert status == 1
    assert_recipe_error(out, recipe, 2, "unknown recipe key 'manifest'")
    assert victim.read_text() == "precious\n" and not (tmp_path / "victim.txt.lock").exists()
    assert not (tmp_path / "lib" / "out").exists()


@pytest.mark.parametrize("output", ["../../escape_{stem}.png", "{reldir}/../../escape_{stem}.png",
                                    "ABSOLUTE/escape_{stem}.png"])
def test_an_output_pattern_that_leaves_the_root_is_refused(output, tmp_path, capsys):
    recipe = small_library(tmp_path / "lib", output=output.replace("ABSOLUTE", str(tmp_path)))
    status, out = batch(recipe, capsys=capsys)
    assert status == 1
    assert_recipe_error(out, recipe, 7, "outside the output root")
    assert not list(tmp_path.glob("escape_*"))


def test_an_output_through_a_link_out_of_the_root_is_refused(tmp_path, capsys):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    recipe = small_library(tmp_path / "lib", output="link/{stem}_normal.png")
    (tmp_path / "lib" / "out").mkdir()
    (tmp_path / "lib" / "out" / "link").symlink_to(elsewhere)
    status, out = batch(recipe, capsys=capsys)
    assert status == 1
    assert_recipe_error(out, recipe, 7, "outside the output root", "symbolic links")
    assert not list(elsewhere.iterdir())


def test_a_link_inside_the_root_is_an_ordinary_folder(tmp_path, capsys):
    recipe = small_library(tmp_path / "lib", output="link/{stem}_normal.png")
    (tmp_path / "lib" / "out" / "real").mkdir(parents=True)
    (tmp_path / "lib" / "out" / "link").symlink_to("real")
    status, out = batch(recipe, capsys=capsys)
    assert status == 0, out.err
    assert sorted(p.name for p in (tmp_path / "lib" / "out" / "real").iterdir()) == ["a_normal.png", "b_normal.png"]


# -- the manifest and its lock ---------------------------------------------------------------

def test_a_fifo_manifest_is_ignored_not_waited_on(tmp_path):
    recipe = small_library(tmp_path / "lib")
    (tmp_path / "lib" / "out").mkdir()
    os.mkfifo(tmp_path / "lib" / "out" / MANIFEST)
    for extra in (["--dry-run"], []):
        proc = batch_process(recipe, *extra)
        assert proc.returncode == 0, proc.stderr
    assert "not a regular file" in proc.stderr and "rebuilt" in proc.stderr
    manifest = tmp_path / "lib" / "out" / MANIFEST
    assert manifest.is_file() and set(json.loads(manifest.read_text())["tasks"]) == {"a_normal.png", "b_normal.png"}


def test_a_manifest_linked_to_dev_zero_is_not_read(tmp_path):
    recipe = small_library(tmp_path / "lib")
    (tmp_path / "lib" / "out").mkdir()
    (tmp_path / "lib" / "out" / MANIFEST).symlink_to("/dev/zero")
    proc = batch_process(recipe)
    assert proc.returncode == 0, proc.stderr
    assert "a symbolic link; ignored, the manifest is rebuilt" in proc.stderr
    assert not (tmp_path / "lib" / "out" / MANIFEST).is_symlink()


def test_a_manifest_linked_to_a_file_elsewhere_leaves_that_file_alone(tmp_path, capsys):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    recipe = small_library(tmp_path / "lib")
    (tmp_path / "lib" / "out").mkdir()
    (tmp_path / "lib" / "out" / MANIFEST).symlink_to(victim)
    status, out = batch(recipe, capsys=capsys)
    assert status == 0, out.err
    assert victim.read_text() == "precious\n"


@pytest.mark.parametrize("text", ['{"format": 1, "tasks": [], "files": {}}',
                                  '{"format": 1, "tasks": {"a_normal.png": {"outputs": [1, 2]}}, "files": {}}',
                                  '{"format": 1, "tasks": {"a_normal.png": {"key": 5}}, "files": {}}',
                                  '{"format": 1, "tasks": {}, "files": {"src/a.png": ["x", 0, 0]}}',
                                  '{"format": 1, "tasks": {}, "files": []}', '"manifest"'])
def test_a_wrong_typed_manifest_starts_afresh_with_a_warning(text, tmp_path, capsys):
    recipe = small_library(tmp_path / "lib")
    (tmp_path / "lib" / "out").mkdir()
    (tmp_path / "lib" / "out" / MANIFEST).write_text(text)
    status, out = batch(recipe, capsys=capsys)
    assert status == 0, out.err
    assert "not a bumpkit manifest; ignored, the manifest is rebuilt" in out.err
    assert status == 0 and (tmp_path / "lib" / "out" / "a_normal.png").is_file()


def test_a_dangling_lock_link_creates_nothing_outside(tmp_path, capsys):
    recipe = small_library(tmp_path / "lib")
    (tmp_path / "lib" / "out").mkdir()
    target = tmp_path / "outside.lock"
    (tmp_path / "lib" / "out" / (MANIFEST + ".lock")).symlink_to(target)
    status, out = batch(recipe, capsys=capsys)
    assert status == 0, out.err
    assert not target.exists() and "not a regular file; replaced by a new lock file" in out.err
    assert (tmp_path / "lib" / "out" / (MANIFEST + ".lock")).is_file()


def test_a_manifest_output_naming_a_device_or_a_path_outside_is_not_read(tmp_path):
    victim = tmp_path / "victim.bin"
    victim.write_bytes(b"x" * 10)
    recipe = small_library(tmp_path / "lib")
    assert batch_process(recipe).returncode == 0
    manifest = tmp_path / "lib" / "out" / MANIFEST
    data = json.loads(manifest.read_text())
    record = data["tasks"]["a_normal.png"]
    record["outputs"]["/dev/zero"] = [0, 0, "0" * 64]
    data["tasks"]["b_normal.png"]["outputs"]["../../victim.bin"] = [10, victim.stat().st_mtime_ns, "0" * 64]
    manifest.write_text(json.dumps(data))
    proc = batch_process(recipe, "--dry-run")
    assert proc.returncode == 0, proc.stderr
    assert "run  normals: a.png -> a_normal.png (an output is missing or modified)" in proc.stdout
    assert "run  normals: b.png -> b_normal.png (an output is missing or modified)" in proc.stdout
    assert batch_process(recipe).returncode == 0 and victim.read_bytes() == b"x" * 10


# -- globs and input links ---------------------------------------------------------------------

def test_a_recursive_glob_ends_on_link_loops_and_matches_each_file_once(tmp_path):
    recipe = small_library(tmp_path / "lib", inputs="src/**/*.png")
    deep = tmp_path / "lib" / "src" / "d"
    deep.mkdir()
    (deep / "loop1").symlink_to("..")
    (deep / "loop2").symlink_to("..")
    (deep / "loop3").symlink_to("../..")
    proc = batch_process(recipe, "--dry-run", timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count("run  normals:") == 2 and "2 of 2 tasks would run" in proc.stdout


def test_hidden_names_are_left_out_of_a_glob_as_before(tmp_path, capsys):
    recipe = small_library(tmp_path / "lib", inputs="src/**/*.png")
    hidden = tmp_path / "lib" / "src" / ".cache"
    hidden.mkdir()
    (hidden / "c.png").write_bytes((tmp_path / "lib" / "src" / "a.png").read_bytes())
    (tmp_path / "lib" / "src" / ".d.png").write_bytes((tmp_path / "lib" / "src" / "a.png").read_bytes())
    status, out = batch(recipe, "--dry-run", capsys=capsys)
    assert status == 0 and "2 of 2 tasks would run" in out.out


def test_an_input_linked_out_of_its_folder_needs_allow_external_inputs(tmp_path, capsys):
    secret = tmp_path / "secret"
    secret.mkdir()
    write_image(secret / "key.png", np.zeros((4, 4), np.uint8))
    recipe = small_library(tmp_path / "lib")
    (tmp_path / "lib" / "src" / "c.png").symlink_to(secret / "key.png")
    (tmp_path / "lib" / "src" / "d.png").symlink_to("a.png")  # a link inside the folder is fine
    status, out = batch(recipe, "--dry-run", capsys=capsys)
    assert status == 1
    assert_recipe_error(out, recipe, 6, "c.png is a symbolic link to", "use --allow-external-inputs to read it")
    status, out = batch(recipe, "--dry-run", "--allow-external-inputs", capsys=capsys)
    assert status == 0 and "4 of 4 tasks would run" in out.out


def test_an_option_file_linked_out_of_its_folder_needs_allow_external_inputs(tmp_path, capsys):
    secret = tmp_path / "secret"
    secret.mkdir()
    write_image(secret / "color.png", np.zeros((4, 4, 3), np.uint8))
    recipe = small_library(tmp_path / "lib")
    (tmp_path / "lib" / "maps").mkdir()
    (tmp_path / "lib" / "maps" / "base.png").symlink_to(secret / "color.png")
    from batch_helpers import sphere_obj

    sphere_obj(tmp_path / "lib" / "src" / "m.obj", 6)
    recipe.write_text(recipe.read_text() + '\n[[step]]\nname = "render"\nop = "render"\ninputs = ["src/m.obj"]\n'
                      'output = "{stem}.png"\n[step.options]\nbase = "maps/base.png"\n')
    status, out = batch(recipe, "--dry-run", capsys=capsys)
    assert status == 1
    assert_recipe_error(out, recipe, 15, "option base:", "use --allow-external-inputs")


# -- placeholders --------------------------------------------------------------------------------

@pytest.mark.parametrize("output", ["{stem:{name}}.png", "{stem:d}.png", "{stem:>3000000000}.png", "{stem!r}.png"])
def test_a_placeholder_takes_no_format_spec(output, tmp_path, capsys):
    recipe = small_library(tmp_path / "lib", output=output)
    status, out = batch(recipe, capsys=capsys)
    assert status == 1
    assert_recipe_error(out, recipe, 7, "takes no format spec or conversion")


@pytest.mark.parametrize("output", ["{stem.upper}.png", "{stem[0]}.png", "{}.png", "{0}.png"])
def test_a_placeholder_is_a_bare_name(output, tmp_path, capsys):
    recipe = small_library(tmp_path / "lib", output=output)
    status, out = batch(recipe, capsys=capsys)
    assert status == 1
    assert_recipe_error(out, recipe, 7, "unknown placeholder")
