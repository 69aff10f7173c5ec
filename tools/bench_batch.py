"""Benchmark ``bumpkit batch`` against a shell-style loop of single CLI calls, in the same run.

Generates (once, cached in --assets) 150 1024^2 16-bit height maps and 50 UV spheres of ~50k
triangles, and a recipe: normals on every height map, tangents on every mesh. Then, each as
a child process:

1. baseline: one ``bumpkit normals`` / ``bumpkit tangents`` call per file, one after another
   (what a shell loop does: start-up paid per file);
2. ``bumpkit batch -j JOBS`` (local process pool);
3. the same with nothing changed (every task skipped);
4. ``bumpkit batch --dask-local -j JOBS`` (a Dask LocalCluster of JOBS worker processes).

Prints the wall times, the ratios the targets speak of, the pool's overhead per task
((wall x jobs - sum of the tasks' own wall times) / tasks, from the JSON report: dispatch,
hashing, the manifest, start-up and the idle tail, all charged to the tasks), the load
average before and after, and checks that all three output trees are byte-identical.

    python tools/bench_batch.py [--assets DIR] [--jobs 2] [--heights 150] [--meshes 50]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchlib import run_child  # noqa: E402

from bumpkit.io.images import write_image  # noqa: E402
from bumpkit.mesh.meshgen import uv_sphere  # noqa: E402

RECIPE = """\
output_root = "out"

[[step]]
name = "normals"
op = "normals"
inputs = ["heights/*.png"]
output = "normals/{stem}_normal.png"
[step.options]
height-range = 8

[[step]]
name = "tangents"
op = "tangents"
inputs = ["meshes/*.obj"]
output = "glb/{stem}.glb"
"""


def generate(folder: Path, n_heights: int, n_meshes: int, size: int = 1024) -> None:
    (folder / "heights").mkdir(parents=True, exist_ok=True)
    (folder / "meshes").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    y, x = np.mgrid[0:size, 0:size].astype(np.float32) / size
    for k in range(n_heights):
        path = folder / "heights" / f"h{k:03d}.png"
        if path.exists():
            continue
        h = np.zeros((size, size), np.float32)
        for _ in range(5):
            fx, fy = rng.integers(1, 12, 2)
            h += np.sin(np.float32(2 * np.pi) * (fx * x + fy * y) + np.float32(rng.uniform(0, 6.28)))
        h += rng.normal(0, 0.05, h.shape).astype(np.float32)
        h = (h - h.min()) / np.ptp(h)
        write_image(path, (h * 65535).astype(np.uint16), force=True)
    positions, normals, uvs, triangles = uv_sphere(112, 224)  # 50,176 triangles
    for k in range(n_meshes):
        path = folder / "meshes" / f"m{k:03d}.obj"
        if path.exists():
            continue
        p = positions * np.float32([1.0, 1.0 + 0.01 * k, 1.0])
        with open(path, "w") as f:
            np.savetxt(f, p, fmt="v %.6f %.6f %.6f")
            np.savetxt(f, uvs, fmt="vt %.6f %.6f")
            np.savetxt(f, normals, fmt="vn %.6f %.6f %.6f")
            t = triangles + 1
            np.savetxt(f, np.repeat(t, 3, axis=1), fmt="f %d/%d/%d %d/%d/%d %d/%d/%d")
    (folder / "recipe.toml").write_text(RECIPE)


def tree(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and not p.name.startswith(".")}


def loadavg() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--assets", type=Path, default=Path(tempfile.gettempdir()) / "bumpkit-bench-batch")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--heights", type=int, default=150)
    ap.add_argument("--meshes", type=int, default=50)
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()

    lib = args.assets
    t = time.perf_counter()
    generate(lib, args.heights, args.meshes)
    print(f"assets: {args.heights} height maps 1024^2 16-bit + {args.meshes} meshes of 50,176 triangles in {lib} "
          f"({time.perf_counter() - t:.1f} s to make or find)")
    heights = sorted((lib / "heights").glob("*.png"))[: args.heights]
    meshes = sorted((lib / "meshes").glob("*.obj"))[: args.meshes]
    n = len(heights) + len(meshes)
    print(f"machine: {os.cpu_count()} CPUs; load average before: {loadavg()}")
    bk = [sys.executable, "-m", "bumpkit"]
    work = Path(tempfile.mkdtemp(prefix="bench_batch_"))
    try:
        # 1. the loop of single CLI calls
        loop = work / "loop"
        (loop / "normals").mkdir(parents=True)
        (loop / "glb").mkdir(parents=True)
        t = time.perf_counter()
        for h in heights:
            r = run_child([*bk, "normals", h, "--height-range", "8", "-o", loop / "normals" / f"{h.stem}_normal.png"])
            assert r.returncode == 0, r.stderr_tail
        for m in meshes:
            r = run_child([*bk, "tangents", m, "-o", loop / "glb" / f"{m.stem}.glb"])
            assert r.returncode == 0, r.stderr_tail
        t_loop = time.perf_counter() - t
        print(f"sequential loop of {n} CLI calls:        {t_loop:7.2f} s")

        # 2. the local pool
        pool, report = work / "pool", work / "pool.json"
        r = run_child([*bk, "batch", lib / "recipe.toml", "-j", args.jobs, "--output-root", pool, "--report", report])
        assert r.returncode == 0, r.stderr_tail
        t_pool = r.wall
        data = json.loads(report.read_text())
        task_s = sum(task["wall_s"] for task in data["tasks"])
        overhead_ms = (t_pool * args.jobs - task_s) / n * 1000
        print(f"bumpkit batch -j {args.jobs} (local pool):       {t_pool:7.2f} s  = {t_pool / t_loop:.2f}x the loop "
              f"(target <= 0.6x); peak RSS {r.peak_mib:.0f} MiB (coordinator)")
        print(f"  pool overhead per task: {overhead_ms:.1f} ms ((wall x {args.jobs} - {task_s:.2f} s of tasks) / {n}; "
              "target <= 20 ms)")

        # 3. nothing changed
        r = run_child([*bk, "batch", lib / "recipe.toml", "-j", args.jobs, "--output-root", pool])
        assert r.returncode == 0 and "0 done" in r.stderr_tail, r.stderr_tail
        print(f"second run, nothing changed:            {r.wall:7.2f} s  (target <= 2 s)")

        # 4. Dask LocalCluster
        same = tree(pool) == tree(loop)
        if not args.no_dask:
            dask = work / "dask"
            r = run_child([*bk, "batch", lib / "recipe.toml", "--dask-local", "-j", args.jobs, "--output-root", dask])
            assert r.returncode == 0, r.stderr_tail
            print(f"bumpkit batch --dask-local -j {args.jobs}:       {r.wall:7.2f} s  "
                  f"= {r.wall / t_pool:.2f}x the local "
                  "pool (target <= 1.3x)")
            same = same and tree(dask) == tree(pool)
        print(f"outputs byte-identical (loop, pool{'' if args.no_dask else ', dask'}): {same}")
        print(f"load average after: {loadavg()}")
        return 0 if same else 1
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
