"""Benchmark: high-poly -> low-poly bake, bumpkit beside Blender's Cycles CPU bake, same run.

The workload: a ~10k-triangle UV sphere (low) and a >= 1M-triangle sphere displaced by a
smooth relief (high), a 2048^2 tangent-space normal map (+ height for bumpkit) at 4 samples
per texel. Figures, all on this machine in this run:

- bumpkit's library bake (``bake_maps``, arrays in, maps out): wall time, samples/s and
  Embree rays/s;
- the ``bumpkit bake`` CLI in a child process (mesh files in, PNGs out): wall and peak RSS;
- Blender's Cycles CPU bake of the same normal map (``bpy`` wheel, run with the Python given
  by ``--blender-python``; tools-only): the bake operator's wall, excluding the ``bpy``
  import and scene setup; and the mean angle between the two maps where both cover;
- with ``--full-set``: the full map set (normal, AO at 32 rays, curvature, thickness,
  position, ID) through the library and the CLI (wall and peak RSS), beside Blender baking
  the maps of it that Cycles has (normal, AO at 32 samples, position) on the same meshes.

Usage::

    python tools/bench_bake.py [--size 2048] [--samples 4] [--blender-python tools/.bpyvenv/bin/python]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchlib import compile_bytecode, run_child  # noqa: E402

HERE = Path(__file__).resolve().parent


def relief(d):
    x, y, z = d[:, 0], d[:, 1], d[:, 2]
    return 0.02 * (np.sin(9 * x) * np.cos(7 * y) + 0.5 * np.sin(11 * z))


def make_meshes(low_lat: int, high_lat: int):
    from bumpkit.mesh.geometry import vertex_normals
    from bumpkit.mesh.meshgen import uv_sphere

    lp, ln, luv, lt = uv_sphere(low_lat, 2 * low_lat)
    hp, _, _, ht = uv_sphere(high_lat, 2 * high_lat)
    d = hp.astype(np.float64)
    hp = (d * (1.0 + relief(d))[:, None]).astype(np.float32)
    hn = vertex_normals(hp, ht)
    return (lp, lt, luv, ln), (hp, ht, hn)


def angles(a, b):
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip((a * b).sum(-1), -1, 1)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=2048)
    ap.add_argument("--samples", type=int, default=4)
    ap.add_argument("--low-lat", type=int, default=50, help="low-poly sphere: latitude bands (x2 longitude)")
    ap.add_argument("--high-lat", type=int, default=510, help="high-poly sphere: latitude bands (x2 longitude)")
    ap.add_argument("--blender-python", default=str(HERE / ".bpyvenv" / "bin" / "python"))
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--full-set", action="store_true", help="also bake the full map set (library and CLI)")
    args = ap.parse_args()

    import bumpkit
    from bumpkit.bake.highpoly import BakeOptions, bake_maps
    from bumpkit.io.obj import write_obj
    from bumpkit.mesh.model import Primitive

    low, high = make_meshes(args.low_lat, args.high_lat)
    low_prim = Primitive(positions=low[0], triangles=low[1], uvs=low[2], normals=low[3], name="low")
    high_prim = Primitive(positions=high[0], triangles=high[1], normals=high[2], name="high")
    print(f"machine: {os.cpu_count()} CPUs; low {low_prim.n_triangles} triangles, high {high_prim.n_triangles} "
          f"triangles; {args.size}^2, {args.samples} samples, {args.threads} threads")
    front = back = 0.1
    opts = BakeOptions(maps=("normal", "height"), size=args.size, samples=args.samples, ray_front=front,
                       ray_back=back, padding=16)

    t = time.perf_counter()
    result = bake_maps(low_prim, high_prim, opts, threads=args.threads)
    wall = time.perf_counter() - t
    print(f"bumpkit bake_maps: {wall:.2f} s; {result.rays / 1e6:.2f} M samples ({result.rays / wall / 1e6:.2f} M/s), "
          f"{result.traced_rays / 1e6:.2f} M Embree rays ({result.traced_rays / wall / 1e6:.2f} Mrays/s); "
          f"{result.missed_texels} texels missed; height range {result.height_range[0]:.4f} .. "
          f"{result.height_range[1]:.4f}")

    full_maps = ("normal", "ao", "curvature", "thickness", "position", "id")
    if args.full_set:
        full = dataclasses.replace(opts, maps=full_maps, ao_rays=32)
        t = time.perf_counter()
        r = bake_maps(low_prim, high_prim, full, threads=args.threads)
        full_wall = time.perf_counter() - t
        print(f"bumpkit bake_maps, full set ({', '.join(full_maps)}; AO {full.ao_rays} rays): {full_wall:.2f} s; "
              f"{r.traced_rays / 1e6:.2f} M Embree rays ({r.traced_rays / full_wall / 1e6:.2f} Mrays/s)")

    compile_bytecode(bumpkit)  # the CLI child starts as an installed bumpkit does
    with tempfile.TemporaryDirectory(prefix="bench_bake_") as tmp:
        tmp = Path(tmp)
        write_obj(tmp / "low.obj", [low_prim])
        write_obj(tmp / "high.obj", [high_prim])
        env = {**os.environ, "BUMPKIT_THREADS": str(args.threads)}
        if args.full_set:
            cli = run_child([sys.executable, "-m", "bumpkit", "bake", tmp / "low.obj", "--high", tmp / "high.obj",
                             "--maps", ",".join(full_maps), "--ao-rays", 32, "--size", args.size,
                             "--samples", args.samples, "--ray-front", front, "--ray-back", back,
                             "-o", tmp / "full"], env=env)
            if cli.returncode != 0:
                print(f"bumpkit CLI failed: {cli.stderr_tail}")
                return 1
            print(f"bumpkit bake CLI, full set (OBJ in, PNGs out): {cli.wall:.2f} s wall, "
                  f"peak RSS {cli.peak_mib:.0f} MiB")
            full_cli_wall = cli.wall
        cli = run_child([sys.executable, "-m", "bumpkit", "bake", tmp / "low.obj", "--high", tmp / "high.obj",
                         "--maps", "normal,height", "--size", args.size, "--samples", args.samples,
                         "--ray-front", front, "--ray-back", back, "--bits", 16, "-o", tmp / "maps"], env=env)
        if cli.returncode != 0:
            print(f"bumpkit CLI failed: {cli.stderr_tail}")
            return 1
        print(f"bumpkit bake CLI (OBJ in, 16-bit PNGs out): {cli.wall:.2f} s wall, peak RSS {cli.peak_mib:.0f} MiB")

        blender = Path(args.blender_python)
        if not blender.exists():
            print(f"Blender: not run ({blender} missing; create it with `python -m venv tools/.bpyvenv && "
                  "tools/.bpyvenv/bin/pip install bpy`)")
            return 0
        np.savez(tmp / "meshes.npz", low_positions=low[0], low_triangles=low[1], low_uvs=low[2],
                 low_normals=low[3], high_positions=high[0], high_triangles=high[1], high_normals=high[2])
        cmd = [str(blender), str(HERE / "bench_bake_blender.py"), str(tmp / "meshes.npz"), str(tmp / "blender.npy"),
               str(args.size), str(args.samples), str(front), str(front + back), "16", str(args.threads)]
        t = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        blender_total = time.perf_counter() - t
        if proc.returncode != 0:
            print(f"Blender bake failed (exit {proc.returncode}): {proc.stderr[-800:]}")
            return 1
        info = json.loads(proc.stdout.strip().splitlines()[-1])
        theirs = np.load(tmp / "blender.npy") * 2.0 - 1.0
        ours = result.normal.astype(np.float64)
        both = result.baked & (np.abs(theirs).sum(-1) > 0.1)
        diff = angles(ours[both], theirs[both])
        print(f"Blender {info['version']} Cycles CPU bake: {info['bake_s']:.2f} s (bake operator; bpy import "
              f"{info['import_s']:.2f} s and scene setup {info['setup_s']:.2f} s excluded; whole child "
              f"{blender_total:.1f} s)")
        print(f"bumpkit / Blender wall: {wall / info['bake_s']:.3f} (library), "
              f"{cli.wall / info['bake_s']:.3f} (CLI incl. OBJ parsing and PNG writing)")
        print(f"maps agree: mean {diff.mean():.3f} deg, p95 {np.percentile(diff, 95):.3f} deg, "
              f"p99 {np.percentile(diff, 99):.3f} deg over {both.sum()} texels both cover")
        if args.full_set:
            proc = subprocess.run(cmd + ["NORMAL,AO,POSITION", "32"], capture_output=True, text=True)
            if proc.returncode != 0:
                print(f"Blender full-set bake failed (exit {proc.returncode}): {proc.stderr[-800:]}")
                return 1
            info = json.loads(proc.stdout.strip().splitlines()[-1])
            parts = ", ".join(f"{k} {v:.2f} s" for k, v in info["bake_by_type"].items())
            print(f"Blender full set it has (normal, AO 32 samples, position): {info['bake_s']:.2f} s ({parts})")
            print(f"bumpkit full set / Blender's: {full_wall / info['bake_s']:.3f} (library), "
                  f"{full_cli_wall / info['bake_s']:.3f} (CLI)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
