"""``bumpkit maps``: the texture-space toolkit (curvature, cavity, edge mask, AO; blend, tile, pack, fix).

``bumpkit maps INPUT --make curvature,ao -o DIR`` makes maps from a height or normal map;
``bumpkit maps SUBCOMMAND ...`` runs one of the other tools (:data:`SUBCOMMANDS`). Thin layer:
parse -> the library's ``*_files`` function (:mod:`bumpkit.io.mapfiles`) -> one summary line per
output. Choices and defaults are the library's constants.

The make mode is the parser registered as ``maps`` (so a batch recipe's ``op = "maps"`` step
takes its options by name); a first word naming a subcommand hands the rest of the line to
that subcommand's parser.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..conventions import CONVENTIONS, DEFAULT_CONVENTION
from ..io import mapfiles as files
from ..maps import channels, detail_blend, height_ao, tileable
from ..io.mapfiles import MAKEABLE, MAPS_DEFAULTS, SOURCES, MapsOptions
from ..maps.curvature import MAX_SCALE
from ..maps.normalmap import CHANNELS, EDGES, KERNELS
from . import _Parser
from .argtypes import (
    UsageError,
    add_max_pixels,
    int_in,
    nonneg_float,
    op_list,
    positive_float,
    unit_float,
)

SUBCOMMANDS = {
    "detect": "say whether a normal map is OpenGL or DirectX (or that it cannot tell), from its integrability",
    "blend": "blend a detail normal map into a base normal map (RNM, UDN, Whiteout, partial derivative)",
    "tileable": "make a height, colour or normal map tile (Moisan periodic+smooth, or offset and blend)",
    "pack-orm": "pack occlusion, roughness and metallic maps into glTF's ORM image",
    "split-orm": "split an ORM image into its occlusion, roughness and metallic maps",
    "flip-green": "convert a normal map between OpenGL and DirectX (green flipped, exact)",
    "renormalize": "renormalise a normal map, counting z < 0, |xy| > 1 and zero vectors",
    "resize": "resize a normal map on its unit vectors (renormalised)",
}


def _say(text: str) -> None:
    print(text, file=sys.stderr)


def _scales(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated sigmas in texels, got {text!r}") from None
    if not values or not all(0 <= v <= MAX_SCALE for v in values):
        raise argparse.ArgumentTypeError(f"each scale must be in [0, {MAX_SCALE:g}] texels: {text!r}")
    return values


def _size(text: str) -> tuple[int, int]:
    parts = text.lower().split("x")
    try:
        values = [int(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected W or WxH in pixels, got {text!r}") from None
    if len(values) not in (1, 2) or not all(1 <= v <= 65536 for v in values):
        raise argparse.ArgumentTypeError(f"expected W or WxH, each in [1, 65536] pixels: {text!r}")
    return (values[-1], values[0])  # (height, width)


def _dispatch_subcommands(parser, subcommands: dict) -> None:
    """Let ``parser`` (the make mode's, whatever class registered it: the CLI's or a batch
    recipe's) hand a line whose first word names a subcommand to that subcommand's parser."""
    own = parser.parse_known_args

    def parse_known_args(args=None, namespace=None):
        args = list(sys.argv[1:] if args is None else args)
        if args and args[0] in subcommands:
            return subcommands[args[0]].parse_known_args(args[1:], namespace)
        return own(args, namespace)

    parser.parse_known_args = parse_known_args


def _verbose(p) -> None:
    p.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                   help="show a traceback on errors, for bug reports (default: off)")


def register(sub) -> None:
    d = MAPS_DEFAULTS
    p = sub.add_parser(
        "maps", help="curvature, cavity, edge mask and AO from a height or normal map; blend, tile, pack, fix maps",
        description="Make maps from a height or normal map: curvature (flat 50% grey, convex brighter), cavity "
                    "(dark in creases), edge (white on convex edges) and ambient occlusion. Or run a subcommand: "
                    + "; ".join(f"`{k}` ({v})" for k, v in SUBCOMMANDS.items())
                    + ". `bumpkit maps SUBCOMMAND --help` for each.")
    p.add_argument("input", metavar="INPUT", type=Path, help="height map or normal map (PNG, TIFF, EXR)")
    p.add_argument("--make", type=op_list(MAKEABLE, "map"), default=list(d.make), metavar="MAP[,MAP...]",
                   help=f"maps to make: {', '.join(MAKEABLE)} (default: {','.join(d.make)})")
    p.add_argument("-o", "--output", type=Path, required=True, default=argparse.SUPPRESS, metavar="DIR",
                   help="output directory (created if missing); files are NAME_MAP.png (.exr for --bits 32)")
    p.add_argument("--source", choices=SOURCES, default=d.source,
                   help="what INPUT is: auto (a normal map if its texels decode to unit normals), height or normal")
    p.add_argument("--height-range", type=positive_float, default=None, metavar="H",
                   help="height map: world height spanned by its full range (default 1)")
    p.add_argument("--strength", type=positive_float, default=None, help="height map: multiplier on the height")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--texel-size", type=positive_float, default=None, metavar="S",
                      help="world size of one texel (default: the normal map's record, else 1)")
    size.add_argument("--texture-size", type=positive_float, default=None, metavar="S",
                      help="world size of the texture's width")
    p.add_argument("--convention", choices=CONVENTIONS, default=None,
                   help="green convention (default: the normal map's record, else opengl)")
    p.add_argument("--edge", choices=EDGES, default=d.edge, help="borders: wrap (tiling), clamp, reflect")
    p.add_argument("--kernel", choices=KERNELS, default=d.kernel, help="height map: derivative kernel")
    p.add_argument("--channel", choices=CHANNELS, default=None, help="height map in RGB: the channel (default luma)")
    p.add_argument("--scales", type=_scales, default=d.scales, metavar="S[,S...]",
                   help="curvature: Gaussian sigmas in texels, averaged (0: unblurred)")
    p.add_argument("--curvature-range", type=positive_float, default=None, metavar="K",
                   help="curvature (1 / world unit) that saturates curvature, cavity and edge "
                        "(default: the 99th percentile of |curvature|, printed)")
    p.add_argument("--ao-radius", type=positive_float, default=None, metavar="R",
                   help=f"AO search radius in world units (default {height_ao.DEFAULT_RADIUS_TEXELS:g} texels)")
    p.add_argument("--ao-directions", type=int_in(1, height_ao.MAX_DIRECTIONS), default=d.ao_directions, metavar="N",
                   help="AO: azimuths averaged")
    p.add_argument("--ao-steps", type=int_in(1, height_ao.MAX_STEPS), default=d.ao_steps, metavar="N",
                   help="AO: horizon samples per direction")
    p.add_argument("--bits", type=int, choices=(8, 16, 32), default=d.bits, help="8/16-bit PNG or 32-bit EXR")
    add_max_pixels(p)
    p.add_argument("-f", "--force", action="store_true", help="overwrite existing outputs")
    p.set_defaults(func=run_make)
    subcommands = {}
    _dispatch_subcommands(p, subcommands)

    def child(name, description, writes=True):
        c = _Parser(prog=f"bumpkit maps {name}", description=description)  # `bumpkit: error:` lines
        _verbose(c)
        add_max_pixels(c)
        if writes:
            c.add_argument("-f", "--force", action="store_true", help="overwrite the output if it exists")
        subcommands[name] = c
        return c

    e = child("detect", SUBCOMMANDS["detect"] + ": the RMS curl of its slopes read each way (a share in [0, 1]; "
              "near 0 for the right reading). Prints the verdict on stdout (opengl, directx, cannot tell or "
              "mixed) and the evidence on stderr; warns when the map's record says otherwise.", writes=False)
    e.add_argument("image", metavar="NORMALMAP", type=Path)
    e.set_defaults(func=run_detect)

    b = child("blend", SUBCOMMANDS["blend"] + " (Barre-Brisebois and Hill, 2012). The output has the base's "
              "size and bit depth.")
    b.add_argument("base", metavar="BASE", type=Path, help="base normal map")
    b.add_argument("detail", metavar="DETAIL", type=Path, help="detail normal map (tiled --detail-scale times)")
    b.add_argument("-o", "--output", type=Path, required=True, metavar="OUT")
    b.add_argument("--method", choices=detail_blend.METHODS, default=detail_blend.DEFAULT_METHOD)
    b.add_argument("--detail-strength", type=nonneg_float, default=detail_blend.DEFAULT_DETAIL_STRENGTH, metavar="S",
                   help="multiplier on the detail's tilt (0: no detail)")
    b.add_argument("--detail-scale", type=positive_float, default=detail_blend.DEFAULT_DETAIL_SCALE, metavar="K",
                   help="times the detail repeats across the base")
    b.add_argument("--mask", type=Path, default=None, help="gray image in [0, 1] scaling the detail per texel")
    b.add_argument("--convention", choices=CONVENTIONS, default=DEFAULT_CONVENTION,
                   help="base's (and the output's) convention")
    b.add_argument("--detail-convention", choices=CONVENTIONS, default=None, help="detail's (default: the base's)")
    b.set_defaults(func=run_blend)

    t = child("tileable", SUBCOMMANDS["tileable"] + ". Normal maps are decomposed on their unit vectors and "
              "renormalised. Prints the seam energy (mean squared wrap-around difference) before and after.")
    t.add_argument("image", metavar="INPUT", type=Path)
    t.add_argument("-o", "--output", type=Path, required=True, metavar="OUT")
    t.add_argument("--mode", choices=tileable.MODES, default=tileable.DEFAULT_MODE)
    t.add_argument("--band", type=int_in(1), default=tileable.DEFAULT_BAND, metavar="TEXELS",
                   help="offset-blend: half-width of the band blended over the seam cross")
    t.add_argument("--kind", choices=("auto", "normal", "image"), default="auto",
                   help="normal: unit vectors; image: each channel (auto: a normal map if it decodes to one)")
    t.set_defaults(func=run_tileable)

    o = child("pack-orm", SUBCOMMANDS["pack-orm"] + " (R occlusion, G roughness, B metallic); '-' for a missing "
              "map, filled from its factor with a warning.")
    for name in channels.ORM_CHANNELS:
        o.add_argument(name, metavar=name.upper(), help=f"{name} map (gray) or '-'")
    o.add_argument("-o", "--output", type=Path, required=True, metavar="ORM.png")
    for name in channels.ORM_CHANNELS:
        o.add_argument(f"--{name}-factor", type=unit_float, default=channels.DEFAULT_FILL[name], metavar="F",
                       help=f"value of a missing {name} map")
    o.set_defaults(func=run_pack_orm)

    s = child("split-orm", SUBCOMMANDS["split-orm"] + ": NAME_occlusion.png, NAME_roughness.png, NAME_metallic.png.")
    s.add_argument("image", metavar="ORM", type=Path)
    s.add_argument("-o", "--output", type=Path, required=True, metavar="DIR")
    s.set_defaults(func=run_split_orm)

    for name, fn in (("flip-green", run_flip_green), ("renormalize", run_renormalize), ("resize", run_resize)):
        c = child(name, SUBCOMMANDS[name] + ". The output keeps the input's bit depth.")
        c.add_argument("image", metavar="NORMALMAP", type=Path)
        c.add_argument("-o", "--output", type=Path, required=True, metavar="OUT")
        if name == "resize":
            c.add_argument("--size", type=_size, required=True, metavar="W[xH]", help="new size in pixels")
            c.add_argument("--edge", choices=EDGES, default=MAPS_DEFAULTS.edge)
        c.set_defaults(func=fn)


def _options(args) -> MapsOptions:
    return MapsOptions(make=tuple(dict.fromkeys(args.make)), source=args.source, height_range=args.height_range,
                       strength=args.strength, texel_size=args.texel_size, texture_size=args.texture_size,
                       convention=args.convention, edge=args.edge, kernel=args.kernel, channel=args.channel,
                       scales=tuple(args.scales), curvature_range=args.curvature_range, ao_radius=args.ao_radius,
                       ao_directions=args.ao_directions, ao_steps=args.ao_steps, bits=args.bits)


def batch_outputs(args) -> list[Path]:
    """The files a batch task writes: one per map in the output directory."""
    return list(files.make_map_paths(args.input, args.output, tuple(dict.fromkeys(args.make)), args.bits).values())


def run_make(args) -> int:
    options = _options(args)
    written, summary = files.make_maps_files(args.input, args.output, options, force=args.force)
    extra = [f"{summary['source']} map", summary["convention"], f"texel {summary['texel_size']:g}"]
    if "curvature_range" in summary:
        extra.append(f"curvature range {summary['curvature_range']:.4g} per world unit"
                     f" (radius {1 / summary['curvature_range']:.4g})")
    times = ", ".join(f"{k} {v:.2f} s" for k, v in summary["seconds"].items())
    for name, path in written.items():
        _say(f"{args.input} -> {path}: {name}")
    _say(f"{args.input}: {'; '.join(extra)}; {times}")
    return 0


def run_detect(args) -> int:
    _, s = files.detect_files(args.image)
    ev = s["evidence"]
    parts = "; ".join(f"{r['texels']} texels: {r['curl_opengl']:.3f} / {r['curl_directx']:.3f} {r['verdict']}"
                      for r in ev["regions"])
    _say(f"{args.image}: {s['verdict']}: {ev['reason']}" + (f" (parts: {parts})" if s["verdict"] == "mixed" else ""))
    if s["disagrees"]:
        _say(f"bumpkit: warning: {args.image}: its bumpkit:normals record says {s['recorded']}, its pixels say "
             f"{s['verdict']}")
    print(s["verdict"])
    return 0


def run_blend(args) -> int:
    written, _ = files.blend_files(args.base, args.detail, args.output, method=args.method,
                                   detail_strength=args.detail_strength, detail_scale=args.detail_scale,
                                   mask=args.mask, convention=args.convention,
                                   detail_convention=args.detail_convention, force=args.force)
    _say(f"{args.base} + {args.detail} -> {written['output']}: {args.method}, detail strength "
         f"{args.detail_strength:g}, scale {args.detail_scale:g}")
    return 0


def run_tileable(args) -> int:
    written, s = files.tileable_files(args.image, args.output, mode=args.mode, band=args.band, kind=args.kind,
                                      force=args.force)
    _say(f"{args.image} -> {written['output']}: {s['mode']} ({s['kind']}); seam energy {s['seam_before']:.4g} -> "
         f"{s['seam_after']:.4g} (interior {s['interior_before']:.4g} -> {s['interior_after']:.4g})")
    return 0


def run_pack_orm(args) -> int:
    maps = {n: (None if getattr(args, n) == "-" else Path(getattr(args, n))) for n in channels.ORM_CHANNELS}
    if not any(maps.values()):
        raise UsageError("OCCLUSION", "give at least one map (all three are '-')")
    fill = {n: getattr(args, f"{n}_factor") for n in channels.ORM_CHANNELS}
    written, s = files.pack_orm_files(args.output, **maps, fill=fill, force=args.force)
    for n in s["filled"]:
        _say(f"bumpkit: warning: {args.output}: no {n} map; its channel is filled with {fill[n]:g}")
    _say(f"-> {written['output']}: ORM, {s['bits']}-bit")
    return 0


def run_split_orm(args) -> int:
    written, _ = files.split_orm_files(args.image, args.output, force=args.force)
    for name, path in written.items():
        _say(f"{args.image} -> {path}: {name}")
    return 0


def run_flip_green(args) -> int:
    written, _ = files.flip_green_files(args.image, args.output, force=args.force)
    _say(f"{args.image} -> {written['output']}: green flipped (OpenGL <-> DirectX)")
    return 0


def run_renormalize(args) -> int:
    written, s = files.renormalize_files(args.image, args.output, force=args.force)
    _say(f"{args.image} -> {written['output']}: renormalised; {s['checks'].summary()}")
    return 0


def run_resize(args) -> int:
    written, _ = files.resize_files(args.image, args.output, args.size, edge=args.edge, force=args.force)
    _say(f"{args.image} -> {written['output']}: {args.size[1]}x{args.size[0]}")
    return 0

