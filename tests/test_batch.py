"""bumpkit batch: byte-identical to the single commands, incremental case by case, recipe errors
with their lines, failures that do not stop the others, interrupts that resume, concurrent runs."""

import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest
from batch_helpers import make_library, tree_bytes

from bumpkit.cli import main

ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}


def batch(recipe, *extra, capsys=None):
    status = main(["batch", str(recipe), *extra])
    out = capsys.readouterr() if capsys is not None else None
    return status, out


def report(path):
    data = json.loads(path.read_text())
    return {t["task"]: t for t in data["tasks"]}, data["summary"]


@pytest.fixture
def library(tmp_path):
    return make_library(tmp_path / "lib")


def test_pool_serial_and_single_commands_write_the_same_bytes(library, tmp_path, capsys):
    assert batch(library, "--jobs", "1", "--output-root", str(tmp_path / "serial"), capsys=capsys)[0] == 0
    status, out = batch(library, "--jobs", "2", "--report", str(tmp_path / "r.json"), capsys=capsys)
    assert status == 0, out.err
    pooled = tree_bytes(library.parent / "out")
    assert pooled == tree_bytes(tmp_path / "serial")
    assert len(pooled) == 9  # 3 normal maps, 3 heights, 3 GLBs
    # the same files from the commands a user would type, one by one
    cli = tmp_path / "cli"
    cli.mkdir()
    src = library.parent / "src"
    for k in range(3):
        assert main(["normals", str(src / f"a{k}.png"), "--blur", "0.5", "--height-range", "4",
                     "-o", str(cli / f"a{k}_normal.png")]) == 0
        assert main(["height", str(cli / f"a{k}_normal.png"), "-o", str(cli / f"a{k}_normal_height.png")]) == 0
        assert main(["tangents", str(src / f"a{k}.obj"), "--normal-map", str(cli / f"a{k}_normal.png"),
                     "-o", str(cli / f"a{k}.glb")]) == 0
    assert tree_bytes(cli) == pooled
    tasks, summary = report(tmp_path / "r.json")
    assert summary["counts"] == {"done": 9, "skipped": 0, "failed": 0}
    t = tasks["a1.glb"]
    assert t["op"] == "tangents" and t["status"] == "done" and t["exit_status"] == 0
    assert t["inputs"]["normal-map"].endswith("a1_normal.png") and t["inputs"]["source"].endswith("a1.obj")
    assert t["options"]["method"] == "mikktspace"  # the command's default, filled in
    assert t["wall_s"] > 0 and t["peak_rss_mib"] > 10 and "a1.glb" in t["message"]


def test_second_run_redoes_nothing_and_says_so(library, capsys):
    assert batch(library, capsys=capsys)[0] == 0
    stamps = {p: p.stat().st_mtime_ns for p in (library.parent / "out").iterdir()}
    status, out = batch(library, capsys=capsys)
    assert status == 0
    assert "0 done, 9 skipped" in out.err and "nothing to do" in out.err
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps


def _statuses(path):
    return {k: v["status"] for k, v in report(path)[0].items()}


def test_changed_input_or_option_redoes_exactly_what_depends_on_it(library, tmp_path, capsys):
    from batch_helpers import height_png

    rep = tmp_path / "r.json"
    assert batch(library, capsys=capsys)[0] == 0
    height_png(library.parent / "src" / "a1.png", 64, 99)  # new bytes for one height map
    assert batch(library, "--report", str(rep), capsys=capsys)[0] == 0
    ran = {k for k, s in _statuses(rep).items() if s == "done"}
    assert ran == {"a1_normal.png", "a1_normal_height.png", "a1.glb"}
    # one option of the first step: every normal map and everything made from them
    library.write_text(library.read_text().replace("blur = 0.5", "blur = 1.5"))
    assert batch(library, "--report", str(rep), capsys=capsys)[0] == 0
    assert all(s == "done" for s in _statuses(rep).values())
    # an option left at its default is the same task as the option not given at all
    library.write_text(library.read_text().replace("height-range = 4", "height-range = 4\nkernel = \"central\""))
    assert batch(library, "--report", str(rep), capsys=capsys)[0] == 0
    assert all(s == "skipped" for s in _statuses(rep).values())


def test_deleted_or_modified_output_is_rebuilt(library, tmp_path, capsys):
    rep = tmp_path / "r.json"
    out = library.parent / "out"
    assert batch(library, capsys=capsys)[0] == 0
    before = tree_bytes(out)
    (out / "a0_normal.png").unlink()
    with open(out / "a2.glb", "ab") as f:
        f.write(b"x")
    assert batch(library, "--report", str(rep), capsys=capsys)[0] == 0
    # rebuilt byte-identical, so what depends on them stays as it was
    assert {k for k, s in _statuses(rep).items() if s == "done"} == {"a0_normal.png", "a2.glb"}
    assert tree_bytes(out) == before


def test_dry_run_prints_what_would_run_and_runs_nothing(library, capsys):
    status, out = batch(library, "--dry-run", capsys=capsys)
    assert status == 0
    assert not (library.parent / "out").exists()
    lines = out.out.splitlines()
    assert "run  normals: a0.png -> a0_normal.png (new)" in lines
    assert "run  height: a0_normal.png -> a0_normal_height.png (after a0_normal.png)" in lines
    assert lines[-1].endswith("9 of 9 tasks would run")
    batch(library, capsys=capsys)
    (library.parent / "src" / "a2.obj").write_text((library.parent / "src" / "a0.obj").read_text())
    out = batch(library, "-n", capsys=capsys)[1].out.splitlines()
    assert [line for line in out if line.startswith("run ")] == [
        "run  tangents: a2.obj -> a2.glb (inputs or options changed)"]


def test_a_failing_task_is_reported_and_the_others_finish(library, tmp_path, capsys):
    (library.parent / "src" / "a1.png").write_bytes(b"not a png")
    status, out = batch(library, "--report", str(tmp_path / "r.json"), capsys=capsys)
    assert status == 1
    st = _statuses(tmp_path / "r.json")
    assert st["a1_normal.png"] == "failed" and st["a1_normal_height.png"] == "failed" and st["a1.glb"] == "failed"
    assert [k for k, s in st.items() if s == "done"] == [
        "a0_normal.png", "a2_normal.png", "a0_normal_height.png", "a2_normal_height.png", "a0.glb", "a2.glb"]
    assert "FAILED a1_normal.png (step normals, line 3)" in out.err and "a1.png" in out.err
    assert "not run: a1_normal.png failed" in out.err
    tasks, _ = report(tmp_path / "r.json")
    assert tasks["a1_normal.png"]["exit_status"] == 1


def test_an_existing_file_the_recipe_did_not_make_needs_force(library, capsys):
    out = library.parent / "out"
    out.mkdir()
    (out / "a0.glb").write_bytes(b"mine")
    status, res = batch(library, capsys=capsys)
    assert status == 1 and "a0.glb: output exists" in res.err
    assert (out / "a0.glb").read_bytes() == b"mine"
    assert batch(library, "--force", capsys=capsys)[0] == 0
    assert (out / "a0.glb").read_bytes()[:4] == b"glTF"


ERRORS = {
    "unknown operation": ('op = "tangents"', 'op = "tangentz"', 20, "unknown operation 'tangentz'"),
    "unknown option": ('normal-map = "@normals"', 'normal-map = "@normals"\nmethd = "lengyel"', 25,
                       "unknown option 'methd'"),
    "bad value": ("blur = 0.5", "blur = -2", 9, "--blur"),
    "glob matching nothing": ('inputs = ["src/*.obj"]', 'inputs = ["src/*.fbx"]', 21, "'src/*.fbx' matches no file"),
    "output collision": ('output = "{stem}.glb"', 'output = "{stem}_normal.png"', 22,
                         "is also written by step 'normals' (line 3)"),
    "cycle": ('inputs = ["src/*.png"]', 'inputs = ["@height"]', 3,
              "the steps form a cycle: normals (line 3) -> height (line 12) -> normals (line 3)"),
    "reserved option": ("blur = 0.5", "force = true", 9, "'force' is set by `bumpkit batch --force`"),
    "unknown placeholder": ('output = "{stem}.glb"', 'output = "{stemm}.glb"', 22, "unknown placeholder {stemm}"),
}


@pytest.mark.parametrize("case", ERRORS, ids=list(ERRORS))
def test_recipe_errors_name_the_line(case, library, capsys):
    old, new, line, message = ERRORS[case]
    text = library.read_text()
    assert old in text
    library.write_text(text.replace(old, new, 1))
    status, out = batch(library, capsys=capsys)
    assert status == 1
    assert out.err.startswith(f"bumpkit: error: {library}:{line}: "), out.err
    assert message in out.err and out.err.count("\n") == 1
    assert not (library.parent / "out").exists()  # nothing ran


@pytest.mark.slow
def test_interrupted_batch_leaves_no_partial_output_and_resumes(tmp_path):
    # enough tasks that a loaded machine cannot finish them all between the poll and the signal
    recipe = make_library(tmp_path / "lib", n=30, size=512, blur=8.0)
    reference = tmp_path / "ref"
    assert main(["batch", str(recipe), "-j", "1", "--output-root", str(reference)]) == 0
    out = recipe.parent / "out"
    # SIGINT as a terminal's Ctrl-C delivers it: a child of a background job starts with it
    # ignored, and Python then leaves it ignored
    proc = subprocess.Popen([sys.executable, "-m", "bumpkit", "batch", str(recipe), "-j", "1"], env=ENV,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # noqa: PLW1509
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(list(out.glob("*_normal.png"))) < 2:
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    made = tree_bytes(out)
    ref = tree_bytes(reference)
    assert 2 <= len(made) < len(ref), (sorted(made), err)
    assert all(ref[name] == digest for name, digest in made.items())  # every file there is whole
    assert not [p for p in out.iterdir() if p.name.startswith(".a")]  # no temporaries left
    resumed = subprocess.run([sys.executable, "-m", "bumpkit", "batch", str(recipe), "-j", "1"], env=ENV,
                             capture_output=True, text=True, timeout=120, check=False)
    assert resumed.returncode == 0, resumed.stderr
    done, skipped = map(int, re.search(r"(\d+) done, (\d+) skipped", resumed.stderr).groups())
    # what finished is not redone; a task stopped between publishing and being recorded is
    # redone (its output was claimed by the recipe, so it is rebuilt, not refused as foreign)
    assert done + skipped == len(ref) and skipped >= max(1, len(made) - 1)
    assert tree_bytes(out) == ref


def test_two_batches_at_once_keep_the_manifest_whole(tmp_path):
    recipe = make_library(tmp_path / "lib", n=6, size=96)
    procs = [subprocess.Popen([sys.executable, "-m", "bumpkit", "batch", str(recipe), "-j", "1"], env=ENV,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    errs = [p.communicate(timeout=180)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs
    manifest = json.loads((recipe.parent / "out" / ".bumpkit-manifest.json").read_text())
    assert len(manifest["tasks"]) == 18 and all(e["status"] == "done" for e in manifest["tasks"].values())
    again = subprocess.run([sys.executable, "-m", "bumpkit", "batch", str(recipe)], env=ENV,
                           capture_output=True, text=True, timeout=120, check=False)
    assert again.returncode == 0 and "0 done, 18 skipped" in again.stderr


def test_the_bundled_recipe_parses_and_plans(fixtures_dir, tmp_path, capsys):
    status, out = batch(fixtures_dir / "recipes" / "demo.toml", "-n", "--output-root", str(tmp_path), capsys=capsys)
    assert status == 0
    assert out.out.splitlines()[-1].endswith("11 of 11 tasks would run")


def test_report_carries_the_validator_verdict_and_verify_scores(tmp_path, capsys):
    extra = """
[[step]]
name = "verify"
op = "verify"
inputs = ["@tangents"]
output = "{stem}_verify"
[step.options]
height = "src/{stem}.png"
size = "64"
views = 2
"""
    recipe = make_library(tmp_path / "lib", n=1, extra=extra)
    rep = tmp_path / "r.json"
    status, out = batch(recipe, "--validate", "--report", str(rep), capsys=capsys)
    tasks, _ = report(rep)
    glb = tasks["a0.glb"]
    assert list(glb["validator"].values()) == [{"errors": 0, "warnings": 0, "infos": glb["validator"][
        next(iter(glb["validator"]))]["infos"]}]
    v = tasks["a0_verify/report.json"]
    assert v["inputs"]["height"].endswith("src/a0.png") and v["status"] in ("done", "failed")
    assert isinstance(v["verify"]["passed"], bool) and v["verify"]["pooled"]["mean_deg"] >= 0
    assert status == (0 if v["verify"]["passed"] else 1)
    assert f"verify a0_verify/report.json: {'pass' if v['verify']['passed'] else 'FAIL'}, mean" in out.err
    assert "glTF-Validator: 1 checked, 0 with errors" in out.err


def test_an_output_option_is_relative_to_the_output_root_and_matches_the_command(tmp_path, capsys):
    extra = """
[[step]]
name = "bake"
op = "bake"
inputs = ["src/*.obj"]
output = "baked/{stem}_star.png"
[step.options]
size = 32
glb = "baked/{stem}_star.glb"
"""
    recipe = make_library(tmp_path / "lib", n=1, extra=extra)
    assert batch(recipe, capsys=capsys)[0] == 0
    out = recipe.parent / "out" / "baked"
    single = tmp_path / "single"
    single.mkdir()
    assert main(["bake", str(recipe.parent / "src" / "a0.obj"), "--size", "32", "-o", str(single / "a0_star.png"),
                 "--glb", str(single / "a0_star.glb")]) == 0
    assert tree_bytes(out) == tree_bytes(single)
    (out / "a0_star.glb").unlink()  # the second output is tracked too
    status, res = batch(recipe, capsys=capsys)
    assert status == 0 and "1 done, 3 skipped" in res.err


def test_a_hostile_recipe_file_is_one_recipe_error(tmp_path, capsys, monkeypatch):
    from bumpkit.batch import recipe as recipe_module

    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    status, out = batch(deep, capsys=capsys)
    assert status != 0 and "deep.toml: not valid TOML" in out.err and "Traceback" not in out.err
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * 4096 + "\n")
    monkeypatch.setattr(recipe_module, "MAX_RECIPE_BYTES", 1024)
    status, out = batch(big, capsys=capsys)
    assert status != 0 and "big.toml: 4099 bytes, over the 0 MiB limit of a recipe" in out.err


def test_a_manifest_nested_past_json_starts_afresh(library, capsys):
    manifest = library.parent / "out" / ".bumpkit-manifest.json"
    manifest.parent.mkdir(parents=True, exist_ok=True)
    manifest.write_text("[" * 100000 + "]" * 100000)
    status, out = batch(library, capsys=capsys)
    assert status == 0, out.err


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_a_tasks_warnings_reach_the_console_and_the_report_as_clean_lines(jobs, tmp_path, capsys):
    recipe = make_library(tmp_path / "lib", n=2)
    src = recipe.parent / "src"
    for k in range(2):  # each OBJ names a material library that is not there
        obj = src / f"a{k}.obj"
        obj.write_text("mtllib missing.mtl\nusemtl skin\n" + obj.read_text())
    rep = tmp_path / "r.json"
    status, out = batch(recipe, "-j", jobs, "--report", str(rep), capsys=capsys)
    assert status == 0, out.err
    expected = {k: f"{src / f'a{k}.obj'}: material library 'missing.mtl': not found; its materials are not used "
                   "(the mesh gets the default material)" for k in range(2)}
    # one line per task (once per task, also when one process runs both), nothing else warns
    lines = [line for line in out.err.splitlines() if "warning:" in line.lower() or "Warning" in line]
    assert lines == [f"bumpkit: warning: {expected[k]}" for k in range(2)]
    tasks, _ = report(rep)
    for k in range(2):
        assert tasks[f"a{k}.glb"]["warnings"] == [expected[k]]
        assert "material library" not in tasks[f"a{k}.glb"]["message"]  # said once, as a warning
    assert all(t["warnings"] == [] for name, t in tasks.items() if not name.endswith(".glb"))
    assert "BumpkitWarning" not in rep.read_text() and ".py:" not in rep.read_text()


def test_a_verify_tasks_notices_are_its_warnings(tmp_path, capsys):
    extra = """
[[step]]
name = "verify"
op = "verify"
inputs = ["@tangents"]
output = "{stem}_verify"
[step.options]
size = "48"
views = 1
"""
    recipe = make_library(tmp_path / "lib", n=1, extra=extra)  # no height: verify integrates the map
    rep = tmp_path / "r.json"
    status, out = batch(recipe, "--report", str(rep), capsys=capsys)
    assert status in (0, 1), out.err  # 1: the check itself may fail; the notices are there either way
    verify_dir = recipe.parent / "out" / "a0_verify"
    notices = json.loads((verify_dir / "report.json").read_text())["notices"]
    assert any(n.startswith("no height map: the relief is integrated") for n in notices)
    glb = recipe.parent / "out" / "a0.glb"
    expected = [f"{glb}: {' '.join(n.split())}" for n in notices]  # about the task's input, the GLB
    assert report(rep)[0]["a0_verify/report.json"]["warnings"] == expected
    assert [line for line in out.err.splitlines() if line.startswith("bumpkit: warning:")] == [
        f"bumpkit: warning: {w}" for w in expected]
