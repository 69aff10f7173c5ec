"""The review page in a real browser: headless Chromium (npm ``@sparticuz/chromium``, driven by
``puppeteer-core`` from tools/node/review_browser.mjs; never a system browser), over HTTP as a
studio intranet or ``python3 -m http.server`` serves it.

A real batch (``bumpkit batch --review``) makes the outputs and previews, one task of it fails
and one asset is named ``<img src=x onerror=...>``; a record named ``<script>...</script>`` with a
missing file is added to its report and the page remade with ``bumpkit review DIR``. Checked:
no console error and no failed request, every image decoded (naturalWidth > 0), no script from
a name ran, the filters and search show exactly the cards they should, Tab reaches the filters
in order, the 3D view draws the asset (pixels that are not background, each toggle changes
them, and toggled back they are the same again), the view matches a golden PNG within a
tolerance, and a 2,000-card page applies a filter in well under a second.
"""

from __future__ import annotations

import functools
import http.server
import json
import os
import shutil
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest

from bumpkit.batch.review import review_html
from bumpkit.cli import main
from bumpkit.io.images import read_image, write_image

pytestmark = pytest.mark.slow  # starts a browser (about 20 s): `pytest -m "not slow"` skips it

REPO = Path(__file__).resolve().parent.parent
NODE_TOOLS = REPO / "tools" / "node"
GOLDEN = REPO / "fixtures" / "golden" / "review_viewer.png"
EVIL_FILE = "<img src=x onerror=window.__xss=1>"
EVIL_RECORD = "<script>window.__xss=2</script>"
#: a pixel differs when a channel is off by more than this (of 255); at most MAX_DIFFERING of them
PIXEL_TOLERANCE, MAX_DIFFERING = 24, 0.01

RECIPE = """
output_root = "out"

[[step]]
name = "normals"
op = "normals"
inputs = ["in/*.png"]
output = "{stem}_normal.png"

[[step]]
name = "tangents"
op = "tangents"
inputs = ["mesh/spot_triangulated.obj"]
output = "spot.glb"
[step.options]
normal-map = "in_maps/spot_normal.png"
"""


def _node() -> str:
    node = shutil.which("node")
    if node is None or not (NODE_TOOLS / "node_modules" / "@sparticuz" / "chromium").is_dir():
        pytest.fail("headless Chromium is required: install node and run `npm ci --prefix tools/node`")
    return node


def _batch(tmp: Path) -> Path:
    """A real batch's output folder (its report and review page), with a failed task and hostile names."""
    for sub in ("in", "mesh", "in_maps"):
        (tmp / sub).mkdir()
    height = read_image(REPO / "fixtures/textures/SheetMetal002/SheetMetal002_1K-PNG_Displacement.png")
    write_image(tmp / "in" / "sheet.png", height[::4, ::4].copy())
    write_image(tmp / "in" / f"{EVIL_FILE}.png", height[:128, :128].copy())
    (tmp / "in" / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n not really")
    shutil.copy(REPO / "fixtures/meshes/spot_triangulated.obj", tmp / "mesh")
    shutil.copy(REPO / "fixtures/textures/SheetMetal002/SheetMetal002_1K-PNG_NormalGL.png",
                tmp / "in_maps" / "spot_normal.png")
    (tmp / "recipe.toml").write_text(RECIPE)
    out = tmp / "out"
    status = main(["batch", str(tmp / "recipe.toml"), "-j", "1", "--report", str(out / "report.json"),
                   "--review", str(out / "review.html")])
    assert status == 1  # broken.png fails; the others run
    assert (out / "review.html").is_file() and (out / ".bumpkit-thumbnails" / "sheet_normal.png.jpg").is_file()
    report = json.loads((out / "report.json").read_text())
    report["tasks"].append({"task": EVIL_RECORD, "asset": EVIL_RECORD, "step": "normals", "op": "normals",
                            "status": "done", "outputs": {str(out / "gone.png"): "0" * 64},
                            "warnings": [EVIL_RECORD], "wall_s": 0.1, "peak_rss_mib": 10.0})
    (out / "report.json").write_text(json.dumps(report))
    assert main(["review", str(out), "-o", str(out / "review.html"), "--force"]) == 0
    return out


def _big_page(out: Path, n: int = 2000) -> Path:
    image = str(out / "sheet_normal.png")
    tasks = [{"task": f"asset_{i:04d}.png", "asset": f"asset_{i:04d}", "step": "normals", "op": "normals",
              "status": "failed" if i % 10 == 0 else "done", "outputs": {image: "0" * 64},
              "wall_s": (i * 37 % 100) / 10, "peak_rss_mib": 50.0, "warnings": []} for i in range(n)]
    page = out / "big.html"
    report = {"format": 2, "summary": {"manifest": str(out / ".bumpkit-manifest.json")}, "tasks": tasks}
    page.write_text(review_html(report, out))
    return page


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


def _differing(a: np.ndarray, b: np.ndarray) -> float:
    return float((np.abs(a[..., :3].astype(int) - b[..., :3].astype(int)).max(axis=-1) > PIXEL_TOLERANCE).mean())


@pytest.fixture(scope="module")
def seen(tmp_path_factory):
    node = _node()
    tmp = tmp_path_factory.mktemp("review_browser")
    out = _batch(tmp)
    _big_page(out)
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(tmp)))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    base = f"http://127.0.0.1:{server.server_address[1]}/out"
    config = tmp / "config.json"
    shot = tmp / "viewer.png"
    config.write_text(json.dumps({"page": f"{base}/review.html", "file": (out / "review.html").as_uri(),
                                  "big": f"{base}/big.html", "screenshot": str(shot)}))
    try:
        proc = subprocess.run([node, str(NODE_TOOLS / "review_browser.mjs"), str(config)], capture_output=True,
                              text=True, cwd=NODE_TOOLS, timeout=180)
    finally:
        server.shutdown()
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    print("browser stages (ms from node's start):", result["stages"], "2,000 cards:", result["big"])
    result["screenshot"] = shot
    result["report"] = json.loads((out / "report.json").read_text())
    return result


def test_the_page_loads_clean_and_every_image_decodes(seen):
    assert seen["problems"] == []
    # the normal maps of the two height maps that converted; previews at most 256 px wide
    assert sorted(width for _, width in seen["images"]) == [128, 256], seen["images"]
    assert all(src.startswith(".bumpkit-thumbnails/") for src, _ in seen["images"])  # the batch's previews


def test_names_with_markup_run_nothing(seen):
    assert seen["xss"] == [None, 0]  # window.__xss never set, no <script> inside the cards
    assert EVIL_FILE.lower() in seen["cards"] and EVIL_RECORD.lower() in seen["cards"]


def test_filters_and_search_show_exactly_their_cards(seen):
    tasks = seen["report"]["tasks"]
    failed = sorted({t["asset"].lower() for t in tasks if t["status"] == "failed"})
    assert failed == ["broken"]
    assert sorted(seen["filterFailed"]["visible"]) == failed
    assert seen["filterFailed"]["count"] == f"1 of {len(seen['cards'])} shown"
    warned = {t["asset"].lower() for t in tasks if t.get("warnings")}
    assert EVIL_RECORD.lower() in warned and sorted(seen["filterWarnings"]["visible"]) == sorted(warned)
    assert seen["filterStep"]["visible"] == ["spot_triangulated"]
    assert seen["search"]["visible"] == ["spot_triangulated"]
    assert seen["tabOrder"][:4] == ["show", "step", "sort", "q"]  # native controls, in order


def test_the_3d_view_draws_the_asset_and_its_toggles(seen):
    v = seen["viewer"]
    assert v["state"] == "ready", v["status"]
    assert v["name"] == "spot_triangulated: spot.glb" and "TANGENT on 1 of 1" in v["status"]
    assert (v["base"]["width"], v["base"]["height"]) == (480, 360)
    assert 0.1 < v["base"]["covered"] < 0.9  # the cow fills part of the frame
    for toggle in ("normalOff", "checker", "wireframe", "frames"):
        assert v[toggle]["hash"] != v["base"]["hash"], toggle
    assert v["wireframe"]["covered"] < v["base"]["covered"]
    assert v["again"]["hash"] == v["base"]["hash"]  # toggled back: the same pixels


def test_the_3d_view_matches_its_golden(seen):
    shot = read_image(seen["screenshot"])
    if os.environ.get("BUMPKIT_WRITE_GOLDEN"):
        GOLDEN.parent.mkdir(parents=True, exist_ok=True)
        write_image(GOLDEN, shot[..., :3].copy(), force=True)
    golden = read_image(GOLDEN)
    assert shot.shape[:2] == golden.shape[:2] == (360, 480)
    assert _differing(shot, golden) <= MAX_DIFFERING


def test_without_javascript_every_card_table_and_image_is_there(seen):
    plain = seen["plain"]
    assert plain["problems"] == [] and not plain["toolbarShown"]  # no controls that would do nothing
    assert plain["cards"] == plain["tables"] == len(seen["cards"])
    assert sorted(plain["images"]) == [128, 256]


def test_from_a_file_url_the_page_works_and_the_3d_view_says_what_it_needs(seen):
    assert seen["file"]["count"] == f"1 of {len(seen['cards'])} shown"
    assert "needs the page served over HTTP" in seen["file"]["status"]


def test_a_2000_card_page_stays_responsive(seen):
    big = seen["big"]
    assert big["problems"] == [] and big["cards"] == 2000
    assert big["failed"]["count"] == "200 of 2000 shown" and big["failed"]["ms"] < 1000
    assert big["search"]["count"] == "1 of 2000 shown" and big["search"]["ms"] < 1000
    assert big["sort"]["ms"] < 1000
    assert big["loadMs"] < 5000
