"""The course's flags of ``bumpkit render``: cel shading, outlines, procedural textures, post ops.

The choices and defaults are the library's (bumpkit.render.cel and friends).
"""

from __future__ import annotations

import argparse

from .argtypes import UsageError, int_in, op_list, positive_float
from ..maps.filters import OPS as FILTER_OPS
from ..maps.patterns import PATTERNS
from ..render.cel import (DEFAULT_BANDS, DEFAULT_OUTLINE, DEFAULT_OUTLINE_THRESHOLD, DEFAULT_OUTLINE_WIDTH,
                          DEFAULT_RAMP, OUTLINE_METHODS, RAMP_KINDS)
from ..io.images import read_image
from ..io.outputs import check_output
from ..render.cel import check_outline_width

# bumpkit render's course flags (bumpkit.render.cel)
SHADINGS = ("auto", "pbr", "standard", "cel")
RAMPS = RAMP_KINDS
OUTLINES = OUTLINE_METHODS


def add_course_options(parser) -> None:
    """The course's flags for ``bumpkit render``: cel shading, outlines, procedural textures, post ops."""
    g = parser.add_argument_group("course techniques (cel shading, outlines, procedural textures, post-processing)")
    g.add_argument("--shading", choices=SHADINGS, default="auto",
                   help="pbr: the glTF metallic-roughness BRDF lit by an environment (--env), tone mapped, "
                        "as glTF viewers show it; standard: the course's key/fill lights and Blinn-Phong; "
                        "cel: ambient + diffuse through a 1D ramp, no specular; auto: pbr for a glTF file "
                        "with a metallic-roughness material, else standard")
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
    g.add_argument("--post", metavar="OP[,OP...]", type=op_list(FILTER_OPS), default=argparse.SUPPRESS,
                   help=f"post-process the frame on the GPU, in order: {', '.join(FILTER_OPS)}; "
                        "3x3 filters flatten a transparent background to black")
    render = parser.get_default("func")
    if render is not None:
        def run_with_course_flags(args):
            course_pass_options(args)  # contradicting flags fail before the mesh is read
            return render(args)

        parser.set_defaults(func=run_with_course_flags)


def course_pass_options(args) -> None:
    """Turn the course flags into the pipeline's pass arguments, set on ``args``.

    Sets ``args.shading`` (pipeline mode), ``shading_options``, ``outline``,
    ``outline_options`` and ``post``; raises UsageError for flags that contradict.
    """
    if getattr(args, "_course_passes", False):
        return
    shading = getattr(args, "shading", None) or "standard"
    ramp_flag, bands = getattr(args, "ramp", None), getattr(args, "bands", None)
    if shading != "cel" and (ramp_flag is not None or bands is not None):
        raise UsageError("--ramp" if ramp_flag is not None else "--bands",
                         "--ramp and --bands shape the cel ramp: add --shading cel")
    options: dict = {}
    if shading == "cel":
        ramp = ramp_flag or DEFAULT_RAMP
        if ramp.lower() not in RAMPS:

            if bands is not None:
                raise UsageError("--bands", "applies to --ramp bands, not to a ramp image")
            check_output(args.output, force=getattr(args, "force", False), inputs=[ramp])
            ramp = read_image(ramp)
        elif bands is not None and ramp.lower() != "bands":
            raise UsageError("--bands", "applies to --ramp bands, not to --ramp classic")
        options.update(ramp=ramp, bands=bands or DEFAULT_BANDS)
    pattern = getattr(args, "procedural", None)
    center = bool(getattr(args, "procedural_center", False))
    if center and not pattern:
        raise UsageError("--procedural-center", "needs --procedural PATTERN")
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

        check_outline_width(args.outline_options["width"])  # before the mesh is read
    post = getattr(args, "post", None)
    args.post = list(post) if post else None
    args._course_passes = True
