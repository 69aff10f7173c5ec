"""bumpkit.progress: the counts, the ETA and the two displays; the long commands report into it."""

import io
import subprocess
import sys

import pytest

from bumpkit.progress import ProgressDisplay, format_eta, report


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_report_is_a_no_op_without_a_callable_and_forwards_counts_with_one():
    report(None, 1, 2)
    seen = []
    report(lambda done, total, **c: seen.append((done, total, c)), 3, 5, skipped=1)
    assert seen == [(3, 5, {"skipped": 1})]


@pytest.mark.parametrize("seconds, text", [(None, "?"), (float("nan"), "?"), (-1, "?"), (0, "0:00"),
                                           (59.6, "1:00"), (61, "1:01"), (3600 + 62, "1:01:02")])
def test_format_eta(seconds, text):
    assert format_eta(seconds) == text


def test_eta_comes_from_the_units_that_ran_not_the_skipped_ones():
    clock = Clock()
    d = ProgressDisplay("x", total=10, stream=io.StringIO(), live=False, clock=clock)
    with d:
        d(4, skipped=2)  # 2 ran in 4 s -> 2 s each, 6 left -> 12 s
        clock.t = 4.0
        assert d.eta() == pytest.approx(12.0)
        d(10, skipped=2)
        assert d.eta() == 0.0


def test_plain_lines_are_throttled_and_the_last_state_is_always_printed():
    clock, out = Clock(), io.StringIO()
    with ProgressDisplay("batch r.toml", total=5, stream=out, live=False, interval=2.0, clock=clock) as d:
        d(1, running=2)          # first update: a line at once
        clock.t = 1.0
        d(2, running=2)          # within the interval: no line
        clock.t = 3.0
        d(3, skipped=1, failed=1, running=1)
        d(5, skipped=1, failed=1, running=0)   # finished: printed by close, once
    lines = out.getvalue().splitlines()
    assert lines == [
        "bumpkit: batch r.toml: 1/5 (done 1, running 2), ETA ?",  # nothing timed yet
        "bumpkit: batch r.toml: 3/5 (done 1, skipped 1, failed 1, running 1), ETA 0:03",
        "bumpkit: batch r.toml: 5/5 (done 3, skipped 1, failed 1), ETA 0:00",
    ]


def test_a_terminal_gets_the_rich_bar_with_the_counts():
    out = io.StringIO()
    with ProgressDisplay("verify m.glb", total=4, stream=out, live=True) as d:
        for i in range(4):
            d(i + 1, failed=1 if i == 3 else 0)
    text = out.getvalue()
    assert "\x1b[" in text  # a live (ANSI) display, not plain lines
    assert "verify m.glb" in text and "4/4" in text and "failed 1" in text
    assert "bumpkit: verify" not in text


def test_import_bumpkit_progress_does_not_import_rich():
    code = "import bumpkit.progress, sys; print('rich' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True).stdout.strip() == "False"


def test_verify_reports_each_view_and_the_cli_shows_it(tmp_path, fixtures_dir, capsys):
    from bumpkit.cli import main
    from bumpkit.io.images import read_image
    from bumpkit.io.meshio import load_mesh
    from bumpkit.render.materials import Material
    from bumpkit.render.prepare import prepare_primitive
    from bumpkit.verify.height_check import verify_mesh

    height = read_image(fixtures_dir / "textures/SheetMetal002/SheetMetal002_1K-PNG_Displacement.png")
    prim = load_mesh(fixtures_dir / "meshes/spot_triangulated.obj").primitives[0]
    arrays, _ = prepare_primitive(prim, Material(), need_tangents=True, where="spot")
    seen = []
    verify_mesh(arrays, height, n_views=3, size=(64, 64), keep_images=False,
                progress=lambda done, total: seen.append((done, total)))
    assert seen == [(1, 3), (2, 3), (3, 3)]

    main(["verify", str(fixtures_dir / "meshes/spot_triangulated.obj"), "--height",
          str(fixtures_dir / "textures/SheetMetal002/SheetMetal002_1K-PNG_Displacement.png"),
          "--views", "2", "--size", "64", "--tangents", "mikktspace"])
    err = capsys.readouterr().err
    assert "(views): 2/2 (done 2), ETA 0:00" in err


def test_render_of_several_views_reports_each_frame(tmp_path, fixtures_dir, capsys):
    from bumpkit.cli import main

    out = tmp_path / "r.png"
    assert main(["render", str(fixtures_dir / "meshes/spot_triangulated.obj"), "--size", "48",
                 "--view", "front", "--view", "back", "--view", "left", "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "render spot_triangulated.obj (views): 3/3 (done 3), ETA 0:00" in err
