"""Time the bake rasteriser on triangles piled into one texel, beside a benign atlas.

``pile``: LOW is ``--triangles`` tiny triangles all inside one texel of a ``--size`` map,
HIGH a plane just above it; the bake traces ``--samples`` rays per covered texel. Before the rasteriser
binned triangles by row band, each band tested every triangle for every sample: the cost
was triangles x bands x samples (1e6 triangles at --size 8192 --samples 16: 124 s); now it is
covered texels x samples plus triangles. ``one``: the same bake of one such triangle.

Measured on a loaded 2-core machine, the defaults (1e6 triangles, 8192, 16 samples): before,
one triangle 33.3 s and the pile 407.7 s; after, 30.1 s and 66.7 s (the rest of the pile's time
is the bake's preparation of 1e6 triangles in Python). At --triangles 300000 --size 1024
--samples 64: 34.7 s before (28.2 s of it in the C), 3.5 s after (1.1 s).

    python tools/bench_raster.py [--triangles 1000000] [--size 8192] [--samples 16] [--repeat 1]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from bumpkit.bake.highpoly import BakeOptions, bake_maps  # noqa: E402
from bumpkit.mesh.model import Primitive  # noqa: E402


def piled_low(triangles: int, size: int, seed: int = 0) -> Primitive:
    """``triangles`` random triangles inside texel (size // 2, size // 2), positions = UVs (z = 0)."""
    rng = np.random.default_rng(seed)
    centre = (size // 2 + 0.5) / size
    uv = (centre + rng.uniform(-0.45, 0.45, (3 * triangles, 2)) / size).astype(np.float32)
    pos = np.column_stack([uv, np.zeros(3 * triangles, np.float32)])
    normals = np.tile(np.float32([0, 0, 1]), (len(pos), 1))
    return Primitive(positions=pos, triangles=np.arange(3 * triangles, dtype=np.int32).reshape(-1, 3),
                     normals=normals, uvs=uv)


def plane(z: float = 0.01) -> Primitive:
    p = np.array([[-0.5, -0.5, z], [1.5, -0.5, z], [1.5, 1.5, z], [-0.5, 1.5, z]], np.float32)
    return Primitive(positions=p, triangles=np.array([[0, 1, 2], [0, 2, 3]], np.int32))


def bake_seconds(low: Primitive, size: int, samples: int, repeat: int) -> float:
    opts = BakeOptions(maps=("normal",), size=size, samples=samples, ray_front=0.1, ray_back=0.1, padding=0,
                       tangents="lengyel")
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        bake_maps(low, plane(), opts)
        best = min(best, time.perf_counter() - t0)
    return best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--triangles", type=int, default=1_000_000)
    ap.add_argument("--size", type=int, default=8192)
    ap.add_argument("--samples", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args(argv)
    one = bake_seconds(piled_low(1, args.size), args.size, args.samples, args.repeat)
    pile = bake_seconds(piled_low(args.triangles, args.size), args.size, args.samples, args.repeat)
    print(f"size {args.size}, samples {args.samples}: one triangle {one:.2f} s; "
          f"{args.triangles} triangles in one texel {pile:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
