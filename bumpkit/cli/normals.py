"""``bumpkit normals`` (height maps -> normal maps) and ``bumpkit height`` (the reverse).

Thin layer: read -> library call -> write -> one summary line per file on stderr.
The heavy modules (the kernels, scipy) are imported inside ``run`` so that
``bumpkit --help`` stays fast.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

from ..errors import BumpkitError, InputError, OutputError
from .argtypes import finite_float, nonneg_float, positive_float

# Defaults shared with the library (bumpkit.maps.normalmap / bumpkit.io.images); they are
# repeated here as literals only so that building the parser imports no numpy.
# tests/test_cli_normals.py pins them to the library's constants.
KERNELS = ("central", "central4", "sobel", "scharr", "prewitt", "spectral")
EDGES = ("wrap", "clamp", "reflect")
CONVENTIONS = ("opengl", "directx")
CHANNELS = ("luma", "r", "g", "b", "a")
DEFAULT_KERNEL = "central"
DEFAULT_EDGE = "wrap"
DEFAULT_CONVENTION = "opengl"
DEFAULT_HEIGHT_RANGE = 1.0
DEFAULT_STRENGTH = 1.0
DEFAULT_BITS = 8
DEFAULT_BLUR = 0.0
DEFAULT_MAX_PIXELS = 16384 * 16384
PREFILTER_OPS = ("blur", "dilate", "erode")
_SUFFIX = {8: ".png", 16: ".png", 32: ".exr"}


def _pixels(text: str) -> int:
    try:
        value = int(float(text))
    except (ValueError, OverflowError):  # OverflowError: "inf"
        raise argparse.ArgumentTypeError(f"not a pixel count: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1: {text!r}")
    return value


def _ops(text: str) -> list[str]:
    ops = [op.strip() for op in text.split(",") if op.strip()]
    bad = [op for op in ops if op not in PREFILTER_OPS]
    if not ops or bad:
        raise argparse.ArgumentTypeError(
            f"unknown pre-filter {', '.join(bad) or repr(text)}; choose from {', '.join(PREFILTER_OPS)}")
    return ops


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
            "input, or -o FILE (one input) or -o DIR (any number of inputs). "
            "Normals follow the opengl convention (glTF: green = +Y, towards the top of the "
            "image) unless --convention directx."))
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="height map(s): PNG 8/16-bit, TIFF, EXR, JPEG...")
    p.add_argument("-o", "--output", metavar="OUT", default=None,
                   help="output file (one input) or existing directory (default: beside each input)")
    p.add_argument("--kernel", choices=KERNELS, default=DEFAULT_KERNEL,
                   help="derivative kernel, all with unit gain; spectral = FFT (tileable input)")
    p.add_argument("--height-range", type=finite_float, default=DEFAULT_HEIGHT_RANGE, metavar="H",
                   help="world-space height spanned by the full height range (0..max value)")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--texel-size", type=positive_float, default=None, metavar="S",
                      help="world-space size of one texel (default 1 unless --texture-size)")
    size.add_argument("--texture-size", type=positive_float, default=None, metavar="S",
                      help="world-space width of the whole texture, texel size = S / width (default: none)")
    p.add_argument("--strength", type=finite_float, default=DEFAULT_STRENGTH, metavar="K",
                   help="artist multiplier on the slope")
    p.add_argument("--edge", choices=EDGES, default=DEFAULT_EDGE,
                   help="border handling: wrap (tiling), clamp, reflect (half-sample mirror)")
    p.add_argument("--convention", choices=CONVENTIONS, default=DEFAULT_CONVENTION,
                   help="green channel: opengl (+Y up, glTF/Blender/Unity) or directx (Unreal)")
    p.add_argument("--channel", choices=CHANNELS, default="luma",
                   help="height source in RGB(A) images: BT.601 luma or one channel")
    p.add_argument("--invert", action="store_true",
                   help="the input is a depth map, high values are low (default: off)")
    p.add_argument("--blur", type=nonneg_float, default=DEFAULT_BLUR, metavar="SIGMA",
                   help="Gaussian pre-blur sigma in texels; about 1 removes 8-bit stair-steps (default: 0, none)")
    p.add_argument("--prefilter", type=_ops, default=None, metavar="OP[,OP...]",
                   help=f"3x3 pre-filters on the height, in order: {', '.join(PREFILTER_OPS)} (default: none)")
    p.add_argument("--bits", type=int, choices=(8, 16, 32), default=DEFAULT_BITS,
                   help="8/16-bit RGB PNG or 32-bit float EXR")
    p.add_argument("--alpha", choices=("none", "height"), default="none",
                   help="store the height in the alpha channel")
    p.add_argument("--max-pixels", type=_pixels, default=DEFAULT_MAX_PIXELS, metavar="N",
                   help="refuse larger images (checked before decoding)")
    p.add_argument("-f", "--force", action="store_true", help="overwrite existing outputs (default: off)")
    p.set_defaults(func=run_normals)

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
    q.add_argument("--max-pixels", type=_pixels, default=DEFAULT_MAX_PIXELS, metavar="N",
                   help="refuse larger images (checked before decoding)")
    q.add_argument("-f", "--force", action="store_true", help="overwrite an existing output (default: off)")
    q.set_defaults(func=run_height)


# --------------------------------------------------------------------------- helpers

def _output_paths(inputs: list[str], output: str | None, tag: str, suffix: str) -> list[Path]:
    def derived(src: Path, folder: Path) -> Path:
        stem = src.stem
        if tag == "_height" and stem.endswith("_normal"):
            stem = stem[: -len("_normal")]
        return folder / f"{stem}{tag}{suffix}"

    srcs = [Path(s) for s in inputs]
    if output is None:
        return _distinct([derived(s, s.parent) for s in srcs])
    out = Path(output)
    if out.is_dir() or output.endswith(("/", "\\")):
        if not out.is_dir():
            raise OutputError(f"{out}: output directory does not exist")
        return _distinct([derived(s, out) for s in srcs])
    if len(srcs) > 1:
        raise OutputError(f"{out}: with several inputs, -o must be an existing directory")
    if out.suffix.lower() != suffix and out.suffix.lower() not in (".tif", ".tiff"):
        want = "--bits 32 for .exr" if out.suffix.lower() == ".exr" else f"a {suffix} or .tif name"
        raise OutputError(f"{out}: this output is written as {suffix}; use {want}")
    return [out]


def _distinct(outputs: list[Path]) -> list[Path]:
    seen = set()
    for out in outputs:
        key = out.resolve()
        if key in seen:
            raise OutputError(f"{out}: two inputs would write this same output; give them different names")
        seen.add(key)
    return outputs


def _warn(source: Path, caught) -> None:
    for w in caught:
        print(f"bumpkit: warning: {source}: {w.message}", file=sys.stderr)


def _describe(image) -> str:
    import numpy as np

    kind = {1: "gray", 2: "gray+alpha", 3: "RGB", 4: "RGBA"}[1 if image.ndim == 2 else image.shape[2]]
    depth = {np.dtype(np.uint8): "8-bit", np.dtype(np.uint16): "16-bit"}.get(image.dtype, "float")
    return f"{image.shape[1]}x{image.shape[0]} {depth} {kind}"


# --------------------------------------------------------------------------- normals

def run_normals(args) -> int:
    outputs = _output_paths(args.inputs, args.output, "_normal", _SUFFIX[args.bits])
    status = 0
    for src, dst in zip(args.inputs, outputs):
        try:
            _one_normal_map(Path(src), dst, args)
        except BumpkitError as exc:
            if getattr(args, "verbose", False):
                import traceback
                traceback.print_exc()
            if len(args.inputs) == 1:
                raise
            print(f"bumpkit: error: {exc}", file=sys.stderr)
            status = 1
    return status


def _one_normal_map(src: Path, dst: Path, args) -> None:
    import numpy as np

    from ..io.images import read_image, write_image
    from ..maps.normalmap import height_from_image, height_to_normal_map
    from ..io.outputs import check_output

    t0 = time.perf_counter()
    check_output(dst, force=args.force, inputs=[src])  # fail before the work, not after
    image = read_image(src, max_pixels=args.max_pixels)
    try:
        height = height_from_image(image, channel=args.channel)
    except InputError as exc:
        raise InputError(f"{src}: {exc}") from None
    if height.dtype.kind == "f" and image.dtype.kind != "f":
        height = height / np.float32(np.iinfo(image.dtype).max)  # luma of 8/16-bit: [0, 1]
    if args.prefilter:
        from ..maps.filters import apply_filters

        if height.dtype.kind != "f":  # keep full precision through the filters: [0, 1] float
            height = height.astype(np.float32) / np.float32(np.iinfo(height.dtype).max)
        height = apply_filters(height, args.prefilter, iterations=1, edge=args.edge,
                               name=str(src))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            texels = height_to_normal_map(
                height, bits=args.bits, alpha=args.alpha == "height", kernel=args.kernel,
                height_range=args.height_range, texel_size=args.texel_size,
                texture_size=args.texture_size, strength=args.strength, edge=args.edge,
                convention=args.convention, invert=args.invert, blur=args.blur)
        except InputError as exc:
            raise InputError(f"{src}: {exc}") from None
    _warn(src, caught)
    del height
    nz_min = texels[:, :, 2].min()
    described = _describe(image)
    del image
    write_image(dst, texels, force=args.force, inputs=[src])
    maxval = 1.0 if args.bits == 32 else float((1 << args.bits) - 1)
    tilt = float(np.degrees(np.arccos(np.clip(float(nz_min) * 2 / maxval - 1, -1, 1))))
    channels = "RGBA" if args.alpha == "height" else "RGB"
    out_kind = f"float {channels} EXR" if args.bits == 32 else f"{args.bits}-bit {channels}"
    print(f"{src} -> {dst}: {described} -> {out_kind}, {args.kernel}/{args.edge}/{args.convention}, "
          f"max tilt {tilt:.1f} deg, {time.perf_counter() - t0:.2f} s", file=sys.stderr)


# --------------------------------------------------------------------------- height

def run_height(args) -> int:
    import numpy as np

    from ..io.images import read_image, write_image
    from ..maps.integrate import normal_to_height
    from ..maps.normalmap import decode_normals
    from ..io.outputs import check_output

    t0 = time.perf_counter()
    src = Path(args.input)
    (dst,) = _output_paths([args.input], args.output, "_height", ".png" if args.bits == 16 else ".exr")
    check_output(dst, force=args.force, inputs=[src])
    image = read_image(src, max_pixels=args.max_pixels)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise InputError(f"{src}: a normal map needs 3 or 4 channels, this image is {_describe(image)}")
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
