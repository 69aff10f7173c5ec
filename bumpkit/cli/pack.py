"""``bumpkit pack``: a glTF made ready for delivery (KTX2 textures, compressed geometry)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

from ..errors import InputError, OutputError
from ..io.outputs import check_output
from ..maps.mips import FILTERS
from ..pack.options import (COLOUR_CODECS, DEFAULTS, GEOMETRY_MODES, MAX_TEXTURE_SIZE, NORMAL_CODECS,
                            QUALITY_LEVELS, QUALITY_NAMES, TEXTURE_MODES, PackOptions, with_quality)
from ..pack.pack import PackResult, pack_gltf, pack_written, side_file_paths, write_packed
from .argtypes import UsageError, add_max_pixels, int_in, positive_float
from .options import add_external_uris


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "pack", help="make a glTF ready for delivery (KTX2 textures, compressed geometry)",
        description="Re-encode a glTF's textures as KTX2 (KHR_texture_basisu: normal maps in UASTC with "
                    "a mip chain built on their unit vectors, roughness widened per mip by the normals' "
                    "spread, colour in ETC1S or UASTC) and quantise and compress its geometry "
                    "(KHR_mesh_quantization, EXT_meshopt_compression). One summary line per texture "
                    "and stage.")
    p.add_argument("mesh", metavar="IN", help="input .glb or .gltf")
    p.add_argument("-o", "--output", metavar="OUT.glb", required=True, help="output .glb")
    d = DEFAULTS
    p.add_argument("--textures", choices=TEXTURE_MODES, default=d.textures, help="texture encoding")
    p.add_argument("--normal-codec", choices=NORMAL_CODECS, default=d.normal_codec,
                   help="bc5 also writes OUT_normalN.bc5.ktx2 beside OUT (not loadable as glTF normalTexture; "
                        "the glTF keeps UASTC)")
    p.add_argument("--colour-codec", choices=COLOUR_CODECS, default=d.colour_codec,
                   help="codec of baseColor and emissive")
    p.add_argument("--data-codec", choices=COLOUR_CODECS, default=d.data_codec,
                   help="codec of occlusion and metallicRoughness (linear data)")
    p.add_argument("--quality", metavar="low|medium|high|0..4", default=None, type=_quality,
                   help="codec effort in one word: sets --uastc-level to 0, 1, 2 (or the number given) and "
                        "--etc1s-quality with it ("
                        + ", ".join(f"{n}: {QUALITY_LEVELS[k][0]}/{QUALITY_LEVELS[k][1]}"
                                    for n, k in QUALITY_NAMES.items())
                        + f"); the detailed flags win where given (default: medium, level {d.uastc_level})")
    p.add_argument("--uastc-level", type=int_in(0, 4), default=None, metavar="0..4",
                   help=f"UASTC encoder level (higher: slower, better; default {d.uastc_level})")
    p.add_argument("--uastc-rdo", type=positive_float, default=d.uastc_rdo, metavar="LAMBDA",
                   help="UASTC rate-distortion lambda (default: no RDO)")
    p.add_argument("--etc1s-quality", type=int_in(1, 255), default=None, metavar="1..255",
                   help=f"ETC1S quality (default {d.etc1s_quality})")
    p.add_argument("--geometry", choices=GEOMETRY_MODES, default=d.geometry, help="geometry encoding")
    for name in ("position", "normal", "tangent", "texcoord"):
        p.add_argument(f"--{name}-bits", type=int_in(8, 16), default=getattr(d, f"{name}_bits"), metavar="BITS",
                       help=f"{name} quantisation bits")
    p.add_argument("--max-size", type=int_in(4, MAX_TEXTURE_SIZE), default=d.max_size, metavar="N",
                   help="largest texture side (normal maps reduced on their unit vectors)")
    p.add_argument("--mip-filter", choices=FILTERS, default=d.mip_filter, help="normal-map mip filter")
    p.add_argument("--no-roughness-filter", action="store_true",
                   help="keep roughness as it is (no widening by the normal map's mip spread)")
    p.add_argument("--fallback", action="store_true",
                   help="keep PNG images and uncompressed buffers for loaders without the extensions")
    add_max_pixels(p)
    p.add_argument("-f", "--force", action="store_true", help="overwrite an existing output")
    add_external_uris(p)
    p.set_defaults(func=run_pack)


def _quality(text: str) -> str:
    try:
        with_quality(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def pack_options(args) -> PackOptions:
    """The PackOptions of parsed ``pack`` arguments: --quality first, the detailed flags over it."""
    base = DEFAULTS if args.quality is None else with_quality(args.quality)
    fields = {f.name for f in dataclasses.fields(PackOptions)}
    values = {k: v for k, v in vars(args).items() if k in fields and v is not None}
    return dataclasses.replace(base, **values, roughness_filter=not args.no_roughness_filter)


def run_pack(args) -> int:
    start = time.perf_counter()
    src, out = Path(args.mesh), Path(args.output)
    if out.suffix.lower() != ".glb":
        raise OutputError(f"{out}: pack writes .glb")
    check_output(out, force=args.force, inputs=[src])  # fail before the work
    options = pack_options(args)
    result = pack_gltf(src, options, allow_external=args.allow_external_uris)
    for path in side_file_paths(out, result):
        check_output(path, force=args.force, inputs=[src])
    write_packed(out, result, force=args.force, inputs=[src])
    for line in result.lines:
        print(line, file=sys.stderr)
    fig = result.figures
    print(f"{out}: {fig['output_bytes']} bytes (input {fig['input_bytes']}), textures {fig['texture_seconds']:.1f} s, "
          f"geometry {fig['geometry_seconds']:.1f} s, {time.perf_counter() - start:.1f} s in all", file=sys.stderr)
    return 0


def add_pack_flag(parser, what: str) -> None:
    """``--pack`` on a command that writes a .glb (``what`` names that output)."""
    parser.add_argument("--pack", action="store_true",
                        help=f"pack {what} for delivery as `bumpkit pack` does with its defaults (KTX2 "
                             "textures, meshopt-compressed quantised geometry); .glb only")


def check_pack_output(args, out) -> None:
    """Refuse ``--pack`` for an output pack cannot write, before the work."""
    if getattr(args, "pack", False) and out is not None and Path(out).suffix.lower() != ".glb":
        raise UsageError("--pack", f"writes .glb, not {Path(out).suffix or 'no suffix'} ({out})")


def pack_output(args, out) -> PackResult | None:
    """With ``--pack``, pack the .glb just written at ``out`` in place and say what it became."""
    if not getattr(args, "pack", False) or out is None:
        return None
    result = pack_written(out)
    fig = result.figures
    print(f"{out}: packed, {fig['output_bytes']} bytes (was {fig['input_bytes']})", file=sys.stderr)
    return result
