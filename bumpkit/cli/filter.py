"""``bumpkit filter``: the course's 3x3 filters and colour conversions on an image.

Thin layer: read -> library call -> write -> one summary line on stderr. The choices and
defaults are the library's (bumpkit.maps.filters).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..maps.filters import DEFAULT_EDGE, EDGE_MODES, OPS as FILTER_OPS
from .argtypes import add_max_pixels, int_in, op_list
from ..io.images import read_image, write_image
from ..io.outputs import check_output
from ..maps.filters import apply_filters

MAX_ITERATIONS = 1000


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
    p.add_argument("--op", dest="ops", type=op_list(FILTER_OPS), required=True, metavar="OP[,OP...]",
                   default=argparse.SUPPRESS,
                   help=f"ops applied in order: {', '.join(FILTER_OPS)}")
    p.add_argument("--iterations", type=int_in(1, MAX_ITERATIONS), default=1, metavar="N",
                   help="times each 3x3 filter is applied (colour conversions run once)")
    p.add_argument("--edge", choices=EDGE_MODES, default=DEFAULT_EDGE,
                   help="image border: wrap (tileable), clamp (repeat the edge), mirror (d c b | a b c d), "
                        "reflect (d c b a | a b c d)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="OUT", default=argparse.SUPPRESS,
                   help="output image; same bit depth as the input (.png/.tif for 8/16-bit, also .jpg or lossless "
                        ".webp for 8-bit, .exr/.tif for float)")
    add_max_pixels(p)
    p.add_argument("-f", "--force", action="store_true", help="overwrite OUT if it exists")
    p.set_defaults(func=run_filter)


def run_filter(args) -> int:
    ops = args.ops
    check_output(args.output, force=args.force, inputs=[args.image])  # fail before the work
    image = read_image(args.image)
    out = apply_filters(image, ops, iterations=args.iterations, edge=args.edge, name=str(args.image))
    write_image(args.output, out, force=args.force, inputs=[args.image])
    h, w = out.shape[:2]
    channels = 1 if out.ndim == 2 else out.shape[2]
    print(f"wrote {args.output} ({w}x{h}, {channels} channel{'s' if channels > 1 else ''}, {out.dtype}; "
          f"{','.join(ops)}{f' x{args.iterations}' if args.iterations > 1 else ''})", file=sys.stderr)
    return 0
