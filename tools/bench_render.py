"""Render and verification benchmark (figures printed; not a timed test).

1. 1024x1024 render of a ~100k-triangle UV sphere with the SheetMetal002 normal map
   (MSAA 4), against the same render without maps (baseline, same run).
2. 1024x1024 displacement render of Spot with the SheetMetal002 height (tessellated to
   the image's density), against the undisplaced render of Spot.
3. ``bumpkit verify`` on Spot + SheetMetal002 at 1024x1024, 6 views, report written,
   end to end in a fresh process (target <= 10 s), against ``bumpkit render`` of Spot
   at 1024x1024 in a fresh process (the start-up and loading cost both pay).

    python tools/bench_render.py [--repeat N]
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TEX = ROOT / "fixtures/textures/SheetMetal002"
SPOT = ROOT / "fixtures/meshes/spot_triangulated.obj"
SIZE = (1024, 1024)


def timed(fn, repeat):
    fn()  # warm-up: shader compilation
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    from bumpkit.mesh import meshgen
    from bumpkit.io.images import read_image
    from bumpkit.io.meshio import load_mesh
    from bumpkit.render.context import get_context
    from bumpkit.render.materials import Material
    from bumpkit.mesh.model import MeshArrays
    from bumpkit.render.pipeline import render_mesh
    from bumpkit.render.prepare import prepare_primitive
    from bumpkit.mesh.tangents.compute import compute_tangents

    ctx = get_context()
    print(f"renderer: {ctx.info['GL_RENDERER']}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    normal = read_image(TEX / "SheetMetal002_1K-PNG_NormalGL.png")
    height = read_image(TEX / "SheetMetal002_1K-PNG_Displacement.png")

    p, n, uv, t = meshgen.uv_sphere(n_lat=224, n_lon=224)
    r = compute_tangents(p, n, uv, t)
    s = r.source_vertex
    sphere = MeshArrays(p[s], r.triangles, normals=n[s], uvs=uv[s], tangents=r.tangents)
    plain = timed(lambda: render_mesh(sphere, Material(), size=SIZE, msaa=4), args.repeat)
    mapped = timed(lambda: render_mesh(sphere, Material(normal_map=normal), size=SIZE, msaa=4), args.repeat)
    print(f"1. normal-mapped sphere, {len(r.triangles):,} triangles, 1024x1024 MSAA 4: "
          f"{mapped:.3f} s (baseline without maps: {plain:.3f} s)")

    prim = load_mesh(SPOT).primitives[0]
    spot, _ = prepare_primitive(prim, Material(), need_tangents=True)
    flat = timed(lambda: render_mesh(spot, Material(), size=SIZE, msaa=4), args.repeat)
    disp = timed(lambda: render_mesh(spot, Material(height_map=height, displace_scale=0.02), size=SIZE, msaa=4),
                 args.repeat)
    disp0 = timed(lambda: render_mesh(spot, Material(height_map=height, displace_scale=0.02), size=SIZE, msaa=0),
                  args.repeat)
    print(f"2. displaced Spot ({len(spot.triangles):,} input triangles, 1024^2 height), 1024x1024 MSAA 4: "
          f"{disp:.3f} s, without MSAA: {disp0:.3f} s (baseline undisplaced, MSAA 4: {flat:.3f} s)")

    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ)
        verify_cmd = [sys.executable, "-m", "bumpkit", "verify", str(SPOT), "--height",
                      str(TEX / "SheetMetal002_1K-PNG_Displacement.png"), "--size", "1024", "--views", "6",
                      "-o", str(Path(tmp) / "report"), "-f"]
        render_cmd = [sys.executable, "-m", "bumpkit", "render", str(SPOT), "--size", "1024",
                      "-o", str(Path(tmp) / "spot.png"), "-f"]

        def run(cmd):
            subprocess.run(cmd, check=False, env=env, capture_output=True)

        base = timed(lambda: run(render_cmd), args.repeat)
        ver = timed(lambda: run(verify_cmd), args.repeat)
        last = subprocess.run(verify_cmd, env=env, capture_output=True, text=True).stderr.strip().splitlines()[-1]
    print(f"3. bumpkit verify Spot + SheetMetal002, 6 views at 1024x1024, end to end: {ver:.2f} s "
          f"(target <= 10 s; baseline `bumpkit render` of Spot at 1024x1024: {base:.2f} s)")
    print(f"   {last}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
