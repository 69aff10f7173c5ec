"""``bumpkit unwrap``: UVs from xatlas, every other vertex attribute carried along."""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

from ..errors import OutputError
from .argtypes import UsageError, add_max_pixels, int_in
from .options import add_external_uris
from ..io.gltf_write import shift_texcoords, write_glb
from ..io.meshio import load_mesh
from ..io.obj import write_obj
from ..io.outputs import check_output
from ..mesh.geometry import repair_normals
from ..mesh.model import FileMaterial
from ..mesh.unwrap import DEFAULT_PADDING, DEFAULT_RESOLUTION, PADDING_RANGE, RESOLUTION_RANGE, lightmap_uvs, unwrap


def register(subparsers) -> None:

    u = subparsers.add_parser(
        "unwrap", help="generate UVs with xatlas (glTF, GLB or OBJ output)",
        description="Cut a mesh into charts and pack them without overlap into the unit square "
                    "(xatlas). Existing UVs move to the second set (TEXCOORD_1) and the textures "
                    "painted on them follow, or, with --lightmap, the new UVs go to TEXCOORD_1 and "
                    "TEXCOORD_0 is kept. OBJ holds one UV set: a mesh that has UVs is written as "
                    ".glb by default, and -o OUT.obj needs --replace-uvs. Every other vertex "
                    "attribute is carried along.")
    u.add_argument("mesh", metavar="MESH", help="input mesh (.obj .ply .stl .glb .gltf)")
    u.add_argument("-o", "--output", metavar="OUT",
                   help="output .glb, .gltf or .obj (default: MESH_unwrapped with the input's "
                        "suffix for glTF and for OBJ without UVs, .glb otherwise)")
    u.add_argument("--lightmap", action="store_true",
                   help="write the atlas as TEXCOORD_1 (light-map UVs), keeping TEXCOORD_0")
    u.add_argument("--replace-uvs", action="store_true",
                   help="drop the mesh's own UVs: the atlas is the only UV set (default: off)")
    u.add_argument("--resolution", type=int_in(*RESOLUTION_RANGE), default=DEFAULT_RESOLUTION, metavar="TEXELS",
                   help="atlas resolution in texels the charts are packed for")
    u.add_argument("--padding", type=int_in(*PADDING_RANGE), default=DEFAULT_PADDING, metavar="TEXELS",
                   help="texels between charts")
    add_max_pixels(u)
    u.add_argument("-f", "--force", action="store_true", help="overwrite an existing output")
    add_external_uris(u)
    u.set_defaults(func=run_unwrap)


def default_unwrap_output(mesh: Path, *, has_uvs: bool = False) -> Path:
    """``MESH_unwrapped`` with the input's suffix for glTF, and for OBJ without UVs (OBJ holds
    one UV set: an OBJ with UVs gets .glb, which keeps them), .glb otherwise."""
    keep = (".glb", ".gltf") if has_uvs else (".obj", ".glb", ".gltf")
    suffix = mesh.suffix if mesh.suffix.lower() in keep else ".glb"
    return mesh.with_name(f"{mesh.stem}_unwrapped{suffix}")


def _check_suffix(out: Path, args) -> None:
    if out.suffix.lower() not in (".glb", ".gltf", ".obj"):
        raise OutputError(f"{out}: output must be .glb, .gltf or .obj")
    if args.lightmap and out.suffix.lower() == ".obj":
        raise OutputError(f"{out}: OBJ has one UV set; write .glb/.gltf for --lightmap")


def run_unwrap(args) -> int:

    start = time.perf_counter()
    src = Path(args.mesh)
    if args.lightmap and args.replace_uvs:
        raise UsageError("--replace-uvs", "not allowed with argument --lightmap (it keeps TEXCOORD_0)")
    out = Path(args.output) if args.output else None
    if out is not None:
        _check_suffix(out, args)
        check_output(out, force=args.force, inputs=[src])  # fail before the work
    mesh = load_mesh(src, allow_external=args.allow_external_uris)
    has_uvs = any(p.uvs is not None for p in mesh.primitives)
    if out is None:
        out = default_unwrap_output(src, has_uvs=has_uvs and not args.replace_uvs)
        _check_suffix(out, args)
        check_output(out, force=args.force, inputs=[src])
    if out.suffix.lower() == ".obj" and has_uvs and not args.replace_uvs:
        raise OutputError(f"{out}: OBJ holds one UV set and {src} has UVs already; write .glb or .gltf "
                          "to keep them as TEXCOORD_1 (or drop them with --replace-uvs)")
    if args.replace_uvs and has_uvs and any(
            isinstance(p.material, int) or getattr(p.material, "base_color_texture", None) is not None
            for p in mesh.primitives):
        print(f"bumpkit: warning: {src}: its textures are painted on the UVs --replace-uvs drops; "
              "they will not line up with the atlas", file=sys.stderr)
    op = lightmap_uvs if args.lightmap else unwrap
    prims, charts = [], 0
    moved: dict[int, object] = {}  # the file's materials, re-pointed at the UVs that became TEXCOORD_1
    for prim in mesh.primitives:
        if args.replace_uvs:
            prim.uvs = None
        if prim.normals is not None:
            prim.normals = repair_normals(prim.normals, prim.positions, prim.triangles)[0]
        result, info = op(prim, resolution=args.resolution, padding=args.padding, return_atlas=True)
        if isinstance(result.material, FileMaterial) and result.uvs1 is not None and not args.lightmap:
            key = id(result.material)
            moved.setdefault(key, dataclasses.replace(result.material, tex_coord=1))
            result.material = moved[key]
        prims.append(result)
        charts += info.n_charts
        if info.overlapping_texels:
            print(f"bumpkit: warning: {src} ({prim.name}): xatlas left {info.overlapping_texels} texels "
                  "covered by two triangles", file=sys.stderr)
    if mesh.document is not None and not args.lightmap and not args.replace_uvs:
        # the file's textures were painted on the UVs that are now TEXCOORD_1
        shift_texcoords(mesh.document, [p.material for p in prims if isinstance(p.material, int)])
    if out.suffix.lower() == ".obj":
        write_obj(out, prims, force=args.force, inputs=[src])
    else:
        write_glb(out, prims, force=args.force, source=mesh, inputs=[src])
    print(f"{out}: {sum(p.n_vertices for p in prims):,} vertices, {sum(p.n_triangles for p in prims):,} "
          f"triangles, {charts:,} charts; {_uv_sets(args, has_uvs, out)} "
          f"({time.perf_counter() - start:.2f} s)", file=sys.stderr)
    return 0


def _uv_sets(args, had_uvs: bool, out: Path) -> str:
    """What became of the UV sets, for the summary line."""
    if args.lightmap:
        return "atlas in TEXCOORD_1, TEXCOORD_0 kept" if had_uvs else "atlas in TEXCOORD_1"
    target = "the UVs" if out.suffix.lower() == ".obj" else "TEXCOORD_0"
    if args.replace_uvs and had_uvs:
        return f"atlas in {target}, the mesh's own UVs dropped (--replace-uvs)"
    if had_uvs:
        return "atlas in TEXCOORD_0, the mesh's own UVs kept as TEXCOORD_1"
    return f"atlas in {target}"
