"""``bumpkit normals``: height maps -> tangent-space normal maps.

Thin layer: read -> library call -> write -> one summary line per file on stderr.
The work, and every figure the summary line shows, is the library's
(:func:`bumpkit.io.normals_files.normals_files`).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import traceback
from pathlib import Path

from ..conventions import CONVENTIONS, DEFAULT_CONVENTION
from ..errors import BumpkitError
from ..io.images import JPEG_SUFFIXES
from ..io.normals_files import normals_files
from ..maps.normalmap import (
    CHANNELS,
    DEFAULT_BITS,
    DEFAULT_BLUR,
    DEFAULT_CHANNEL,
    DEFAULT_EDGE,
    DEFAULT_HEIGHT_RANGE,
    DEFAULT_KERNEL,
    DEFAULT_NORMALIZE_PERCENTILE,
    DEFAULT_NORMALIZE_TILT_DEG,
    DEFAULT_STRENGTH,
    EDGES,
    KERNELS,
    PREFILTER_OPS,
    NormalMapOptions,
)
from . import error_text
from .argtypes import (
    UsageError,
    add_max_pixels,
    nonneg_float,
    nonzero_float,
    op_list,
    percentile_tilt,
    positive_float,
)
from .imagecommon import SUFFIX, describe_image, output_paths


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
    p.add_argument("--normalize", type=percentile_tilt, nargs="?",
                   const=(DEFAULT_NORMALIZE_PERCENTILE, DEFAULT_NORMALIZE_TILT_DEG), default=None,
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
    p.add_argument("--strict", action="store_true",
                   help="refuse an input that looks like a normal map (3 channels decoding to unit vectors "
                        "facing +Z) instead of warning (default: off)")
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


def _one_normal_map(src: Path, dst: Path, args) -> None:
    strength = DEFAULT_STRENGTH if args.strength is None else args.strength
    # the flags are NormalMapOptions' fields by name: one definition for both
    options = NormalMapOptions(**{f.name: getattr(args, f.name) for f in dataclasses.fields(NormalMapOptions)
                                  if f.name != "strength"}, strength=strength)
    done = normals_files(src, dst, options, bits=args.bits, alpha=args.alpha == "height", channel=args.channel,
                         prefilter=args.prefilter, normalize=args.normalize, max_pixels=args.max_pixels,
                         strict=args.strict, force=args.force)
    for line in done.warnings:
        print(f"bumpkit: warning: {src}: {line}", file=sys.stderr)
    if done.jpeg_error_deg is not None:
        mean, most = done.jpeg_error_deg
        print(f"bumpkit: warning: {dst}: JPEG is lossy: its normals are off by {mean:.2f} deg on average, "
              f"{most:.1f} at most; .png or .webp store the normals exactly", file=sys.stderr)
    chosen = ""
    if done.normalize is not None:
        percentile, tilt = done.normalize
        chosen = f", strength {done.options.strength:.4g} ({percentile:g}th-percentile slope tilts {tilt:g} deg)"
    channels = "RGBA" if done.alpha else "RGB"
    out_kind = f"float {channels} EXR" if done.bits == 32 else f"{done.bits}-bit {channels}"
    o = done.options
    print(f"{src} -> {dst}: {describe_image(done.input_shape, done.input_dtype)} -> {out_kind}, "
          f"{o.kernel}/{o.edge}/{o.convention}, max tilt {done.max_tilt_deg:.1f} deg{chosen}, "
          f"{done.seconds:.2f} s", file=sys.stderr)
