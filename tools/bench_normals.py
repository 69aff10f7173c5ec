#!/usr/bin/env python3
"""Benchmark height -> normal maps: in-process throughput, CLI wall time, peak memory.

Every figure is printed beside a baseline measured in the same run:

1. In-process, SIZE^2 float32 height -> encoded 8-bit RGB: bumpkit's fused path
   against plain numpy (central differences with full-size temporaries).
2. CLI end to end, SIZE^2 8-bit PNG -> 8-bit normal PNG: ``bumpkit normals`` against
   GEGL's ``gegl:normal-map`` (GIMP's filter; the reference command, which saves
   16-bit RGBA, and the same graph saving 8-bit), and against a process that only
   decodes the input and encodes the output with bumpkit's own codec.
3. BIG^2 16-bit height -> 16-bit normal PNG: wall time and the child's peak RSS
   (measured by GNU time, /usr/bin/time, around the child alone).

Usage: python tools/bench_normals.py [--size 4096] [--big 8192] [--repeat 3] [--no-gegl] [--no-big]
The machine's load is printed too: on a shared machine figures are noisy.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchlib import best_of, run_child  # noqa: E402  (tools/ is this script's directory)


def band_limited(n: int, seed: int, sigma: float = 4.0) -> np.ndarray:
    """A tileable, noisy-but-smooth height field in [0, 1] (a hard case for PNG)."""
    from scipy import ndimage

    h = ndimage.gaussian_filter(np.random.default_rng(seed).standard_normal((n, n)).astype(np.float32),
                                sigma, mode="wrap")
    h -= h.min()
    h /= h.max()
    return h


def numpy_baseline(h: np.ndarray, scale: float) -> np.ndarray:
    """Plain numpy: central differences, normalise, encode; every step a full-size temporary."""
    gx = (np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1)) * (0.5 * scale)
    gy = (np.roll(h, -1, axis=0) - np.roll(h, 1, axis=0)) * (0.5 * scale)
    n = np.stack([-gx, gy, np.ones_like(h)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return np.floor(n * 127.5 + 128).clip(0, 255).astype(np.uint8)


def best_child(argv, repeat: int, cleanup: Path | None = None, env=None) -> tuple[float, float]:
    walls, rss = [], 0.0
    for _ in range(repeat):
        if cleanup is not None and cleanup.exists():
            cleanup.unlink()
        run = run_child(argv, env)
        if run.returncode != 0:
            print(f"  ! {' '.join(map(str, argv[:3]))}... exited {run.returncode}: "
                  f"{run.stderr_tail.strip()[-300:]}")
        walls.append(run.wall)
        rss = max(rss, run.peak_mib)
    return min(walls), rss


def load() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg()) + f" on {os.cpu_count()} cores"
    except OSError:
        return "unknown"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, default=4096)
    ap.add_argument("--big", type=int, default=8192)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-gegl", action="store_true")
    ap.add_argument("--no-big", action="store_true")
    args = ap.parse_args()

    from bumpkit.io.images import read_image, write_image
    from bumpkit.maps.normalmap import height_to_normal_map

    n = args.size
    print(f"load average at start: {load()}")
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}")

    # ------------------------------------------------------------------ 1. in-process
    h = band_limited(n, 0)
    scale = 30.0
    height_to_normal_map(h[:64, :64], height_range=scale)  # load the compiled kernel
    fused = best_of(lambda: height_to_normal_map(h, height_range=scale), args.repeat)
    ref = height_to_normal_map(h, height_range=scale)
    base = best_of(lambda: numpy_baseline(h, scale), max(1, args.repeat - 1))
    agree = np.abs(numpy_baseline(h, scale).astype(int) - ref).max()
    mpx = n * n / 1e6
    print(f"\n[1] in-process {n}^2 float32 height -> 8-bit RGB (best of {args.repeat})")
    print(f"    bumpkit fused : {fused * 1e3:8.1f} ms  {mpx / fused:8.1f} Mpx/s")
    print(f"    plain numpy   : {base * 1e3:8.1f} ms  {mpx / base:8.1f} Mpx/s   (same output within {agree} code)")
    print(f"    speed-up      : {base / fused:8.1f}x   target >= 100 Mpx/s")

    work = Path(tempfile.mkdtemp(prefix="bench_normals_"))
    try:
        # ------------------------------------------------------------------ 2. CLI
        src = work / "h8.png"
        write_image(src, np.round(h * 255).astype(np.uint8))
        out = work / "h8_normal.png"
        bumpkit = [sys.executable, "-m", "bumpkit", "normals", str(src), "-o", str(out), "-f",
                   "--height-range", "10"]
        first, _ = best_child(bumpkit, 1)  # the first run also reads the input into the page cache
        cli, cli_rss = best_child(bumpkit, args.repeat)
        texels = read_image(out)
        np.save(work / "texels.npy", texels)
        codec = (
            "import sys, time, numpy as np\n"
            "from bumpkit.io.images import read_image, write_image\n"
            f"img = read_image({str(src)!r})\n"
            f"t = np.load({str(work / 'texels.npy')!r})\n"
            f"write_image({str(work / 'codec.png')!r}, t, force=True)\n")
        codec_wall, _ = best_child([sys.executable, "-c", codec], args.repeat)
        t_dec = best_of(lambda: read_image(src), args.repeat)
        t_enc = best_of(lambda: write_image(work / "enc.png", texels, force=True), args.repeat)
        print(f"\n[2] CLI end to end, {n}^2 8-bit PNG -> 8-bit RGB normal PNG (best of {args.repeat}, load {load()})")
        print(f"    bumpkit normals            : {cli:6.2f} s   peak RSS {cli_rss:6.0f} MiB"
              f"   (first run: {first:.2f} s)")
        print(f"    decode + encode only       : {codec_wall:6.2f} s   (same codec, a python process too;"
              f" in-process decode {t_dec:.2f} s + encode {t_enc:.2f} s)")
        print(f"    bumpkit / decode+encode    : {cli / codec_wall:6.2f}x   target <= 1.5x")
        gegl = shutil.which("gegl")
        if args.no_gegl:
            pass
        elif gegl is None:
            print("    gegl not installed (apt-get install gegl): GEGL comparison skipped")
        else:
            g_out = work / "gegl.png"
            ref_cmd = [gegl, str(src), "-o", str(g_out), "--", "gegl:normal-map", "scale=10", "tileable=true"]
            g_ref, g_rss = best_child(ref_cmd, args.repeat, cleanup=g_out)
            g8_out = work / "gegl8.png"
            g8_cmd = [gegl, str(src), "--", "gegl:normal-map", "scale=10", "tileable=true", "gegl:png-save",
                      f"path={g8_out}", "bitdepth=8", "compression=1"]
            g8, _ = best_child(g8_cmd, args.repeat, cleanup=g8_out)
            print(f"    gegl:normal-map (reference): {g_ref:6.2f} s   peak RSS {g_rss:6.0f} MiB"
                  f"   (writes 16-bit RGBA)")
            print(f"    gegl, 8-bit save, level 1  : {g8:6.2f} s")
            print(f"    bumpkit / gegl reference   : {cli / g_ref:6.2f}x   target <= 0.25x"
                  f"   (vs gegl 8-bit: {cli / g8:.2f}x)")

        # ------------------------------------------------------------------ PNG encoder choice
        import io

        import imagecodecs

        from bumpkit.io.png import write_png

        print(f"\n[2b] PNG encoders on this {n}^2 RGB8 normal map (best of {args.repeat})")
        options = [
            ("libpng, zlib 6, adaptive filters (libpng default)", lambda: imagecodecs.png_encode(texels)),
            ("libpng, zlib 1, adaptive filters", lambda: imagecodecs.png_encode(texels, level=1)),
            ("libpng, zlib 1, Average filter", lambda: imagecodecs.png_encode(texels, level=1, filter=64)),
            ("libpng, zlib 1, Huffman only", lambda: imagecodecs.png_encode(texels, level=1, strategy=2)),
        ]
        for lvl in (1, 3, 6):
            options.append((f"bumpkit pngwrite, Paeth + libdeflate {lvl}"
                            + (" (used)" if lvl == 1 else ""),
                            lambda lvl=lvl: write_png(io.BytesIO(), texels, level=lvl)))
        for name, fn in options:
            size = len(fn()) if "libpng" in name else None
            if size is None:
                buf = io.BytesIO()
                write_png(buf, texels, level=int(name.split("libdeflate ")[1][0]))
                size = len(buf.getvalue())
            print(f"    {name:52s}: {best_of(fn, args.repeat):5.2f} s  {size / 1e6:6.1f} MB")

        # ------------------------------------------------------------------ 3. big 16-bit
        if not args.no_big:
            del h, ref, texels
            nb = args.big
            big = work / "h16.png"
            write_image(big, np.round(band_limited(nb, 1) * 65535).astype(np.uint16))
            big_out = work / "h16_normal.png"
            argv = [sys.executable, "-m", "bumpkit", "normals", str(big), "-o", str(big_out), "-f",
                    "--bits", "16", "--height-range", "20"]
            wall, rss = best_child(argv, 1)
            np.save(work / "texels16.npy", read_image(big_out))
            codec = (
                "import numpy as np\n"
                "from bumpkit.io.images import read_image, write_image\n"
                f"img = read_image({str(big)!r})\n"
                f"t = np.load({str(work / 'texels16.npy')!r}, mmap_mode='r')\n"
                f"write_image({str(work / 'codec16.png')!r}, t, force=True)\n")
            c_wall, c_rss = best_child([sys.executable, "-c", codec], 1)
            print(f"\n[3] {nb}^2 16-bit height -> 16-bit RGB normal PNG (load {load()})")
            print(f"    bumpkit normals            : {wall:6.2f} s   peak RSS {rss:6.0f} MiB   target <= 1536 MiB")
            print(f"    decode + encode only       : {c_wall:6.2f} s   peak RSS {c_rss:6.0f} MiB"
                  f"   (the same normal map, memory-mapped from .npy)")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f"\nload average at end: {load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
