"""``bumpkit tangents``: a mesh -> glTF 2.0 with MikkTSpace tangents."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ..errors import OutputError
from .argtypes import add_max_pixels
from ..io.gltf_write import normal_map_bytes, write_glb
from ..io.meshio import load_mesh
from ..io.outputs import check_output
from ..mesh.tangents.compute import DEFAULT_METHOD, METHODS
from ..mesh.tangents.primitive import primitive_tangents
from .options import add_external_uris
from .pack import add_pack_flag, check_pack_output, pack_output

GLTF_SUFFIXES = (".glb", ".gltf")


def register(subparsers) -> None:

    p = subparsers.add_parser(
        "tangents", help="compute tangents and write glTF 2.0 (.glb/.gltf)",
        description="Read a mesh (OBJ, PLY, STL, glTF, GLB), compute per-vertex tangents "
                    "(MikkTSpace by default, as normal-map bakers do) and write glTF 2.0 with "
                    "POSITION, NORMAL, TEXCOORD_0, TANGENT and indices. Vertices are split only "
                    "where the tangent frame needs it. A glTF input keeps its materials, textures, "
                    "nodes and animations. A mesh without UVs is unwrapped with xatlas first.")
    p.add_argument("mesh", metavar="MESH", help="input mesh (.obj .ply .stl .glb .gltf)")
    p.add_argument("-o", "--output", metavar="OUT",
                   help="output .glb or .gltf (default: MESH with suffix .glb; "
                        "MESH_tangents.glb/.gltf for glTF input)")
    p.add_argument("--normal-map", metavar="N.png",
                   help="PNG/JPEG tangent-space normal map (OpenGL convention, +Y up) to embed as "
                        "the material's normalTexture")
    p.add_argument("--method", choices=METHODS, default=DEFAULT_METHOD,
                   help="tangent algorithm: mikktspace (matches bakers and glTF viewers) or lengyel "
                        "(the classic per-vertex accumulation)")
    p.add_argument("--recompute-normals", action="store_true",
                   help="ignore the file's normals and compute angle-weighted smooth normals")
    p.add_argument("--no-unwrap", action="store_true",
                   help="fail on a mesh without UVs instead of unwrapping it with xatlas")
    add_pack_flag(p, "the output")
    add_max_pixels(p)
    p.add_argument("-f", "--force", action="store_true", help="overwrite an existing output")
    add_external_uris(p)
    p.set_defaults(func=run_tangents)


def default_tangents_output(mesh: Path) -> Path:
    """mesh.obj -> mesh.glb; a glTF input gets a _tangents suffix so it is never the output."""
    if mesh.suffix.lower() in GLTF_SUFFIXES:
        return mesh.with_name(f"{mesh.stem}_tangents{mesh.suffix}")
    return mesh.with_suffix(".glb")


def _normal_texcoord(mesh, prim) -> int:
    """The UV set an existing normalTexture of the primitive's glTF material samples."""
    doc = mesh.document
    if doc is None or not isinstance(prim.material, int) or prim.material >= len(doc.materials or []):
        return 0
    tex = doc.materials[prim.material].normalTexture
    return int(tex.texCoord or 0) if tex is not None else 0


def run_tangents(args) -> int:

    start = time.perf_counter()
    src = Path(args.mesh)
    out = Path(args.output) if args.output else default_tangents_output(src)
    if out.suffix.lower() not in GLTF_SUFFIXES:
        raise OutputError(f"{out}: output must be .glb or .gltf")
    check_pack_output(args, out)
    inputs = [src] + ([Path(args.normal_map)] if args.normal_map else [])
    check_output(out, force=args.force, inputs=inputs)  # refuse before the work
    if args.normal_map:
        normal_map = normal_map_bytes(args.normal_map)[0]  # check it before the work
    else:
        normal_map = None
    mesh = load_mesh(src, allow_external=args.allow_external_uris)
    prims, split, repaired, repaired_normals = [], 0, 0, 0
    for i, prim in enumerate(mesh.primitives):
        where = str(src) if len(mesh.primitives) == 1 else f"{src} (primitive {i} {prim.name!r})"
        uv_set = 0 if normal_map is not None else _normal_texcoord(mesh, prim)
        result, stats = primitive_tangents(prim, method=args.method, recompute_normals=args.recompute_normals,
                                           allow_unwrap=not args.no_unwrap, uv_set=uv_set, where=where)
        if stats.unwrapped:
            print(f"bumpkit: {where} has no UVs; unwrapped it with xatlas", file=sys.stderr)
        prims.append(result)
        split += stats.split_vertices
        repaired += stats.repaired_corners
        repaired_normals += stats.repaired_normals
    write_glb(out, prims, normal_map=normal_map, force=args.force, source=mesh, inputs=inputs)
    pack_output(args, out)
    elapsed = time.perf_counter() - start
    n_v = sum(p.n_vertices for p in prims)
    n_t = sum(p.n_triangles for p in prims)
    extra = f", {repaired_normals:,} normals repaired" if repaired_normals else ""
    print(f"{out}: {n_v:,} vertices, {n_t:,} triangles, {split:,} split vertices, "
          f"{repaired:,} repaired corners{extra} ({args.method}, {len(prims)} primitive"
          f"{'s' if len(prims) != 1 else ''}, {elapsed:.2f} s)", file=sys.stderr)
    return 0
