"""Benchmark of the texture stage of `bumpkit pack`, figures side by side in one run.

A SIZE^2 smooth fBm normal map (default 4096) packed with its full mip chain (UASTC, no RDO):
wall time (target <= 10 s on a 2-core machine), KTX2 bytes against the same image saved as PNG
with Pillow's defaults (target >= 3x smaller), GPU memory transcoded (8 bpp) against RGBA8, and the
decoded level-0 error (mean, p99 angle) against the source; the same for BC5.

    python tools/bench_pack_textures.py [SIZE]
"""

from __future__ import annotations

import io
import sys
import time

import numpy as np
from PIL import Image

from bumpkit.io.ktx2 import decode_ktx2
from bumpkit.maps.normalmap import height_to_normal
from bumpkit.pack.options import PackOptions
from bumpkit.pack.textures import encode_normal_bc5, encode_normal_chain, normal_levels


def fbm(size, seed=0, slope=2.5):
    rng = np.random.default_rng(seed)
    f = np.fft.fftfreq(size)
    k = np.hypot(*np.meshgrid(f, f))
    k[0, 0] = 1.0
    spectrum = (rng.normal(size=(size, size)) + 1j * rng.normal(size=(size, size))) / k ** slope
    spectrum[0, 0] = 0.0
    h = np.real(np.fft.ifft2(spectrum))
    return ((h - h.min()) / (h.max() - h.min())).astype(np.float32)


def angles(a, b):
    return np.degrees(np.arccos(np.clip(np.einsum("...i,...i->...", a, b), -1, 1)))


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def main(size: int) -> None:
    n = height_to_normal(fbm(size), height_range=20.0, texel_size=1.0, edge="wrap", convention="opengl")
    src = np.clip(np.round((n * 0.5 + 0.5) * 255), 0, 255).astype(np.uint8)
    ref = unit(src.astype(np.float64) / 255 * 2 - 1)
    buf = io.BytesIO()
    t = time.perf_counter()
    Image.fromarray(src).save(buf, "PNG")
    png_s, png = time.perf_counter() - t, len(buf.getvalue())
    options = PackOptions()
    t = time.perf_counter()
    chain, _ = normal_levels(src, options)
    mips_s = time.perf_counter() - t
    print(f"{size}^2 smooth fBm normal map; PNG (Pillow defaults, level 0 only): {png} bytes in {png_s:.1f} s; "
          f"mip chain on unit vectors: {len(chain)} levels in {mips_s:.1f} s")
    print(f"{'codec':8} {'seconds':>8} {'bytes':>10} {'PNG/KTX2':>9} {'GPU bytes':>10} {'RGBA8/GPU':>10} "
          f"{'mean deg':>9} {'p99 deg':>8}")
    for codec in ("uastc", "bc5"):
        t = time.perf_counter()
        packed = encode_normal_chain(chain, options) if codec == "uastc" else encode_normal_bc5(chain)
        seconds = time.perf_counter() - t + mips_s
        d = decode_ktx2(packed.data).astype(np.float64) / 255 * 2 - 1
        if codec == "bc5":
            d = np.dstack([d, np.sqrt(np.clip(1 - (d ** 2).sum(-1), 0, None))])
        a = angles(unit(d[..., :3]), ref)
        print(f"{codec:8} {seconds:8.1f} {len(packed.data):10d} {png / len(packed.data):9.2f} {packed.gpu_bytes:10d} "
              f"{packed.rgba8_bytes / packed.gpu_bytes:10.2f} {a.mean():9.3f} {np.percentile(a, 99):8.3f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 4096)
