"""``bumpkit height``: a normal map integrated back to a height map.

Thin layer: read -> :func:`bumpkit.maps.integrate.normal_to_height` -> write -> one summary line.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..errors import InputError
from ..conventions import CONVENTIONS, DEFAULT_CONVENTION
from ..maps.normalmap import DEFAULT_KERNEL, KERNELS
from .argtypes import add_max_pixels
from .imagecommon import describe_image, output_paths
from ..io.images import read_image, write_image
from ..io.outputs import check_output
from ..maps.integrate import normal_to_height
from ..maps.normalmap import decode_normals


def register(subparsers) -> None:
    fmt = argparse.ArgumentDefaultsHelpFormatter
    q = subparsers.add_parser(
        "height", help="normal map -> height map (integration)",
        formatter_class=fmt,
        description=(
            "Integrate a normal map back to a height map: FFT least squares for tileable maps "
            "(--method fft), or a least-squares solve with free edges (--method lsq). The 16-bit "
            "PNG output spans the height's min..max; the summary gives that span in texels so "
            "`bumpkit normals --height-range SPAN` rebuilds the normals. --bits 32 writes the "
            "height in texel units to EXR. Output: NAME_height.png (NAME_normal.png -> NAME_height.png)."))
    q.add_argument("input", metavar="NORMALMAP", help="normal map (8/16-bit PNG, TIFF, EXR)")
    q.add_argument("-o", "--output", metavar="OUT", default=None,
                   help="output file or existing directory (default: beside the input)")
    q.add_argument("--convention", choices=CONVENTIONS, default=DEFAULT_CONVENTION,
                   help="green channel convention of the input")
    q.add_argument("--method", choices=("fft", "lsq"), default="fft",
                   help="fft: periodic (tileable) least squares; lsq: free edges")
    q.add_argument("--kernel", choices=KERNELS, default=DEFAULT_KERNEL,
                   help="the kernel the map was made with (fft inverts it exactly)")
    q.add_argument("--bits", type=int, choices=(16, 32), default=16,
                   help="16-bit PNG (normalised) or 32-bit EXR (texel units)")
    add_max_pixels(q)
    q.add_argument("-f", "--force", action="store_true", help="overwrite an existing output (default: off)")
    q.set_defaults(func=run_height)


def run_height(args) -> int:
    import numpy as np


    t0 = time.perf_counter()
    src = Path(args.input)
    (dst,) = output_paths([args.input], args.output, "_height", ".png" if args.bits == 16 else ".exr",
                                 args.bits)
    check_output(dst, force=args.force, inputs=[src])
    image = read_image(src, max_pixels=args.max_pixels)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise InputError(f"{src}: a normal map needs 3 or 4 channels, "
                         f"this image is {describe_image(image.shape, image.dtype)}")
    normals = decode_normals(image)
    del image
    height = normal_to_height(normals, convention=args.convention, method=args.method, kernel=args.kernel)
    del normals
    lo, hi = float(height.min()), float(height.max())
    span = hi - lo
    if args.bits == 16:
        scale = 65535.0 / span if span > 0 else 0.0
        out = np.floor((height - lo) * scale + 0.5).clip(0, 65535).astype(np.uint16)
    else:
        out = height.astype(np.float32)
    write_image(dst, out, force=args.force, inputs=[src])
    print(f"{src} -> {dst}: {height.shape[1]}x{height.shape[0]}, {args.method}, height span "
          f"{span:.4g} texels (rebuild with --height-range {span:.6g}), {time.perf_counter() - t0:.2f} s",
          file=sys.stderr)
    return 0
