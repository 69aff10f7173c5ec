"""``bumpkit verify``: measure a normal map and its tangent frames against the displaced geometry."""

from __future__ import annotations

import argparse
import dataclasses
import sys

from ..maps.normalmap_options import NORMAL_MAP_DEFAULTS, NormalMapOptions

from ..progress import ProgressDisplay
from ..render import defaults as D
from ..render.targets import parse_size
from ..verify.bake_check import format_summary as format_bake_summary
from ..verify.bake_check import run_bake_verification
from ..verify.height_check import format_summary
from ..verify.run import run_verification
from .argtypes import (
    UsageError,
    add_max_pixels,
    add_max_triangles,
    finite_float,
    image_size,
    int_in,
    nonzero_float,
    positive_float,
)
from .options import add_external_uris

_FMT = argparse.ArgumentDefaultsHelpFormatter
# each view is three renders: this keeps a run in minutes, not hours
MAX_VERIFY_VIEWS = 64
#: exit status of a verification that ran and failed (1: bad input, 2: bad options)
EXIT_FAIL = 3
#: exit status of a verification that ran but cannot tell (a normal map alone whose relief gives no sign)
EXIT_CANNOT_TELL = 4
#: Batch tasks of this command render: they need an OpenGL context.
USES_GL = True


def register(subparsers) -> None:
    v = subparsers.add_parser(
        "verify", formatter_class=_FMT,
        help="measure a normal map + tangents against the displaced geometry they stand for",
        description="Render world-space normals of (a) MESH displaced by the height map and (b) MESH "
                    "shaded through the normal map with its tangent frames, from several views, and "
                    "compare them per pixel in degrees. The normal map is --normal-map, else the mesh's "
                    "glTF normal texture, else one made from --height; its strength comes from the "
                    "options below (named as for `bumpkit normals`), else from the options `bumpkit "
                    "normals` recorded in it, else from a fit. Without --height the map is integrated. "
                    "Writes report.json and contact_sheet.png to REPORT_DIR. Exit status: 0 PASS; "
                    "3 FAIL (in a judged view, one where at least 2% of the pixels could be compared, "
                    "the mean error exceeds the threshold or the 95th percentile exceeds twice it); "
                    "1 bad input; 2 bad options.")
    v.add_argument("mesh", metavar="MESH", help="mesh file")
    v.add_argument("--height", metavar="H",
                   help="height map (the relief the normal map encodes; default: integrated from the normal map)")
    v.add_argument("--high", metavar="HIGH",
                   help="instead of --height: the high-poly mesh --normal-map was baked from (`bumpkit bake "
                        "MESH --high HIGH`); MESH shaded with the map is compared with HIGH's own render "
                        "(pass: every view's mean <= 1 deg and p95 <= 3 deg, away from silhouettes)")
    v.add_argument("--normal-map", metavar="N",
                   help="normal map to check (default: made from --height with bumpkit.maps.normalmap at the "
                        "matching scale)")
    v.add_argument("--normal-convention", choices=("opengl", "directx"), default=None,
                   help="green channel convention of the map (default: the one recorded in --normal-map, "
                        "else opengl; a glTF normal texture is opengl)")
    strength = v.add_argument_group("the normal map's strength (as given to `bumpkit normals`; "
                                    "default: recorded in the map)")
    strength.add_argument("--height-range", type=nonzero_float, default=None, metavar="H",
                          help="world-space height spanned by the full height range")
    size = strength.add_mutually_exclusive_group()
    size.add_argument("--texel-size", type=positive_float, default=None, metavar="S", help="world size of one texel")
    size.add_argument("--texture-size", type=positive_float, default=None, metavar="S",
                      help="world width of the whole texture")
    strength.add_argument("--strength", type=finite_float, default=None, metavar="K", help="multiplier on the slope")
    v.add_argument("--scale", type=finite_float, default=None, metavar="S",
                   help="displacement of height 1.0 in world units (default: the one the normal map's strength "
                        "stands for; for a map made from --height, the scale at which the relief's "
                        "99th-percentile slope tilts normals by 25 degrees)")
    v.add_argument("--tangents", choices=("file", "mikktspace", "lengyel"), default="file",
                   help="tangent frames to check: the file's (computed with MikkTSpace if it has none) or recomputed")
    v.add_argument("--views", type=int_in(1, MAX_VERIFY_VIEWS), default=D.DEFAULT_VERIFY_VIEWS, metavar="N",
                   help="number of views around the mesh")
    v.add_argument("--size", metavar="W[xH]", type=image_size, default=str(D.DEFAULT_VERIFY_SIZE),
                   help="render size per view")
    v.add_argument("--threshold", type=positive_float, default=D.DEFAULT_THRESHOLD_DEG, metavar="DEG",
                   help="fail when a view's mean error exceeds DEG or its p95 exceeds 2 x DEG")
    v.add_argument("-o", "--output", metavar="REPORT_DIR", default=None,
                   help="directory for report.json and contact_sheet.png (created; default: no files)")
    add_max_pixels(v)
    add_max_triangles(v)
    v.add_argument("-f", "--force", action="store_true", help="overwrite existing report files")
    add_external_uris(v)
    v.set_defaults(func=run_verify)


def batch_outputs(args) -> list:
    """The files a batch task writes into its report folder."""
    from pathlib import Path

    folder = Path(args.output)
    return [folder / "report.json", folder / "contact_sheet.png"]


def _strength_options(args) -> NormalMapOptions | None:
    """The normal-map options the strength flags give (unset fields at their defaults, as for
    `bumpkit normals`), or None when none is given (the record or a fit decides)."""
    given = {name: getattr(args, name) for name in ("height_range", "texel_size", "texture_size", "strength")
             if getattr(args, name) is not None}
    return dataclasses.replace(NORMAL_MAP_DEFAULTS, **given) if given else None


def run_verify(args) -> int:
    if args.high is not None:
        if args.height is not None:
            raise UsageError("--height", "--height and --high are two kinds of verification: give one")
        given = [f for f, v in (("--height-range", args.height_range), ("--texel-size", args.texel_size),
                                ("--texture-size", args.texture_size), ("--strength", args.strength),
                                ("--scale", args.scale)) if v is not None]
        if given:
            raise UsageError(given[0], "sets the strength of a map checked against a height; "
                             "--high compares with HIGH's own normals")
        return run_bake_verify(args)
    size = parse_size(args.size)
    with ProgressDisplay(f"verify {args.mesh} (views)", total=args.views) as progress:
        report = run_verification(args.mesh, args.height, normal_map=args.normal_map,
                                  convention=args.normal_convention, scale=args.scale,
                                  options=_strength_options(args), tangents=args.tangents, n_views=args.views,
                                  size=size,
                                  threshold=args.threshold, report_dir=args.output, force=args.force,
                                  progress=progress, allow_external=args.allow_external_uris)
    for line in report.get("notices", []):
        print(f"bumpkit: {line}", file=sys.stderr)
    print(format_summary(report), file=sys.stderr)
    return {"PASS": 0, "cannot tell": EXIT_CANNOT_TELL}.get(report["verdict"], EXIT_FAIL)


def run_bake_verify(args) -> int:
    with ProgressDisplay(f"verify {args.mesh} against {args.high} (views)", total=args.views) as progress:
        report = run_bake_verification(args.mesh, args.normal_map, args.high, convention=args.normal_convention,
                                       tangents=args.tangents, n_views=args.views, size=parse_size(args.size),
                                       report_dir=args.output, force=args.force, progress=progress,
                                       allow_external=args.allow_external_uris)
    for line in report.get("notices", []):
        print(f"bumpkit: {line}", file=sys.stderr)
    print(format_bake_summary(report), file=sys.stderr)
    return 0 if report["passed"] else EXIT_FAIL
