"""``bumpkit unwrap``: UVs from xatlas, every other vertex attribute carried along."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import OutputError
from .argtypes import int_in
from .options import add_external_uris
from ..io.gltf_write import shift_texcoords, write_glb
from ..io.meshio import load_mesh
from ..io.obj import write_obj
from ..io.outputs import check_output
from ..mesh.geometry import repair_normals
from ..mesh.unwrap import DEFAULT_PADDING, DEFAULT_RESOLUTION, PADDING_RANGE, RESOLUTION_RANGE, lightmap_uvs, unwrap


def register(subparsers) -> None:

    u = subparsers.add_parser(
        "unwrap", help="generate UVs with xatlas (glTF, GLB or OBJ output)",
        description="Cut a mesh into charts and pack them without overlap into the unit square "
                    "(xatlas). Existing UVs move to the second set (TEXCOORD_1), or, with "
                    "--lightmap, the new UVs go to TEXCOORD_1 and TEXCOORD_0 is kept. Every other "
                    "vertex attribute is carried along.")
    u.add_argument("mesh", metavar="MESH", help="input mesh (.obj .ply .stl .glb .gltf)")
    u.add_argument("-o", "--output", metavar="OUT",
                   help="output .glb, .gltf or .obj (default: MESH_unwrapped with the input's "
                        "suffix for OBJ/glTF, .glb otherwise)")
    u.add_argument("--lightmap", action="store_true",
                   help="write the atlas as TEXCOORD_1 (light-map UVs), keeping TEXCOORD_0")
    u.add_argument("--resolution", type=int_in(*RESOLUTION_RANGE), default=DEFAULT_RESOLUTION, metavar="TEXELS",
                   help="atlas resolution in texels the charts are packed for")
    u.add_argument("--padding", type=int_in(*PADDING_RANGE), default=DEFAULT_PADDING, metavar="TEXELS",
                   help="texels between charts")
    u.add_argument("-f", "--force", action="store_true", help="overwrite an existing output")
    add_external_uris(u)
    u.set_defaults(func=run_unwrap)


def default_unwrap_output(mesh: Path) -> Path:
    suffix = mesh.suffix if mesh.suffix.lower() in (".obj", ".glb", ".gltf") else ".glb"
    return mesh.with_name(f"{mesh.stem}_unwrapped{suffix}")


def run_unwrap(args) -> int:

    start = time.perf_counter()
    src = Path(args.mesh)
    out = Path(args.output) if args.output else default_unwrap_output(src)
    suffix = out.suffix.lower()
    if suffix not in (".glb", ".gltf", ".obj"):
        raise OutputError(f"{out}: output must be .glb, .gltf or .obj")
    if args.lightmap and suffix == ".obj":
        raise OutputError(f"{out}: OBJ has one UV set; write .glb/.gltf for --lightmap")
    check_output(out, force=args.force, inputs=[src])
    mesh = load_mesh(src, allow_external=args.allow_external_uris)
    op = lightmap_uvs if args.lightmap else unwrap
    prims, charts = [], 0
    for prim in mesh.primitives:
        if prim.normals is not None:
            prim.normals = repair_normals(prim.normals, prim.positions, prim.triangles)[0]
        result, info = op(prim, resolution=args.resolution, padding=args.padding, return_atlas=True)
        prims.append(result)
        charts += info.n_charts
        if info.overlapping_texels:
            print(f"bumpkit: warning: {src} ({prim.name}): xatlas left {info.overlapping_texels} texels "
                  "covered by two triangles", file=sys.stderr)
    if mesh.document is not None and not args.lightmap:
        # the file's textures were painted on the UVs that are now TEXCOORD_1
        shift_texcoords(mesh.document, [p.material for p in prims if isinstance(p.material, int)])
    if suffix == ".obj":
        write_obj(out, prims, force=args.force, inputs=[src])
    else:
        write_glb(out, prims, force=args.force, source=mesh, inputs=[src])
    print(f"{out}: {sum(p.n_vertices for p in prims):,} vertices, {sum(p.n_triangles for p in prims):,} "
          f"triangles, {charts:,} charts ({time.perf_counter() - start:.2f} s)", file=sys.stderr)
    return 0
