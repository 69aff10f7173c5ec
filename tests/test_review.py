"""bumpkit review: a batch report on one HTML page -- every task a card, names and messages
escaped, images linked relative to the page and lazy, missing files said, bad reports refused."""

from __future__ import annotations

import fnmatch
import hashlib
import json
import re
import tomllib
from html.parser import HTMLParser
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import bumpkit
from bumpkit.batch.report import task_record
from bumpkit.batch.review import find_report, load_report, review_html
from bumpkit.batch.thumbnails import THUMBNAIL_PX, make_thumbnails, preview_pixels
from bumpkit.cli import main
from bumpkit.errors import InputError
from bumpkit.io.images import read_image, write_image


class _Tags(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags, self.text = [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))

    def handle_data(self, data):
        self.text.append(data)


def _parse(page: str) -> _Tags:
    p = _Tags()
    p.feed(page)
    return p


def _record(name, outputs=(), **extra):
    return {"task": name, "step": extra.pop("step", "normals"), "op": "normals", "line": 3, "status": "done",
            "outputs": {str(o): "0" * 64 for o in outputs}, "wall_s": 0.5, "peak_rss_mib": 40.0,
            "message": "", "warnings": [], **extra}


def _report(tmp_path, records):
    path = tmp_path / "report.json"
    path.write_text(json.dumps({"summary": {"recipe": "r.toml", "counts": {"done": len(records)}, "wall_s": 1.0},
                                "tasks": records}))
    return path


def test_names_and_messages_are_text_not_markup(tmp_path):
    evil = "<script>alert('x')</script>"
    rec = _record(evil, status="failed", message="<img src=x onerror=alert(1)>", warnings=[evil])
    page = review_html(load_report(_report(tmp_path, [rec])), tmp_path)
    tags = _parse(page)
    # the page's own two (the import map and the page script), nothing from the report
    assert [a.get("type") for t, a in tags.tags if t == "script"] == ["importmap", None]
    assert not any(t == "img" and a.get("onerror") for t, a in tags.tags)
    assert evil in "".join(tags.text)  # shown as text


def test_images_are_lazy_relative_links_and_missing_files_are_said(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    write_image(out / "a_normal.png", np.zeros((4, 4, 3), np.uint8))
    rec = _record("a", [out / "a_normal.png", out / "gone.png", out / "a.glb"])
    (out / "a.glb").write_bytes(b"glTF")
    page_dir = tmp_path / "pages"
    page_dir.mkdir()
    tags = _parse(review_html(load_report(_report(tmp_path, [rec])), page_dir))
    imgs = [a for t, a in tags.tags if t == "img"]
    assert [(a["src"], a["loading"]) for a in imgs] == [("../out/a_normal.png", "lazy")]
    assert "gone.png (missing)" in "".join(tags.text)
    assert ("a", {"href": "../out/a.glb"}) in tags.tags


def test_filters_have_what_they_filter_on(tmp_path):
    recs = [_record("ok"), _record("bad", status="failed", step="bake"), _record("warned", warnings=["w"]),
            _record("checked", verify={"passed": False, "pooled": {"mean_deg": 7.5, "p95_deg": 12.0},
                                       "views": [{"view": "front", "mean_deg": 7.5}]})]
    tags = _parse(review_html(load_report(_report(tmp_path, recs)), tmp_path))
    cards = {a["data-name"]: a for t, a in tags.tags if t == "article"}
    assert [cards[n]["data-failed"] for n in ("ok", "bad", "warned", "checked")] == ["0", "1", "0", "1"]
    assert cards["warned"]["data-warned"] == "1" and cards["bad"]["data-steps"] == " bake "
    steps = [a.get("value") for t, a in tags.tags if t == "option"]
    assert "bake" in steps and "normals" in steps and "failed" in steps
    assert "FAIL" in "".join(tags.text)


def test_a_large_report_makes_one_card_a_task(tmp_path):
    recs = [_record(f"asset_{i:05d}", warnings=["w"] if i % 7 == 0 else []) for i in range(10_000)]
    page = review_html(load_report(_report(tmp_path, recs)), tmp_path)
    assert page.count("<article ") == 10_000


def test_bad_reports_are_refused(tmp_path):
    with pytest.raises(InputError, match="folder without a batch report"):
        load_report(tmp_path)
    (tmp_path / ".bumpkit-manifest.json").write_text("{}")
    with pytest.raises(InputError, match="batch output folder without a batch report"):
        load_report(tmp_path)
    with pytest.raises(InputError, match="no such file"):
        load_report(tmp_path / "gone")
    (tmp_path / "report.json").write_text("{not json")
    with pytest.raises(InputError, match="not a JSON"):
        load_report(tmp_path)
    (tmp_path / "report.json").write_text(json.dumps({"summary": {}, "results": []}))
    with pytest.raises(InputError, match="this version"):
        load_report(tmp_path / "report.json")
    (tmp_path / "report.json").write_text(json.dumps({"format": 99, "summary": {}, "tasks": []}))
    with pytest.raises(InputError, match="format 99, newer"):
        load_report(tmp_path)


def test_cli_writes_the_page_and_keeps_an_existing_one(tmp_path, capsys):
    report = _report(tmp_path, [_record("a")])
    page = tmp_path / "review.html"
    assert main(["review", str(report), "-o", str(page)]) == 0
    assert page.read_text().startswith("<!DOCTYPE html>")
    before = page.read_bytes()
    assert main(["review", str(report), "-o", str(page)]) == 1
    assert "exists" in capsys.readouterr().err and page.read_bytes() == before
    assert main(["review", str(tmp_path / "none.json"), "-o", str(tmp_path / "x.html")]) == 1
    assert not (tmp_path / "x.html").exists()
    capsys.readouterr()
    empty = tmp_path / "batch_out"
    empty.mkdir()
    (empty / ".bumpkit-manifest.json").write_text("{}")
    assert main(["review", str(empty), "-o", str(tmp_path / "x.html")]) == 1
    err = capsys.readouterr().err
    assert "batch output folder without a batch report" in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err and not (tmp_path / "x.html").exists()


def test_a_folder_report_of_any_name_is_found(tmp_path):
    (tmp_path / ".bumpkit-manifest.json").write_text("{}")
    (tmp_path / "a_settings.json").write_text("{}")  # JSON, not a report: passed over
    (tmp_path / "batch-report.json").write_text(json.dumps({"format": 2, "tasks": [_record("a")]}))
    assert find_report(tmp_path) == tmp_path / "batch-report.json"
    assert load_report(tmp_path)["tasks"][0]["task"] == "a"


def test_a_card_per_asset_and_one_per_task_for_older_reports(tmp_path):
    recs = [_record("spot.glb", asset="spot", step="tangents"), _record("cow.glb", asset="cow", step="tangents"),
            _record("spot_render.png", asset="spot", step="render", status="failed", message="boom")]
    tags = _parse(review_html({"format": 2, "tasks": recs}, tmp_path))
    cards = [a for t, a in tags.tags if t == "article"]
    assert [(c["data-name"], c["data-steps"], c["data-failed"]) for c in cards] == [
        ("spot", " tangents render ", "1"), ("cow", " tangents ", "0")]
    # per card a header row, then one row a task; the failed one marked
    assert [a.get("class") for t, a in tags.tags if t == "tr"] == [None, None, "bad", None, None]
    old = [{k: v for k, v in r.items() if k != "asset"} for r in recs]
    page = review_html({"tasks": old}, tmp_path)
    assert page.count("<article ") == 3 and "older bumpkit: one card per task" in page


def test_the_failing_view_is_marked(tmp_path):
    verify = {"passed": False, "threshold_deg": 5.0, "pooled": {"mean_deg": 4.0, "p95_deg": 9.0},
              "views": [{"view": "view0", "mean_deg": 1.0, "p95_deg": 2.0, "judged": True, "failed": []},
                        {"view": "view1", "mean_deg": 7.5, "p95_deg": 12.0, "judged": True, "failed": ["mean"]},
                        {"view": "view2", "mean_deg": 6.0, "judged": True}]}  # no "failed": by the threshold
    tags = _parse(review_html({"tasks": [_record("v", verify=verify)]}, tmp_path))
    marked = [a.get("class") for t, a in tags.tags if t == "li"]
    assert marked == [None, "bad", "bad"]
    assert "FAIL" in "".join(tags.text)


def test_previews_are_small_and_keep_the_picture(tmp_path):
    ramp = np.tile(np.linspace(0, 65535, 1024).astype(np.uint16), (512, 1))  # 16-bit gray, 1024 x 512
    write_image(tmp_path / "h.png", ramp)
    rgba = np.zeros((300, 200, 4), np.uint8)
    rgba[..., 0], rgba[..., 3] = 200, 0  # alpha dropped: the colour shows
    write_image(tmp_path / "c.png", rgba)
    (tmp_path / "bad.png").write_bytes(b"not a png")
    made = make_thumbnails([tmp_path / "h.png", tmp_path / "c.png", tmp_path / "bad.png", tmp_path / "x.glb"],
                           tmp_path)
    assert sorted(made) == [str(tmp_path / "c.png"), str(tmp_path / "h.png")]
    h = read_image(made[str(tmp_path / "h.png")])
    assert h.shape == (THUMBNAIL_PX // 2, THUMBNAIL_PX) and h.dtype == np.uint8
    assert np.abs(h.mean(axis=0) - np.linspace(0, 255, THUMBNAIL_PX)).max() < 4  # the ramp, in 8 bits
    c = read_image(made[str(tmp_path / "c.png")])
    assert c.shape == (THUMBNAIL_PX, 171, 3) and abs(float(c[..., 0].mean()) - 200) < 3
    assert Path(made[str(tmp_path / "h.png")]) == tmp_path / ".bumpkit-thumbnails" / "h.png.jpg"
    heights = np.linspace(-3.0, 5.0, 64 * 64, dtype=np.float32).reshape(64, 64)  # floats: min..max
    assert preview_pixels(heights).min() == 0 and preview_pixels(heights).max() == 255


def test_the_page_shows_previews_and_links_the_full_images(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    write_image(out / "n.png", np.full((512, 512, 3), 128, np.uint8))
    make_thumbnails([out / "n.png"], out)
    rec = _record("n", [out / "n.png"])
    tags = _parse(review_html({"summary": {"manifest": str(out / ".bumpkit-manifest.json")}, "tasks": [rec]}, out))
    assert ("img" in [t for t, _ in tags.tags])
    img = next(a for t, a in tags.tags if t == "img")
    link = next(a for t, a in tags.tags if t == "a" and a.get("href") == "n.png")
    assert img["src"] == ".bumpkit-thumbnails/n.png.jpg" and img["loading"] == "lazy" and link


def _sha256_table(text: str) -> dict[str, str]:
    return {name: digest for digest, name in re.findall(r"^([0-9a-f]{64})  (\S+)$", text, re.M)}


def test_three_js_ships_unmodified_with_its_license_and_is_copied_next_to_the_page(tmp_path):
    three = Path(bumpkit.__file__).parent / "batch" / "viewer" / "three"
    table = _sha256_table((three / "VERSION.md").read_text())
    files = {p.relative_to(three).as_posix() for p in three.rglob("*") if p.is_file()} - {"VERSION.md"}
    assert set(table) == files and "LICENSE" in files
    for name, digest in table.items():
        assert hashlib.sha256((three / name).read_bytes()).hexdigest() == digest, name
    assert "MIT License" in (three / "LICENSE").read_text()
    assert sum((three / n).stat().st_size for n in files) < 1_200_000
    report = _report(tmp_path, [_record("a")])
    page = tmp_path / "site" / "review.html"
    page.parent.mkdir()
    assert main(["review", str(report), "-o", str(page)]) == 0
    viewer = page.parent / "bumpkit-viewer"
    for name in table:
        assert (viewer / "three" / name).read_bytes() == (three / name).read_bytes()
    assert (viewer / "viewer.js").is_file()
    imports = json.loads(re.search(r'<script type="importmap">(.*?)</script>', page.read_text()).group(1))
    for target in imports["imports"].values():
        assert (page.parent / target).exists(), target  # the import map names files that are there
    for spec in re.findall(r"from '([^']+)'", (viewer / "viewer.js").read_text()):
        if spec.startswith("three/addons/"):
            assert (page.parent / imports["imports"]["three/addons/"] / spec[len("three/addons/"):]).is_file()


def test_an_up_to_date_verification_keeps_its_verdict_on_the_page(tmp_path):
    """A second batch run skips the verify task; its report.json still says pass or fail, and the card says it."""
    (tmp_path / "report.json").write_text(json.dumps({
        "passed": False, "threshold_deg": 5.0, "overall": {"mean_deg": 6.0, "p95_deg": 11.0},
        "views": [{"view": "view0", "mean_deg": 6.0, "p95_deg": 11.0, "judged": True, "failed": ["mean"]}],
        "notices": ["bounded"]}))
    task = SimpleNamespace(id="verify/report.json", origin="spot", source=tmp_path / "spot.glb", inputs={},
                           options={}, step=SimpleNamespace(name="verify", op="verify", line=9))
    record = task_record(task, {"status": "skipped", "outputs": {str(tmp_path / "report.json"): ["r", 1, "h"]},
                                "wall_s": 0.0, "peak_rss_mib": None})
    assert record["verify"]["passed"] is False and record["verify"]["views"][0]["failed"] == ["mean"]
    assert "notices" not in record and record["asset"] == "spot"
    tags = _parse(review_html({"format": 2, "tasks": [record]}, tmp_path))
    text = "".join(tags.text)
    assert "verify FAIL mean 6.00°, p95 11.00°" in " ".join(text.split())
    cells = [d for d in tags.text if d in ("skipped", "–")]
    assert cells == ["skipped", "–", "–"]  # not run: no time or memory to show


def test_every_viewer_file_is_package_data():
    """What the page inlines or copies must be in the wheel: pyproject's package-data patterns cover it."""
    root = Path(bumpkit.__file__).parent
    patterns = tomllib.loads((root.parent / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    files = [p.relative_to(root).as_posix() for p in (root / "batch" / "viewer").rglob("*") if p.is_file()]
    assert "batch/viewer/review.css" in files and "batch/viewer/three/build/three.module.min.js" in files
    missing = [f for f in files if not any(fnmatch.fnmatchcase(f, pat) for pat in patterns["bumpkit"])]
    assert missing == []


def test_batch_review_makes_previews_and_fills_those_an_earlier_run_left_out(tmp_path):
    (tmp_path / "in").mkdir()
    write_image(tmp_path / "in" / "a.png", np.tile(np.arange(64, dtype=np.uint8) * 4, (64, 1)))
    (tmp_path / "r.toml").write_text('output_root = "out"\n[[step]]\nname = "normals"\nop = "normals"\n'
                                     'inputs = ["in/*.png"]\noutput = "{stem}_n.png"\n')
    out = tmp_path / "out"
    argv = ["batch", str(tmp_path / "r.toml"), "-j", "1", "--review", str(out / "review.html")]
    assert main(argv) == 0
    preview = out / ".bumpkit-thumbnails" / "a_n.png.jpg"
    assert read_image(preview).shape == (64, 64, 3)  # made by the task, at most 256 px: as is
    assert (out / "bumpkit-viewer" / "viewer.js").is_file()
    img = next(a for t, a in _parse((out / "review.html").read_text()).tags if t == "img")
    assert img["src"] == ".bumpkit-thumbnails/a_n.png.jpg"
    preview.unlink()
    assert main(argv) == 0  # nothing runs; the page's preview is made again
    assert preview.is_file()
