"""Benchmark the course's 3x3 filters: bumpkit.maps.filters (CPU) and bumpkit.render.post (GPU)
against a plain-numpy baseline (nine shifted copies, summed), measured in the same run.

    python tools/bench_filters.py [--size 2048] [--repeat 3]

Prints megapixels per second for each op on an RGB8 image. On a machine without a GPU
the GPU column is Mesa llvmpipe (the CPU again), with upload and read-back included.
"""

from __future__ import annotations

import argparse

import numpy as np

from benchlib import best_of


def numpy_baseline(img: np.ndarray, op: str) -> np.ndarray:
    """The textbook numpy version: pad, take the nine shifted views, combine."""
    from bumpkit.maps.filters import GRADIENT_KERNELS, KERNELS

    f = img.astype(np.float32) / 255.0
    p = np.pad(f, ((1, 1), (1, 1), (0, 0)), mode="wrap")
    h, w = f.shape[:2]
    views = [[p[dy:dy + h, dx:dx + w] for dx in range(3)] for dy in range(3)]
    if op in ("dilate", "erode"):
        out = views[0][0].copy()
        for row in views:
            for v in row:
                np.maximum(out, v, out=out) if op == "dilate" else np.minimum(out, v, out=out)
    elif op in KERNELS:
        out = sum(KERNELS[op][dy, dx] * views[dy][dx] for dy in range(3) for dx in range(3))
    else:
        kx, ky = GRADIENT_KERNELS[op]
        gx = sum(kx[dy, dx] * views[dy][dx] for dy in range(3) for dx in range(3))
        gy = sum(ky[dy, dx] * views[dy][dx] for dy in range(3) for dx in range(3))
        out = np.sqrt(gx * gx + gy * gy)
    return np.rint(np.clip(out, 0, 1) * 255).astype(np.uint8)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--size", type=int, default=2048)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-gpu", action="store_true")
    args = parser.parse_args()

    from bumpkit.maps.filters import FILTER_OPS, apply_filters

    img = np.random.default_rng(0).integers(0, 256, (args.size, args.size, 3), dtype=np.uint8)
    mpx = args.size * args.size / 1e6
    post = ctx = None
    if not args.no_gpu:
        from bumpkit.render.context import get_context
        from bumpkit.render.post import post_process_image as post

        ctx = get_context()
        renderer = ctx.info.get("GL_RENDERER", "?")
        post(img[:8, :8], "blur", ctx=ctx)  # compile outside the timing
    print(f"{args.size}x{args.size} RGB8, best of {args.repeat}; Mpx/s (higher is better)")
    if ctx is not None:
        print(f"GPU: {renderer}")
    print(f"{'op':10s} {'numpy baseline':>15s} {'bumpkit CPU':>12s} {'bumpkit GPU':>12s}")
    for op in FILTER_OPS:
        base = best_of(lambda: numpy_baseline(img, op), args.repeat)
        cpu = best_of(lambda: apply_filters(img, op), args.repeat)
        gpu = best_of(lambda: post(img, op, edge="wrap", ctx=ctx), args.repeat) if post else float("nan")
        print(f"{op:10s} {mpx / base:15.1f} {mpx / cpu:12.1f} {mpx / gpu:12.1f}")


if __name__ == "__main__":
    main()
