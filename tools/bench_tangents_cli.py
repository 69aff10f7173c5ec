#!/usr/bin/env python3
"""Benchmark ``bumpkit tangents`` end to end against ``gltf-transform tangents``, same run.

Generates a ~1,000,000-triangle height field with UVs and normals, writes it as
OBJ (bumpkit's input) and as GLB (glTF-Transform's input), then times, as child
processes:

* ``bumpkit tangents mesh.obj -o out.glb``  (parse OBJ, normals, MikkTSpace, weld, write GLB)
* ``bumpkit tangents mesh.glb -o out.glb``  (the same from the GLB, for reference)
* ``gltf-transform tangents in.glb out.glb`` (npm @gltf-transform/cli: unweld, MikkTSpace WASM, weld)

and reports wall time, CPU time and the child's peak RSS (GNU time, see benchlib). Targets:
bumpkit <= 0.2x glTF-Transform's wall time, peak RSS <= 1.5 GiB. An untimed
bumpkit warm-up run first (it also fills the page cache); then the tools run
alternately (so load changes on a shared machine hit both) and medians are
compared.

Both outputs are checked with the Khronos validator and compared corner by
corner (angle between tangents, equal w).

Usage: python tools/bench_tangents_cli.py [--cells 707] [--runs 3] [--workdir DIR]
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

from benchlib import run_child

ROOT = Path(__file__).resolve().parent.parent
NODE = ROOT / "tools" / "node"
GLTF_TRANSFORM = NODE / "node_modules" / ".bin" / "gltf-transform"
TARGET_RATIO = 0.2
TARGET_RSS = 1.5 * 2 ** 30


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cells", type=int, default=707, help="grid cells per side (707 -> 999,698 triangles)")
    ap.add_argument("--runs", type=int, default=3, help="timed runs of each tool, alternating")
    ap.add_argument("--workdir", type=Path, help="keep the generated files here")
    args = ap.parse_args()

    sys.path.insert(0, str(ROOT))
    from bumpkit.mesh import meshgen
    from bumpkit.io.gltf_write import write_glb
    from bumpkit.mesh.model import Primitive
    from bumpkit.io.meshio import load_mesh
    from bumpkit.io.obj import write_obj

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
    if not GLTF_TRANSFORM.exists():
        print(f"{GLTF_TRANSFORM} missing: run `npm ci --prefix tools/node`")
        return 1
    gt = [str(GLTF_TRANSFORM), "tangents", str(glb), str(work / "gltf_transform.glb")]
    # warm-up: the input files come from the page cache in every timed run
    run = run_child(bumpkit)
    if run.returncode != 0:
        print(f"bumpkit failed ({run.returncode}): {run.stderr_tail}")
        return 1
    print(f"bumpkit warm-up run: {run.wall:.2f} s")
    # alternate the two tools so a change in machine load hits both alike
    bumpkit_glb = [sys.executable, "-m", "bumpkit", "tangents", str(glb), "-o", str(work / "bumpkit_from_glb.glb"),
                   "-f"]
    ours, theirs, ours_glb = [], [], []
    for i in range(args.runs):
        for name, cmd, store in (("bumpkit tangents (OBJ)", bumpkit, ours),
                                 ("gltf-transform tangents", gt, theirs),
                                 ("bumpkit tangents (GLB)", bumpkit_glb, ours_glb)):
            run = run_child(cmd)
            if run.returncode != 0:
                print(f"{name} failed ({run.returncode}): {run.stderr_tail}")
                return 1
            store.append((run.wall, run.peak_mib * 2**20))
            print(f"run {i + 1} {name:24s} {run.wall:6.2f} s wall, {run.cpu:6.2f} s CPU, "
                  f"peak RSS {run.peak_mib:5.0f} MiB")
    med_ours = float(np.median([w for w, _ in ours]))
    med_theirs = float(np.median([w for w, _ in theirs]))
    ratio = med_ours / med_theirs
    best_ratio = min(w for w, _ in ours) / min(w for w, _ in theirs)
    peak = max(r for _, r in ours)
    print(f"median wall: bumpkit {med_ours:.2f} s (same mesh as GLB input: "
          f"{float(np.median([w for w, _ in ours_glb])):.2f} s), gltf-transform {med_theirs:.2f} s "
          f"(load average now {os.getloadavg()[0]:.2f})")
    print(f"ratio bumpkit / gltf-transform: median {ratio:.3f}, best/best {best_ratio:.3f} "
          f"(target <= {TARGET_RATIO}) {'PASS' if ratio <= TARGET_RATIO else 'FAIL'}")
    print(f"bumpkit peak RSS {peak / 2**30:.2f} GiB (target <= 1.5 GiB) {'PASS' if peak <= TARGET_RSS else 'FAIL'}; "
          f"gltf-transform {max(r for _, r in theirs) / 2**30:.2f} GiB")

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
