"""bumpkit review: a batch report on one HTML page -- every task a card, names and messages
escaped, images linked relative to the page and lazy, missing files said, bad reports refused."""

from __future__ import annotations

import json
from html.parser import HTMLParser

import numpy as np
import pytest

from bumpkit.batch.review import load_report, review_html
from bumpkit.cli import main
from bumpkit.errors import InputError
from bumpkit.io.images import write_image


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
    assert cards["warned"]["data-warned"] == "1" and cards["bad"]["data-step"] == "bake"
    steps = [a.get("value") for t, a in tags.tags if t == "option"]
    assert "bake" in steps and "normals" in steps and "failed" in steps
    assert "FAIL" in "".join(tags.text)


def test_a_large_report_makes_one_card_a_task(tmp_path):
    recs = [_record(f"asset_{i:05d}", warnings=["w"] if i % 7 == 0 else []) for i in range(10_000)]
    page = review_html(load_report(_report(tmp_path, recs)), tmp_path)
    assert page.count("<article ") == 10_000


def test_bad_reports_are_refused(tmp_path):
    with pytest.raises(InputError, match="no batch report"):
        load_report(tmp_path)
    (tmp_path / "report.json").write_text("{not json")
    with pytest.raises(InputError, match="not a JSON"):
        load_report(tmp_path)
    (tmp_path / "report.json").write_text(json.dumps({"summary": {}, "results": []}))
    with pytest.raises(InputError, match="this version"):
        load_report(tmp_path / "report.json")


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
