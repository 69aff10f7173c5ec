"""``bumpkit bake``: a procedural pattern baked into a texture over a mesh's UV atlas.

Thin layer: read -> :func:`bumpkit.bake.pattern.bake_pattern` -> write -> one summary line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import InputError
from ..bake.pattern import DEFAULT_BAKE_SIZE, DEFAULT_PADDING
from ..maps.patterns import DEFAULT_PATTERN, PATTERNS
from .argtypes import int_in
from ..bake.pattern import bake_pattern, with_base_colour_texture
from ..io.gltf_write import write_glb
from ..io.images import write_image
from ..io.meshio import load_mesh
from ..io.outputs import check_output
from ..mesh.unwrap import unwrap



def register(sub) -> None:
    fmt = argparse.ArgumentDefaultsHelpFormatter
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


def run_bake(args) -> int:
    import numpy as np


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

        # the glTF first: it is the output that can still be refused (e.g. invalid attributes)
        write_glb(glb, with_base_colour_texture(prims, result.image, name=f"bumpkit {args.pattern}"),
                  force=args.force, inputs=[args.mesh])
    write_image(args.output, result.image, force=args.force, inputs=[args.mesh])
    print(f"wrote {args.output} ({args.size}x{args.size} {args.pattern}, "
          f"{100.0 * result.coverage.mean():.1f}% of texels inside charts)"
          + (f" and {glb}" if glb is not None else ""), file=sys.stderr)
    return 0
