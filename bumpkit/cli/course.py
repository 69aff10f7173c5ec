"""``bumpkit filter`` (3x3 filters and colour conversions on an image) and ``bumpkit bake``
(a procedural pattern baked over a mesh's UV atlas).

Thin layer: read -> library call -> write -> one summary line on stderr. The
defaults are repeated here as literals so building the parser imports no numpy;
tests/test_filters_cli.py pins them to the library's constants.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import InputError
from .argtypes import int_in, positive_float

FILTER_OPS = ("blur", "sharpen", "dilate", "erode", "laplacian", "sobel", "prewitt", "gray", "sepia", "heat")
EDGE_MODES = ("wrap", "clamp", "mirror", "reflect")
DEFAULT_EDGE = "wrap"
PATTERNS = ("bands", "checker", "beachball", "star")
DEFAULT_PATTERN = "star"
DEFAULT_BAKE_SIZE = 1024
DEFAULT_PADDING = 8
MAX_ITERATIONS = 1000
# bumpkit render's course flags (bumpkit.render.cel)
SHADINGS = ("standard", "cel")
RAMPS = ("classic", "bands")
DEFAULT_RAMP = "bands"
DEFAULT_BANDS = 3
OUTLINES = ("none", "culling", "laplacian", "sobel", "prewitt")
DEFAULT_OUTLINE = "none"
DEFAULT_OUTLINE_WIDTH = 2.0
DEFAULT_OUTLINE_THRESHOLD = 0.5


def add_render_options(parser) -> None:
    """The course's flags for ``bumpkit render``: cel shading, outlines, procedural textures, post ops."""
    g = parser.add_argument_group("course techniques (cel shading, outlines, procedural textures, post-processing)")
    g.add_argument("--shading", choices=SHADINGS, default="standard",
                   help="standard: the surface pass; cel: ambient + diffuse through a 1D ramp, no specular")
    # SUPPRESS: absent flags stay unset (so contradictions are caught) and help shows the real default
    g.add_argument("--ramp", metavar="classic|bands|IMG", default=argparse.SUPPRESS,
                   help=f"cel ramp: classic (smooth, Lambert), bands (thresholded, --bands levels) or a ramp "
                        f"image read left (unlit) to right (lit) (default: {DEFAULT_RAMP})")
    g.add_argument("--bands", type=int_in(1, 256), default=argparse.SUPPRESS, metavar="N",
                   help=f"levels of the thresholded ramp (default: {DEFAULT_BANDS})")
    g.add_argument("--outline", choices=OUTLINES, default=DEFAULT_OUTLINE,
                   help="culling: back faces pushed out and drawn black; laplacian/sobel/prewitt: edge "
                        "filter over deferred normal and depth buffers")
    g.add_argument("--outline-width", type=positive_float, default=DEFAULT_OUTLINE_WIDTH, metavar="PX",
                   help="outline width in pixels")
    g.add_argument("--outline-threshold", type=positive_float, default=DEFAULT_OUTLINE_THRESHOLD, metavar="T",
                   help="edge-filter outlines: response (1 = a unit step in normal or depth) above which a "
                        "pixel is outline; lower finds more interior lines")
    g.add_argument("--procedural", choices=PATTERNS, default=argparse.SUPPRESS,
                   help="colour the surface with one of the course's object-space procedural textures "
                        "(default: none)")
    g.add_argument("--procedural-center", action="store_true",
                   help="centre --procedural on the mesh's bounding box instead of its object-space origin")
    g.add_argument("--post", metavar="OP[,OP...]", default=argparse.SUPPRESS,
                   help=f"post-process the frame on the GPU, in order: {', '.join(FILTER_OPS)}; "
                        "3x3 filters flatten a transparent background to black")
    render = parser.get_default("func")
    if render is not None:
        def run_with_course_flags(args):
            render_pass_options(args)  # contradicting flags fail before the mesh is read
            return render(args)

        parser.set_defaults(func=run_with_course_flags)


def render_pass_options(args) -> None:
    """Turn the course flags into the pipeline's pass arguments, set on ``args``.

    Sets ``args.shading`` (pipeline mode), ``shading_options``, ``outline``,
    ``outline_options`` and ``post``; raises InputError for flags that contradict.
    """
    from ..maps.filters import parse_ops

    if getattr(args, "_course_passes", False):
        return
    shading = getattr(args, "shading", None) or "standard"
    ramp_flag, bands = getattr(args, "ramp", None), getattr(args, "bands", None)
    if shading != "cel" and (ramp_flag is not None or bands is not None):
        raise InputError("--ramp and --bands shape the cel ramp: add --shading cel")
    options: dict = {}
    if shading == "cel":
        ramp = ramp_flag or DEFAULT_RAMP
        if ramp.lower() not in RAMPS:
            from ..io.images import read_image
            from ..io.outputs import check_output

            if bands is not None:
                raise InputError("--bands applies to --ramp bands, not to a ramp image")
            check_output(args.output, force=getattr(args, "force", False), inputs=[ramp])
            ramp = read_image(ramp)
        elif bands is not None and ramp.lower() != "bands":
            raise InputError("--bands applies to --ramp bands, not to --ramp classic")
        options.update(ramp=ramp, bands=bands or DEFAULT_BANDS)
    pattern = getattr(args, "procedural", None)
    center = bool(getattr(args, "procedural_center", False))
    if center and not pattern:
        raise InputError("--procedural-center needs --procedural PATTERN")
    if pattern:
        if shading == "cel":
            options.update(procedural=pattern, procedural_center=center)
        else:
            shading = "procedural"
            options.update(pattern=pattern, center=center)
    args.shading = shading
    args.shading_options = options
    outline = getattr(args, "outline", None) or "none"
    args.outline = None if outline == "none" else outline
    args.outline_options = ({} if args.outline is None else
                            {"width": getattr(args, "outline_width", DEFAULT_OUTLINE_WIDTH),
                             "threshold": getattr(args, "outline_threshold", DEFAULT_OUTLINE_THRESHOLD)})
    if args.outline is not None:
        from ..render.cel import check_outline_width

        check_outline_width(args.outline_options["width"])  # before the mesh is read
    post = getattr(args, "post", None)
    args.post = parse_ops(post) if post else None
    args._course_passes = True


def register(sub) -> None:
    fmt = argparse.ArgumentDefaultsHelpFormatter
    p = sub.add_parser(
        "filter", help="3x3 image filters and colour conversions (blur, sobel, sepia, ...)",
        description="Apply the course's 3x3 filters and colour conversions to an image, in order. "
                    "blur is the course's 1 2 1 / 2 1 2 / 1 2 1 / 13 kernel, exactly as written. "
                    "8/16-bit images are read as [0, 1] and clamped after each op; float images "
                    "(EXR, float TIFF) are filtered unclamped. Alpha passes through.",
        formatter_class=fmt)
    p.add_argument("image", metavar="IMAGE", type=Path, help="input image (PNG, TIFF, EXR)")
    p.add_argument("--op", dest="ops", required=True, metavar="OP[,OP...]", default=argparse.SUPPRESS,
                   help=f"ops applied in order: {', '.join(FILTER_OPS)}")
    p.add_argument("--iterations", type=int_in(1, MAX_ITERATIONS), default=1, metavar="N",
                   help="times each 3x3 filter is applied (colour conversions run once)")
    p.add_argument("--edge", choices=EDGE_MODES, default=DEFAULT_EDGE,
                   help="image border: wrap (tileable), clamp (repeat the edge), mirror (d c b | a b c d), "
                        "reflect (d c b a | a b c d)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUT", default=argparse.SUPPRESS,
                   help="output image; same bit depth as the input (.png/.tif for 8/16-bit, .exr/.tif for float)")
    p.add_argument("-f", "--force", action="store_true", help="overwrite OUT if it exists")
    p.set_defaults(func=run_filter)

    b = sub.add_parser(
        "bake", help="bake a procedural pattern into a texture over a mesh's UVs",
        description="Render one of the course's procedural patterns (evaluated at each surface "
                    "point's object-space position) into a texture over the mesh's UV atlas, "
                    "with the charts padded so bilinear sampling shows no seams. The PNG holds "
                    "sRGB colour, ready to be a glTF base colour texture.",
        formatter_class=fmt)
    b.add_argument("mesh", metavar="MESH", type=Path, help="mesh with UVs (OBJ, PLY, glTF, GLB)")
    b.add_argument("--pattern", choices=PATTERNS, default=DEFAULT_PATTERN, help="procedural pattern")
    b.add_argument("--size", type=int_in(1, 8192), default=DEFAULT_BAKE_SIZE, metavar="N", help="texture size in texels")
    b.add_argument("--padding", type=int_in(0, 256), default=DEFAULT_PADDING, metavar="PX",
                   help="texels filled around each UV chart")
    b.add_argument("--center", action="store_true",
                   help="centre the pattern on the mesh's bounding box instead of its object-space origin")
    b.add_argument("-o", "--output", type=Path, required=True, metavar="OUT", default=argparse.SUPPRESS,
                   help="output PNG")
    b.add_argument("--glb", type=Path, metavar="OUT.glb", default=argparse.SUPPRESS,
                   help="also write the mesh as glTF (.glb/.gltf) with the baked texture as its base colour "
                        "(replacing the input's materials); a mesh without UVs is then unwrapped with xatlas")
    b.add_argument("-f", "--force", action="store_true", help="overwrite OUT if it exists")
    b.set_defaults(func=run_bake)


def run_filter(args) -> int:
    from ..maps.filters import apply_filters, parse_ops
    from ..io.images import read_image, write_image
    from ..io.outputs import check_output

    ops = parse_ops(args.ops)
    check_output(args.output, force=args.force, inputs=[args.image])  # fail before the work
    image = read_image(args.image)
    out = apply_filters(image, ops, iterations=args.iterations, edge=args.edge, name=str(args.image))
    write_image(args.output, out, force=args.force, inputs=[args.image])
    h, w = out.shape[:2]
    channels = 1 if out.ndim == 2 else out.shape[2]
    print(f"wrote {args.output} ({w}x{h}, {channels} channel{'s' if channels > 1 else ''}, {out.dtype}; "
          f"{','.join(ops)}{f' x{args.iterations}' if args.iterations > 1 else ''})", file=sys.stderr)
    return 0


def run_bake(args) -> int:
    import numpy as np

    from ..bake.pattern import bake_pattern
    from ..io.images import write_image
    from ..io.meshio import load_mesh
    from ..io.outputs import check_output

    if args.output.suffix.lower() != ".png":
        raise InputError(f"{args.output}: the baked texture is written as .png")
    check_output(args.output, force=args.force, inputs=[args.mesh])
    glb = getattr(args, "glb", None)
    if glb is not None:
        if glb.suffix.lower() not in (".glb", ".gltf"):
            raise InputError(f"{glb}: --glb output must end in .glb or .gltf")
        if glb.resolve() == args.output.resolve():
            raise InputError(f"{glb}: --glb and -o name the same file")
        check_output(glb, force=args.force, inputs=[args.mesh])
    mesh = load_mesh(args.mesh)
    prims = list(mesh.primitives)
    missing = [i for i, p in enumerate(prims) if p.uvs is None]
    if missing and glb is None:
        raise InputError(f"{args.mesh}: {'mesh' if len(prims) == 1 else f'primitive {missing[0]}'} has no "
                         "texture coordinates to bake into; add --glb OUT.glb to unwrap it (xatlas) and "
                         "write the mesh with its new UVs, or unwrap it first")
    if missing:
        from ..mesh.unwrap import unwrap

        for i in missing:
            prims[i] = unwrap(prims[i])
        print(f"bumpkit: {args.mesh}: no UVs; unwrapped {len(missing)} primitive"
              f"{'s' if len(missing) > 1 else ''} with xatlas (the UVs go into {glb})", file=sys.stderr)
    # every primitive goes into the one texture (one shared UV atlas)
    offsets = np.cumsum([0] + [p.n_vertices for p in prims[:-1]])
    positions = np.concatenate([p.positions for p in prims])
    uvs = np.concatenate([p.uvs for p in prims])
    triangles = np.concatenate([p.triangles + o for p, o in zip(prims, offsets)])
    result = bake_pattern(positions, uvs, triangles, args.pattern, size=args.size, padding=args.padding,
                          center=args.center, name=str(args.mesh))
    if glb is not None:
        from ..bake.pattern import with_base_colour_texture
        from ..io.gltf_write import write_glb

        # the glTF first: it is the output that can still be refused (e.g. invalid attributes)
        write_glb(glb, with_base_colour_texture(prims, result.image, name=f"bumpkit {args.pattern}"),
                  force=args.force, inputs=[args.mesh])
    write_image(args.output, result.image, force=args.force, inputs=[args.mesh])
    print(f"wrote {args.output} ({args.size}x{args.size} {args.pattern}, "
          f"{100.0 * result.coverage.mean():.1f}% of texels inside charts)"
          + (f" and {glb}" if glb is not None else ""), file=sys.stderr)
    return 0
