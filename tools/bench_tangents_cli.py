#!/usr/bin/env python3
"""Benchmark ``bumpkit tangents`` end to end against ``gltf-transform tangents``, same run.

Generates a ~1,000,000-triangle height field with UVs and normals, writes it as
OBJ (bumpkit's input) and as GLB (glTF-Transform's input), then times, as child
processes:

* ``bumpkit tangents mesh.obj -o out.glb``  (parse OBJ, normals, MikkTSpace, weld, write GLB)
* ``gltf-transform tangents in.glb out.glb`` (npm @gltf-transform/cli: unweld, MikkTSpace WASM, weld)

and reports wall time and the child's peak RSS (``wait4`` rusage). Targets:
bumpkit <= 0.2x glTF-Transform's wall time, peak RSS <= 1.5 GiB. The first
bumpkit run may include numba compilation if the on-disk cache is cold; it is
reported separately and the best of the remaining runs is compared.

Both outputs are checked with the Khronos validator and compared corner by
corner (angle between tangents, equal w).

Usage: python tools/bench_tangents_cli.py [--cells 707] [--runs 2] [--workdir DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
NODE = ROOT / "tools" / "node"
GLTF_TRANSFORM = NODE / "node_modules" / ".bin" / "gltf-transform"
TARGET_RATIO = 0.2
TARGET_RSS = 1.5 * 2 ** 30


def timed(cmd: list[str]) -> tuple[float, int, int, str]:
    """Run ``cmd``; return (wall seconds, peak RSS bytes of the child, exit status, stderr tail)."""
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    # wait4 gives this child's own rusage (ru_maxrss in KiB on Linux)
    out_err = []
    import threading

    def drain(stream):
        out_err.append(stream.read().decode(errors="replace"))

    threads = [threading.Thread(target=drain, args=(s,)) for s in (proc.stdout, proc.stderr)]
    for t in threads:
        t.start()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    for t in threads:
        t.join()
    proc.returncode = os.waitstatus_to_exitcode(status)
    return wall, usage.ru_maxrss * 1024, proc.returncode, "".join(out_err)[-600:]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cells", type=int, default=707, help="grid cells per side (707 -> 999,698 triangles)")
    ap.add_argument("--runs", type=int, default=2, help="bumpkit runs (the first may compile)")
    ap.add_argument("--workdir", type=Path, help="keep the generated files here")
    args = ap.parse_args()

    sys.path.insert(0, str(ROOT))
    from bumpkit import meshgen
    from bumpkit.gltf import write_glb
    from bumpkit.meshio import Primitive, load_mesh
    from bumpkit.objio import write_obj

    work = args.workdir or Path(tempfile.mkdtemp(prefix="bench_tangents_cli_"))
    work.mkdir(parents=True, exist_ok=True)
    obj, glb = work / "mesh.obj", work / "mesh.glb"
    p, n, uv, t = meshgen.height_field(args.cells, args.cells)
    prim = Primitive(positions=p, triangles=t, normals=n, uvs=uv, name="bench")
    t0 = time.perf_counter()
    write_obj(obj, [prim], force=True)
    write_glb(glb, [prim], force=True)
    print(f"mesh: {len(p):,} vertices, {len(t):,} triangles; OBJ {obj.stat().st_size / 2**20:.0f} MiB, "
          f"GLB {glb.stat().st_size / 2**20:.0f} MiB (generated in {time.perf_counter() - t0:.1f} s)")
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start")

    bumpkit = [sys.executable, "-m", "bumpkit", "tangents", str(obj), "-o", str(work / "bumpkit.glb"), "-f"]
    runs = []
    for i in range(args.runs):
        wall, rss, rc, tail = timed(bumpkit)
        if rc != 0:
            print(f"bumpkit failed ({rc}): {tail}")
            return 1
        runs.append((wall, rss))
        print(f"bumpkit tangents run {i + 1}: {wall:6.2f} s wall, peak RSS {rss / 2**20:7.0f} MiB"
              f"{'  (may include numba compilation)' if i == 0 else ''}")
    if not GLTF_TRANSFORM.exists():
        print(f"{GLTF_TRANSFORM} missing: run `npm ci --prefix tools/node`")
        return 1
    gt_wall, gt_rss, rc, tail = timed([str(GLTF_TRANSFORM), "tangents", str(glb), str(work / "gltf_transform.glb")])
    if rc != 0:
        print(f"gltf-transform failed ({rc}): {tail}")
        return 1
    print(f"gltf-transform tangents:  {gt_wall:6.2f} s wall, peak RSS {gt_rss / 2**20:7.0f} MiB")

    best_wall, best_rss = min(runs[1:] or runs)
    ratio = best_wall / gt_wall
    peak = max(r for _, r in runs)
    print(f"ratio bumpkit / gltf-transform: {ratio:.3f} (target <= {TARGET_RATIO}) "
          f"{'PASS' if ratio <= TARGET_RATIO else 'FAIL'}")
    print(f"bumpkit peak RSS {peak / 2**30:.2f} GiB (target <= 1.5 GiB) {'PASS' if peak <= TARGET_RSS else 'FAIL'}")

    # validity and agreement of the two outputs
    if shutil.which("node"):
        proc = subprocess.run(["node", str(NODE / "validate.mjs"), str(work / "bumpkit.glb"),
                               str(work / "gltf_transform.glb")], capture_output=True, text=True, cwd=NODE)
        for r in json.loads(proc.stdout):
            print(f"validator {Path(r['path']).name}: {r['numErrors']} errors, {r['numWarnings']} warnings, "
                  f"{r['numInfos']} infos")
    (a,), (b,) = load_mesh(work / "bumpkit.glb").primitives, load_mesh(work / "gltf_transform.glb").primitives
    if np.array_equal(a.positions[a.triangles], b.positions[b.triangles]):
        ta, tb = a.tangents[a.triangles], b.tangents[b.triangles]
        cos = np.clip(np.sum(ta[..., :3] * tb[..., :3], axis=-1), -1, 1)
        ang = np.degrees(np.arccos(cos))
        print(f"tangents vs gltf-transform per corner: max {ang.max():.4f} deg, mean {ang.mean():.5f} deg, "
              f"w equal on {np.mean(ta[..., 3] == tb[..., 3]) * 100:.3f}% of corners; "
              f"vertices {a.n_vertices:,} vs {b.n_vertices:,}")
    else:
        print("outputs have different triangle order; tangents not compared")
    if not args.workdir:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
