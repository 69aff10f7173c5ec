"""``bumpkit normals``: height maps -> tangent-space normal maps.

Thin layer: read -> library call -> write -> one summary line per file on stderr.
The heavy modules (the kernels, scipy) are imported inside ``run`` so that
``bumpkit --help`` stays fast.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
import traceback
import warnings
from pathlib import Path

from ..errors import BumpkitError, InputError
from . import error_text
from .argtypes import UsageError, add_max_pixels, nonneg_float, nonzero_float, op_list, percentile_tilt, positive_float
from ..conventions import CONVENTIONS, DEFAULT_CONVENTION
from ..io.images import JPEG_SUFFIXES
from ..maps.normalmap import CHANNELS, DEFAULT_BITS, DEFAULT_CHANNEL, DEFAULT_BLUR, DEFAULT_EDGE, DEFAULT_HEIGHT_RANGE, DEFAULT_KERNEL, DEFAULT_STRENGTH, EDGES, KERNELS
from .imagecommon import PREFILTER_OPS, SUFFIX, describe_image, output_paths, print_warnings
from ..io.images import read_image, write_image
from ..io.mapmeta import record_metadata
from ..io.outputs import check_output
from ..maps.filters import apply_filters
from ..maps.normalmap import (DEFAULT_NORMALIZE_PERCENTILE, DEFAULT_NORMALIZE_TILT_DEG, NormalMapOptions,
                              decode_normals, height_from_image, height_to_normal_map,
                              normalizing_strength)


def register(subparsers) -> None:
    fmt = argparse.ArgumentDefaultsHelpFormatter
    p = subparsers.add_parser(
        "normals", help="height maps -> tangent-space normal maps",
        formatter_class=fmt,
        description=(
            "Build a normal map from each height map. Integer heights span [0, 1] over their "
            "bit depth; the slope is strength * height-range / texel-size per texel, so give "
            "the physical height range and texel (or texture) size for resolution-independent "
            "results. Output: INPUT_normal.png (INPUT_normal.exr with --bits 32) beside the "
            "input, or -o FILE (one input; .png or .tif, and for 8 bits lossless .webp or a lossy "
            ".jpg, written with a warning that measures its error) or -o DIR (any number of inputs). "
            "Normals follow the opengl convention (glTF: green = +Y, towards the top of the "
            "image) unless --convention directx."))
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="height map(s): PNG 8/16-bit, TIFF, EXR, JPEG...")
    p.add_argument("-o", "--output", metavar="OUT", default=None,
                   help="output file (one input) or existing directory (default: beside each input)")
    p.add_argument("--kernel", choices=KERNELS, default=DEFAULT_KERNEL,
                   help="derivative kernel, all with unit gain; spectral = FFT (tileable input)")
    p.add_argument("--height-range", type=nonzero_float, default=DEFAULT_HEIGHT_RANGE, metavar="H",
                   help="world-space height spanned by the full height range (0..max value); not 0")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--texel-size", type=positive_float, default=None, metavar="S",
                      help="world-space size of one texel (default 1 unless --texture-size)")
    size.add_argument("--texture-size", type=positive_float, default=None, metavar="S",
                      help="world-space width of the whole texture, texel size = S / width (default: none)")
    p.add_argument("--strength", type=nonzero_float, default=None, metavar="K",
                   help=f"artist multiplier on the slope; not 0 (default: {DEFAULT_STRENGTH})")
    p.add_argument("--normalize", type=percentile_tilt, nargs="?", const=(DEFAULT_NORMALIZE_PERCENTILE, DEFAULT_NORMALIZE_TILT_DEG), default=None,
                   metavar="P,DEG",
                   help="choose the strength per input so that the P-th percentile of its slopes tilts the "
                        "normal by DEG degrees, and print it: for height maps of unknown units "
                        f"(default without a value: {DEFAULT_NORMALIZE_PERCENTILE:g},{DEFAULT_NORMALIZE_TILT_DEG:g}; "
                        "default: off)")
    p.add_argument("--edge", choices=EDGES, default=DEFAULT_EDGE,
                   help="border handling: wrap (tiling), clamp, reflect (half-sample mirror)")
    p.add_argument("--convention", choices=CONVENTIONS, default=DEFAULT_CONVENTION,
                   help="green channel: opengl (+Y up, glTF/Blender/Unity) or directx (Unreal)")
    p.add_argument("--channel", choices=CHANNELS, default=DEFAULT_CHANNEL,
                   help="height source in RGB(A) images: BT.601 luma or one channel")
    p.add_argument("--invert", action="store_true",
                   help="the input is a depth map, high values are low (default: off)")
    p.add_argument("--blur", type=nonneg_float, default=DEFAULT_BLUR, metavar="SIGMA",
                   help="Gaussian pre-blur sigma in texels; about 1 removes 8-bit stair-steps (default: 0, none)")
    p.add_argument("--prefilter", type=op_list(PREFILTER_OPS, "pre-filter"), default=None, metavar="OP[,OP...]",
                   help=f"3x3 pre-filters on the height, in order: {', '.join(PREFILTER_OPS)} (default: none)")
    p.add_argument("--bits", type=int, choices=(8, 16, 32), default=DEFAULT_BITS,
                   help="8/16-bit RGB PNG or 32-bit float EXR")
    p.add_argument("--alpha", choices=("none", "height"), default="none",
                   help="store the height in the alpha channel")
    add_max_pixels(p)
    p.add_argument("-f", "--force", action="store_true", help="overwrite existing outputs (default: off)")
    p.set_defaults(func=run_normals)


def run_normals(args) -> int:
    if args.normalize is not None and args.strength is not None:
        raise UsageError("--strength", "not allowed with argument --normalize (it chooses the strength)")
    outputs = output_paths(args.inputs, args.output, "_normal", SUFFIX[args.bits], args.bits)
    if args.alpha == "height" and any(out.suffix.lower() in JPEG_SUFFIXES for out in outputs):
        raise UsageError("--alpha", "a JPEG has no alpha channel: write .png, .tif or .webp")
    status = 0
    for src, dst in zip(args.inputs, outputs):
        try:
            _one_normal_map(Path(src), dst, args)
        except BumpkitError as exc:
            if len(args.inputs) == 1:
                raise  # main reports it (with a traceback under -v)
            if getattr(args, "verbose", False):
                traceback.print_exc()
            print(f"bumpkit: error: {error_text(exc)}", file=sys.stderr)
            status = 1
    return status


def _jpeg_error(path: Path, texels) -> str:
    """How far the JPEG's normals are from the exact ones (mean and max, in degrees)."""
    import numpy as np

    exact, stored = decode_normals(texels), decode_normals(read_image(path))
    angle = np.degrees(np.arccos(np.clip(np.sum(exact * stored, axis=-1), -1.0, 1.0)))
    return f"its normals are off by {float(angle.mean()):.2f} deg on average, {float(angle.max()):.1f} at most"


def _one_normal_map(src: Path, dst: Path, args) -> None:
    import numpy as np


    t0 = time.perf_counter()
    check_output(dst, force=args.force, inputs=[src])  # fail before the work, not after
    image = read_image(src, max_pixels=args.max_pixels)
    try:
        height = height_from_image(image, channel=args.channel)
    except InputError as exc:
        raise InputError(f"{src}: {exc}") from None
    if height.dtype.kind == "f" and image.dtype.kind != "f":  # luma of 8/16-bit: [0, 1]
        height = np.divide(height, np.float32(np.iinfo(image.dtype).max), out=height)  # its own array
    described = describe_image(image)
    del image  # the decoded image is not needed past the height: less peak memory
    if args.prefilter:

        if height.dtype.kind != "f":  # keep full precision through the filters: [0, 1] float
            height = height.astype(np.float32) / np.float32(np.iinfo(height.dtype).max)
        height = apply_filters(height, args.prefilter, iterations=1, edge=args.edge,
                               name=str(src))
    strength, chosen = DEFAULT_STRENGTH if args.strength is None else args.strength, ""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            # the flags are NormalMapOptions' fields by name: one definition for both
            options = NormalMapOptions(**{f.name: getattr(args, f.name) for f in dataclasses.fields(NormalMapOptions)
                                          if f.name != "strength"}, strength=strength)
            if args.normalize is not None:
                percentile, tilt = args.normalize
                strength = normalizing_strength(height, percentile=percentile, tilt_deg=tilt, kernel=options.kernel,
                                                height_range=options.height_range, texel_size=options.texel_size,
                                                texture_size=options.texture_size, edge=options.edge,
                                                blur=options.blur)
                options = dataclasses.replace(options, strength=strength)
                chosen = (f", strength {strength:.4g} ({percentile:g}th-percentile slope tilts "
                          f"{tilt:g} deg)")
            texels = height_to_normal_map(height, options, bits=args.bits, alpha=args.alpha == "height")
        except InputError as exc:
            raise InputError(f"{src}: {exc}") from None
    print_warnings(src, caught)
    del height
    nz_min = texels[:, :, 2].min()
    record = options.to_record(width=texels.shape[1], height=texels.shape[0], channel=args.channel,
                               prefilter=args.prefilter, alpha=args.alpha)
    write_image(dst, texels, force=args.force, inputs=[src], metadata=record_metadata(record))
    if dst.suffix.lower() in JPEG_SUFFIXES:
        print(f"bumpkit: warning: {dst}: JPEG is lossy: {_jpeg_error(dst, texels)}; "
              ".png or .webp store the normals exactly", file=sys.stderr)
    maxval = 1.0 if args.bits == 32 else float((1 << args.bits) - 1)
    tilt = float(np.degrees(np.arccos(np.clip(float(nz_min) * 2 / maxval - 1, -1, 1))))
    channels = "RGBA" if args.alpha == "height" else "RGB"
    out_kind = f"float {channels} EXR" if args.bits == 32 else f"{args.bits}-bit {channels}"
    print(f"{src} -> {dst}: {described} -> {out_kind}, {args.kernel}/{args.edge}/{args.convention}, "
          f"max tilt {tilt:.1f} deg{chosen}, {time.perf_counter() - t0:.2f} s", file=sys.stderr)
