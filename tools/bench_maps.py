#!/usr/bin/env python3
"""Benchmark the texture-space toolkit (``bumpkit maps``) against ``bumpkit normals`` and plain numpy/scipy.

Every figure is measured in the same run on the same SIZE^2 input (a tileable band-limited
height field, and its normal map):

1. In-process, each map's library call beside ``height_to_normal_map`` (what ``bumpkit
   normals`` computes: height -> encoded 8-bit normal map), as a ratio (target <= 2x), and
   beside the same operation written the obvious way in numpy/scipy where bumpkit's is a
   different implementation (curvature: np.gradient + scipy Gaussian passes; AO: one
   np.roll per direction and step; the AO target is <= 5 s with 16 directions).
2. CLI end to end on 8-bit PNGs: ``bumpkit normals`` beside ``bumpkit maps --make ...``.

Usage: python tools/bench_maps.py [--size 4096] [--repeat 2] [--no-cli] [--no-baseline]
The machine's load is printed: on a shared machine figures are noisy.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench_normals import band_limited  # noqa: E402  (tools/ is this script's directory)
from benchlib import best_of, run_child  # noqa: E402

HEIGHT_RANGE = 40.0  # texel units: slopes of order 1 on the band-limited field


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg()) + f" on {os.cpu_count()} cores"


def numpy_curvature(n: np.ndarray, scales) -> np.ndarray:
    """The obvious way: np.gradient of nx and ny, then one scipy Gaussian pass per scale."""
    from scipy import ndimage

    div = 0.5 * (np.gradient(n[..., 0], axis=1) - np.gradient(n[..., 1], axis=0))
    return np.mean([div if s == 0 else ndimage.gaussian_filter(div, s, mode="wrap") for s in scales], axis=0)


def numpy_ao(h: np.ndarray, scale: float, directions: int, steps: int, radius: float) -> np.ndarray:
    """The obvious way: the same horizon search, one np.roll of the whole image per sample."""
    from bumpkit.maps.height_ao import horizon_offsets

    off, dist = horizon_offsets(directions, steps, radius)
    ao = np.zeros_like(h)
    for d in range(directions):
        m = np.zeros_like(h)
        for s in range(steps):
            dx, dy = off[d, s]
            t = (np.roll(h, (-dy, -dx), axis=(0, 1)) - h) * (scale / dist[d, s])
            np.maximum(m, t, out=m)
        ao += 1 / (1 + m * m)
    return ao / directions


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, default=4096)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--no-cli", action="store_true")
    ap.add_argument("--no-baseline", action="store_true", help="skip the (slow) plain numpy versions")
    args = ap.parse_args()

    from bumpkit.maps import channels, curvature, detail_blend, height_ao, normal_utils, tileable
    from bumpkit.maps.normalmap import decode_normals, encode_normals, height_to_normal, height_to_normal_map

    n = args.size
    print(f"load average at start: {load()}")
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, {n}^2, best of {args.repeat}")
    h = band_limited(n, 1)
    normals = height_to_normal(h, height_range=HEIGHT_RANGE)
    texels = encode_normals(normals, 8)
    detail = texels[: n // 4, : n // 4].copy()
    height_to_normal_map(h[:64, :64])  # load the compiled kernels
    height_ao.height_ao(h[:64, :64])
    curvature.mean_curvature(normals[:64, :64])

    ref = best_of(lambda: height_to_normal_map(h, height_range=HEIGHT_RANGE), args.repeat)
    print(f"\n[1] in-process, beside height_to_normal_map (bumpkit normals' work): {ref:6.2f} s")
    rows = [
        ("curvature from an 8-bit normal map (4 scales)", lambda: curvature.curvature_map(
            curvature.normal_map_curvature(texels)),
         lambda: numpy_curvature(decode_normals(texels), curvature.DEFAULT_SCALES)),
        ("curvature from height (4 scales)", lambda: curvature.curvature_map(curvature.height_curvature(
            h, height_range=HEIGHT_RANGE)), None),
        ("curvature + cavity + edge from the normal map", lambda: (lambda H: [f(H) for f in (
            curvature.curvature_map, curvature.cavity_map, curvature.edge_mask)])(
                curvature.normal_map_curvature(texels)), None),
        ("AO from height (16 directions, 12 steps)", lambda: height_ao.height_ao(h, height_range=HEIGHT_RANGE),
         lambda: numpy_ao(h, HEIGHT_RANGE, 16, 12, height_ao.DEFAULT_RADIUS_TEXELS)),
        ("blend RNM (detail tiled 4x)", lambda: encode_normals(detail_blend.blend_normals(
            decode_normals(texels), decode_normals(detail), detail_scale=4)), None),
        ("tileable, periodic+smooth (normals)", lambda: tileable.make_tileable(decode_normals(texels),
                                                                               normals=True), None),
        ("flip-green", lambda: normal_utils.flip_green(texels), None),
        ("renormalize + checks", lambda: (normal_utils.normal_checks(texels), normal_utils.renormalize(texels)),
         None),
        ("resize to half", lambda: normal_utils.resize_normals(decode_normals(texels), (n // 2, n // 2)), None),
        ("pack ORM", lambda: channels.pack_orm(h, h, h), None),
    ]
    print(f"    {'map':44s} {'bumpkit':>8s} {'/normals':>9s} {'numpy/scipy':>12s}")
    for name, fn, base in rows:
        t = best_of(fn, args.repeat)
        b = "" if base is None or args.no_baseline else f"{best_of(base, 1):10.2f} s"
        print(f"    {name:44s} {t:6.2f} s {t / ref:8.2f}x {b:>12s}")

    if not args.no_cli:
        from bumpkit.io.images import write_image

        with tempfile.TemporaryDirectory() as tmp:
            work = Path(tmp)
            write_image(work / "h.png", np.floor(h * 255 + 0.5).astype(np.uint8))
            write_image(work / "n.png", texels)
            write_image(work / "d.png", detail)
            exe = [sys.executable, "-m", "bumpkit"]
            print(f"\n[2] CLI end to end, {n}^2 8-bit PNG in, 8-bit PNG out (best of {args.repeat}, load {load()})")

            def wall(argv):
                runs = [run_child(exe + argv + ["-f"]) for _ in range(args.repeat)]
                bad = [r for r in runs if r.returncode != 0]
                if bad:
                    print(f"    ! {' '.join(argv[:3])} exited {bad[0].returncode}: {bad[0].stderr_tail}")
                return min(r.wall for r in runs)

            ref = wall(["normals", str(work / "h.png"), "--height-range", str(HEIGHT_RANGE), "-o",
                        str(work / "out_n.png")])
            print(f"    {'bumpkit normals':44s} {ref:6.2f} s")
            for label, argv in (
                    ("maps --make curvature (height)", ["maps", str(work / "h.png"), "--make", "curvature",
                                                        "--height-range", str(HEIGHT_RANGE)]),
                    ("maps --make curvature (normal map)", ["maps", str(work / "n.png"), "--make", "curvature"]),
                    ("maps --make ao (height)", ["maps", str(work / "h.png"), "--make", "ao",
                                                 "--height-range", str(HEIGHT_RANGE)]),
                    ("maps --make curvature,cavity,edge,ao (height)", ["maps", str(work / "h.png"), "--make",
                                                                       "curvature,cavity,edge,ao", "--height-range",
                                                                       str(HEIGHT_RANGE)])):
                t = wall(argv + ["-o", str(work / "m")])
                print(f"    {label:44s} {t:6.2f} s {t / ref:8.2f}x")
            n_png = str(work / "n.png")
            for label, argv in (
                    ("maps blend (RNM, detail tiled 4x)", ["maps", "blend", n_png, str(work / "d.png"),
                                                          "--detail-scale", "4"]),
                    ("maps tileable (normal map)", ["maps", "tileable", n_png]),
                    ("maps flip-green", ["maps", "flip-green", n_png]),
                    ("maps renormalize", ["maps", "renormalize", n_png]),
                    ("maps resize --size 2048", ["maps", "resize", n_png, "--size", "2048"]),
                    ("maps pack-orm (three 8-bit maps)", ["maps", "pack-orm", *[str(work / "h.png")] * 3])):
                t = wall(argv + ["-o", str(work / "out.png")])
                print(f"    {label:44s} {t:6.2f} s {t / ref:8.2f}x")
    print(f"\nload average at end: {load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
