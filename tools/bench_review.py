"""Benchmark the review page on a large library: ``bumpkit review`` of a 10,000-asset report.

Writes (in a temporary folder) a report of N assets with three tasks each (normals, tangents,
verify: 3N records), every asset's normal map a real PNG with the batch's preview next to it, a
GLB link, a verification with per-view figures, every 7th asset with a warning and every 10th
failed; then times, each once in this process:

1. ``load_report`` (the JSON read and checked),
2. ``review_html`` (the page built: escaping, previews looked up, cards),
3. ``bumpkit review DIR -o review.html`` as a child process (start-up, report, page, viewer copy),

and prints the page's size, wall and CPU seconds (CPU is what the load of a shared machine does not
inflate) and the load average. The target is generation <= 10 s for 10,000 assets.

    python tools/bench_review.py [--assets 10000]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bumpkit.batch.review import load_report, review_html
from bumpkit.batch.thumbnails import make_thumbnails
from bumpkit.io.images import write_image


def _records(out: Path, n: int) -> list[dict]:
    image, glb = out / "normal.png", out / "asset.glb"
    write_image(image, np.full((512, 512, 3), 128, np.uint8))
    glb.write_bytes(b"glTF")
    make_thumbnails([image], out)
    verify = {"passed": True, "threshold_deg": 5.0, "pooled": {"mean_deg": 1.2, "p95_deg": 4.0},
              "views": [{"view": f"view{v}", "mean_deg": 1.2, "p95_deg": 4.0, "judged": True, "failed": []}
                        for v in range(6)]}
    records = []
    for i in range(n):
        name, failed = f"asset_{i:05d}", i % 10 == 0
        base = {"asset": name, "wall_s": 0.5 + i % 13, "peak_rss_mib": 80.0 + i % 50, "message": "",
                "warnings": [f"{name}.obj: 3 degenerate triangles"] if i % 7 == 0 else []}
        records += [
            {**base, "task": f"{name}_normal.png", "step": "normals", "op": "normals", "status": "done",
             "outputs": {str(image): "0" * 64}},
            {**base, "task": f"{name}.glb", "step": "tangents", "op": "tangents", "status": "done",
             "outputs": {str(glb): "0" * 64}},
            {**base, "task": f"{name}/report.json", "step": "verify", "op": "verify",
             "status": "failed" if failed else "done", "outputs": {str(out / "gone.json"): "0" * 64},
             "message": "bumpkit: error: verification failed" if failed else "",
             "verify": dict(verify, passed=not failed)},
        ]
    return records


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--assets", type=int, default=10_000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        records = _records(out, args.assets)
        report = {"format": 2, "summary": {"recipe": "bench.toml", "manifest": str(out / ".bumpkit-manifest.json"),
                                           "counts": {"done": len(records)}}, "tasks": records}
        (out / "report.json").write_text(json.dumps(report))
        size = (out / "report.json").stat().st_size
        t0, c0 = time.perf_counter(), time.process_time()
        loaded = load_report(out)
        t1, c1 = time.perf_counter(), time.process_time()
        page = review_html(loaded, out)
        t2, c2 = time.perf_counter(), time.process_time()
        proc = subprocess.run([sys.executable, "-m", "bumpkit", "review", str(out), "-o", str(out / "review.html")],
                              capture_output=True, text=True, check=False)
        t3 = time.perf_counter()
        child = resource.getrusage(resource.RUSAGE_CHILDREN)
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            return 1
        print(f"{args.assets} assets, {len(records)} tasks, report {size / 1e6:.1f} MB")
        print(f"  load_report   {t1 - t0:6.2f} s wall, {c1 - c0:6.2f} s CPU")
        print(f"  review_html   {t2 - t1:6.2f} s wall, {c2 - c1:6.2f} s CPU  ({page.count('<article ')} cards, "
              f"{len(page) / 1e6:.1f} MB)")
        print(f"  bumpkit review (child process) {t3 - t2:6.2f} s wall, {child.ru_utime + child.ru_stime:6.2f} s CPU"
              "  (target <= 10 s)")
        print(f"  load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
