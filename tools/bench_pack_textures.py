"""Benchmark of the texture stage of `bumpkit pack`, figures side by side in one run.

1. A SIZE^2 smooth fBm normal map (default 4096) packed with its full mip chain: the mip chain on
   unit vectors, then UASTC at each ``--levels`` level (no RDO) and BC5: wall time (target <= 10 s
   on a 2-core machine), KTX2 bytes against the same image saved as PNG with Pillow's defaults
   (target >= 3x smaller), GPU memory transcoded against RGBA8, decoded level-0 error (mean, p99
   angle) against the source.
2. UASTC with RDO on an RDO_SIZE^2 map (default 1024; RDO is slow): bytes and error per lambda.
3. Each glTF given with ``--pack`` (e.g. DamagedHelmet.glb): the whole ``pack_gltf`` with the
   defaults, wall time and bytes beside the input, texture by texture.

    python tools/bench_pack_textures.py [SIZE] [--levels 0 1] [--rdo-size 1024] [--pack A.glb ...]
"""

from __future__ import annotations

import argparse
import io
import sys
import time
from pathlib import Path

import numpy as np
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from height_helpers import smooth_map  # noqa: E402

from bumpkit.io.ktx2 import decode_ktx2
from bumpkit.pack.options import PackOptions
from bumpkit.pack.pack import pack_gltf
from bumpkit.pack.textures import encode_normal_bc5, encode_normal_chain, normal_levels

RDO_LAMBDAS = (0.5, 1.0, 2.0, 4.0)


def angles(a, b):
    return np.degrees(np.arccos(np.clip(np.einsum("...i,...i->...", a, b), -1, 1)))


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def png_bytes(src) -> tuple[int, float]:
    buf = io.BytesIO()
    t = time.perf_counter()
    Image.fromarray(src).save(buf, "PNG")
    return len(buf.getvalue()), time.perf_counter() - t


def error(packed, ref, bc5=False):
    d = decode_ktx2(packed.data).astype(np.float64) / 255 * 2 - 1
    if bc5:
        d = np.dstack([d, np.sqrt(np.clip(1 - (d ** 2).sum(-1), 0, None))])
    a = angles(unit(d[..., :3]), ref)
    return a.mean(), np.percentile(a, 99)


HEADER = (f"{'codec':16} {'seconds':>8} {'CPU s':>7} {'bytes':>10} {'PNG/KTX2':>9} {'GPU bytes':>10} {'RGBA8/GPU':>10} "
          f"{'mean deg':>9} {'p99 deg':>8}")


def row(name, seconds, cpu, packed, png, err):
    print(f"{name:16} {seconds:8.1f} {cpu:7.1f} {len(packed.data):10d} {png / len(packed.data):9.2f} "
          f"{packed.gpu_bytes:10d} {packed.rgba8_bytes / packed.gpu_bytes:10.2f} {err[0]:9.3f} "
          f"{err[1]:8.3f}", flush=True)


def chain_table(size: int, levels) -> None:
    src = smooth_map(size)
    ref = unit(src.astype(np.float64) / 255 * 2 - 1)
    png, png_s = png_bytes(src)
    t, c = time.perf_counter(), time.process_time()
    chain, _ = normal_levels(src, PackOptions())
    mips_s, mips_c = time.perf_counter() - t, time.process_time() - c
    print(f"{size}^2 smooth fBm normal map; PNG (Pillow defaults, level 0 only): {png} bytes in {png_s:.1f} s; "
          f"mip chain on unit vectors: {len(chain)} levels in {mips_s:.1f} s, {mips_c:.1f} CPU s (included "
          "below; CPU s: all threads, so an idle 2-core machine needs about half of it for the encoders)")
    print(HEADER)
    for level in levels:
        t, c = time.perf_counter(), time.process_time()
        packed = encode_normal_chain(chain, PackOptions(uastc_level=level))
        row(f"uastc level {level}", time.perf_counter() - t + mips_s, time.process_time() - c + mips_c, packed, png,
            error(packed, ref))
    t, c = time.perf_counter(), time.process_time()
    packed = encode_normal_bc5(chain)
    row("bc5 (quicktex)", time.perf_counter() - t + mips_s, time.process_time() - c + mips_c, packed, png,
        error(packed, ref, bc5=True))


def rdo_table(size: int) -> None:
    src = smooth_map(size)
    ref = unit(src.astype(np.float64) / 255 * 2 - 1)
    png, _ = png_bytes(src)
    chain, _ = normal_levels(src, PackOptions())
    print(f"\n{size}^2 smooth fBm normal map, UASTC level 1 with RDO; PNG {png} bytes")
    print(HEADER)
    for lam in (None, *RDO_LAMBDAS):
        t, c = time.perf_counter(), time.process_time()
        packed = encode_normal_chain(chain, PackOptions(uastc_rdo=lam))
        row(f"rdo {lam or 'off'}", time.perf_counter() - t, time.process_time() - c, packed, png, error(packed, ref))


def pack_table(paths) -> None:
    for path in paths:
        t = time.perf_counter()
        result = pack_gltf(path, PackOptions())
        seconds = time.perf_counter() - t
        fig = result.figures
        print(f"\n{path}: pack_gltf with the defaults: {fig['input_bytes']} -> {fig['output_bytes']} bytes "
              f"({fig['input_bytes'] / fig['output_bytes']:.2f}x smaller) in {seconds:.1f} s "
              f"(textures {fig['texture_seconds']:.1f} s, geometry {fig['geometry_seconds']:.1f} s)")
        for t_ in fig["textures"]:
            print(f"  texture {t_['texture']} {t_['role']}: {t_['codec']} {t_['size'][0]}x{t_['size'][1]}, "
                  f"{t_['source_bytes']} -> {t_['bytes']} bytes, GPU {t_['gpu_bytes']} (RGBA8 {t_['rgba8_bytes']}), "
                  f"{t_['seconds']:.1f} s")
        g = fig["geometry"]
        print("  geometry: " + ", ".join(f"{k} {v}" for k, v in g.items() if not isinstance(v, (list, dict))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("size", nargs="?", type=int, default=4096)
    ap.add_argument("--levels", nargs="*", type=int, default=[0, 1])
    ap.add_argument("--rdo-size", type=int, default=1024, help="0: no RDO table")
    ap.add_argument("--pack", nargs="*", default=[], metavar="GLTF")
    args = ap.parse_args()
    chain_table(args.size, args.levels)
    if args.rdo_size:
        rdo_table(args.rdo_size)
    pack_table(args.pack)


if __name__ == "__main__":
    main()
