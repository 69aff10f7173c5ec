"""``bumpkit bake``: maps baked over a mesh's UV atlas, from a high-poly mesh or a procedural pattern.

Two shapes, chosen by ``--high`` or ``--pattern``:

- ``bumpkit bake LOW --high HIGH -o OUT_DIR``: the high-poly's normals (tangent and object
  space), height and ambient occlusion baked into LOW's atlas, in LOW's MikkTSpace frame
  (:func:`bumpkit.bake.files.bake_files`); the maps go into OUT_DIR with bake.json.
- ``bumpkit bake MESH [--pattern P] -o OUT.png``: a procedural pattern baked into a texture
  (:func:`bumpkit.bake.pattern_atlas.bake_pattern`).

Thin layer: read -> bake -> write -> one summary line.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from ..bake.files import bake_files, output_paths
from ..bake.options import DEFAULTS as HIGH_DEFAULTS
from ..bake.options import MAPS, MAX_SAMPLES, MAX_SIZE, TANGENT_METHODS
from ..bake.groups import MATCH_MODES
from ..bake.projection import PROJECTIONS
from ..bake.pattern_atlas import DEFAULT_BAKE_SIZE, DEFAULT_PADDING, bake_pattern, with_base_colour_texture
from ..errors import InputError
from ..io.gltf_write import write_glb
from ..io.images import write_image
from ..io.meshio import load_mesh
from ..io.outputs import OutputSet, check_output
from ..maps.patterns import DEFAULT_PATTERN, PATTERNS
from ..mesh.scene import scene_arrays
from ..mesh.unwrap import unwrap
from ..progress import ProgressDisplay
from .argtypes import UsageError, add_max_pixels, distance, int_in, positive_float
from .options import add_external_uris
from .pack import add_pack_flag, check_pack_output, pack_output

#: Batch tasks of this command may render (the pattern bake): they need an OpenGL context.
USES_GL = True
#: In a batch recipe, --glb names an output (relative to the output root).
BATCH_OUTPUT_OPTIONS = ("glb",)
#: options that only the high-poly bake reads (refused with --pattern)
_HIGH_ONLY = ("maps", "name", "samples", "ray_front", "ray_back", "cage", "convention", "bits", "ao_rays",
              "ao_distance", "tangents", "unwrap", "projection", "cage_offset", "write_cage", "match",
              "low_suffix", "high_suffix", "group_rays", "curvature_distance", "thickness_distance",
              "ao_include_low")


def _maps(text: str) -> tuple:
    names = tuple(m.strip() for m in text.split(",") if m.strip())
    bad = [m for m in names if m not in MAPS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"{text!r}: choose a comma-separated list from {','.join(MAPS)}")
    return names


def _cage_offset(text: str) -> tuple:
    """'D' (a distance) or 'P%' (a share of LOW's bounding-box diagonal) -> (distance, share)."""
    if text.endswith("%"):
        return (None, positive_float(text[:-1]) / 100.0)
    return (distance(text), None)


def _group_rays(text: str) -> tuple:
    """'NAME=FRONT[,BACK]' -> (name, front, back or None)."""
    name, sep, rest = text.partition("=")
    parts = rest.split(",")
    if not sep or not name or len(parts) > 2:
        raise argparse.ArgumentTypeError(f"{text!r}: give NAME=FRONT or NAME=FRONT,BACK")
    return (name, distance(parts[0]), distance(parts[1]) if len(parts) == 2 else None)


def _padding(text: str) -> int:
    if text == "full":
        return -1
    return int_in(0, 256)(text)


def register(sub) -> None:
    fmt = argparse.ArgumentDefaultsHelpFormatter
    b = sub.add_parser(
        "bake", help="bake a high-poly mesh (--high) or a procedural pattern (--pattern) into maps over a mesh's UVs",
        usage="bumpkit bake LOW --high HIGH [--maps normal,ao,height,object-normal] [--size N] [--samples N]\n"
              "                    [--ray-front D] [--ray-back D | --cage CAGE] [--padding PX|full]\n"
              "                    [--convention opengl|directx] [--bits 8|16|32] -o OUT_DIR [--glb OUT.glb] [-f]\n"
              "       bumpkit bake MESH [--pattern P] [--size N] [--padding PX] [--center] -o OUT.png "
              "[--glb OUT.glb] [-f]",
        description="With --high: cast rays from LOW's surface (along its interpolated normal, or from "
                    "--cage towards it) to HIGH and bake, per texel of LOW's UV atlas, HIGH's normal in "
                    "LOW's own MikkTSpace tangent frame (the frame `bumpkit tangents` writes, so the map "
                    "is synced with the mesh), in object space, the signed height and ambient occlusion. "
                    "Maps go into OUT_DIR (normal, object_normal, ao, height; PNG, or EXR with --bits 32) "
                    "with bake.json (height range, ray distances). With --pattern (the default without "
                    "--high): render one of the course's procedural patterns into an sRGB PNG over MESH's "
                    "UV atlas. Both pad the charts so bilinear sampling shows no seams.",
        formatter_class=fmt)
    b.add_argument("mesh", metavar="LOW", type=Path, help="mesh with UVs (OBJ, PLY, STL, glTF, GLB)")
    b.add_argument("--high", type=Path, metavar="HIGH", default=None,
                   help="high-poly mesh to bake from (any format LOW may be)")
    b.add_argument("--maps", type=_maps, default=None, metavar="LIST",
                   help=f"with --high: maps to bake, from {','.join(MAPS)} (default: {','.join(HIGH_DEFAULTS.maps)})")
    b.add_argument("--pattern", choices=PATTERNS, default=None,
                   help=f"procedural pattern to bake instead (default without --high: {DEFAULT_PATTERN})")
    b.add_argument("--size", type=int_in(1, MAX_SIZE), default=None, metavar="N",
                   help=f"texture size in texels (default: {HIGH_DEFAULTS.size} with --high, "
                        f"{DEFAULT_BAKE_SIZE} for a pattern)")
    b.add_argument("--samples", type=int_in(1, MAX_SAMPLES), default=None, metavar="N",
                   help=f"rays per texel, averaged (default: {HIGH_DEFAULTS.samples})")
    b.add_argument("--ray-front", type=distance, default=None, metavar="D",
                   help="how far rays look outwards from LOW (default: from the bounding boxes, printed)")
    rays = b.add_mutually_exclusive_group()
    rays.add_argument("--ray-back", type=distance, default=None, metavar="D",
                      help="how far rays look inwards (default: as --ray-front)")
    rays.add_argument("--cage", type=Path, default=None, metavar="CAGE",
                      help="cage mesh with LOW's vertices and triangles: rays start on it, towards LOW")
    b.add_argument("--projection", choices=PROJECTIONS, default=None,
                   help="ray directions: averaged (LOW's normals averaged where its vertices coincide: no gaps "
                        "at hard edges; the maps still use LOW's own normals) or mesh-normals "
                        f"(default: {HIGH_DEFAULTS.projection})")
    rays.add_argument("--cage-offset", type=_cage_offset, default=None, metavar="D|P%",
                      help="an automatic cage: LOW pushed out by D (or P%% of its bounding-box diagonal) along "
                           "the projection directions; rays start on it, towards LOW")
    b.add_argument("--name", default=None, metavar="PATTERN",
                   help="the maps' file names: <map> is the map (normal, ao, ...), <UDIM> the tile of a UDIM "
                        "layout (default: <map>, or <map>.<UDIM> for UDIM tiles: normal.1001.png)")
    b.add_argument("--write-cage", type=Path, default=None, metavar="CAGE.glb",
                   help="with --cage-offset: write the cage (LOW's topology; --cage takes it back)")
    b.add_argument("--match", choices=MATCH_MODES, default=None,
                   help="bake groups: names (LOW part NAME_low bakes only from HIGH part NAME_high), none (every "
                        "LOW part from all of HIGH), auto (names when both files hold several named parts) "
                        f"(default: {HIGH_DEFAULTS.match})")
    b.add_argument("--low-suffix", default=None, metavar="S",
                   help="LOW part-name suffix for --match names (default: _low or _lo, any case)")
    b.add_argument("--high-suffix", default=None, metavar="S",
                   help="HIGH part-name suffix for --match names (default: _high or _hi, any case)")
    b.add_argument("--group-rays", type=_group_rays, action="append", default=None, metavar="NAME=F[,B]",
                   help="ray distances front (and back) of one bake group, by its base name (repeatable)")
    b.add_argument("--padding", type=_padding, default=None, metavar="PX",
                   help=f"texels filled around each UV chart, or 'full' for the whole image (default: "
                        f"{HIGH_DEFAULTS.padding} with --high, {DEFAULT_PADDING} for a pattern)")
    b.add_argument("--convention", choices=("opengl", "directx"), default=None,
                   help=f"normal-map green channel (default: {HIGH_DEFAULTS.convention}, as glTF)")
    b.add_argument("--bits", type=int, choices=(8, 16, 32), default=None,
                   help=f"bits per channel; 32 writes float EXR (default: {HIGH_DEFAULTS.bits})")
    b.add_argument("--ao-rays", type=int_in(1, 1024), default=None, metavar="N",
                   help=f"hemisphere rays per texel for ao (default: {HIGH_DEFAULTS.ao_rays})")
    b.add_argument("--ao-distance", type=distance, default=None, metavar="D",
                   help="how far AO rays look for occluders (default: a quarter of HIGH's diagonal)")
    b.add_argument("--ao-include-low", choices=("off", "on"), default=None,
                   help="with bake groups: AO (and bent-normal) rays see the other groups' HIGH parts too "
                        "(default: off, each group's own)")
    b.add_argument("--curvature-distance", type=distance, default=None, metavar="D",
                   help="curvature: mean curvature H is written as 0.5 + 0.5 clip(H D, -1, 1) (a sphere of radius D "
                        "is white; default: 1%% of HIGH's diagonal)")
    b.add_argument("--thickness-distance", type=distance, default=None, metavar="D",
                   help="thickness: how far the inward rays look, the map's 1 (default: the AO distance)")
    b.add_argument("--tangents", choices=TANGENT_METHODS, default=None,
                   help="LOW's tangent frame: mikktspace (what `bumpkit tangents` writes), lengyel, or "
                        f"the file's own (default: {HIGH_DEFAULTS.tangents})")
    b.add_argument("--unwrap", action="store_true", default=None,
                   help="give a LOW without UVs an xatlas unwrap (write it with --glb: the maps need its UVs)")
    b.add_argument("--center", action="store_true",
                   help="pattern: centre it on the mesh's bounding box instead of its object-space origin")
    b.add_argument("-o", "--output", type=Path, required=True, metavar="OUT", default=argparse.SUPPRESS,
                   help="output directory (--high) or PNG (pattern)")
    b.add_argument("--glb", type=Path, metavar="OUT.glb", default=argparse.SUPPRESS,
                   help="also write the mesh as glTF (.glb/.gltf): with --high, LOW with its tangents, the "
                        "normal map as normalTexture and AO as occlusionTexture; with a pattern, the texture "
                        "as base colour (a mesh without UVs is then unwrapped with xatlas)")
    add_pack_flag(b, "the --glb output")
    add_max_pixels(b)
    b.add_argument("-f", "--force", action="store_true", help="overwrite existing outputs")
    add_external_uris(b)
    b.set_defaults(func=run_bake)


def run_bake(args) -> int:
    if args.high is not None:
        if args.pattern is not None:
            raise UsageError("--pattern", "--high and --pattern are two kinds of bake: give one")
        if args.center:
            raise UsageError("--center", "applies to a pattern bake, not to --high")
        return run_high_bake(args)
    given = [name for name in _HIGH_ONLY if getattr(args, name, None) is not None]
    if given:
        flag = f"--{given[0].replace('_', '-')}"
        raise UsageError(flag, "needs --high HIGH (a high-poly bake)")
    return run_pattern_bake(args)


class _LazyProgress:
    """A :class:`bumpkit.progress.ProgressDisplay` that appears with the first rows baked
    (a bake refused before its work, e.g. an existing output, prints only its error)."""

    def __init__(self, label: str):
        self.label = label
        self.display = None

    def __call__(self, done, total=None, **counts) -> None:
        if self.display is None:
            self.display = ProgressDisplay(self.label, total).__enter__()
        self.display(done, total, **counts)

    def close(self) -> None:
        if self.display is not None:
            self.display.close()


def _high_options(args):
    chosen = {"maps": args.maps, "size": args.size, "samples": args.samples, "ray_front": args.ray_front,
              "ray_back": args.ray_back, "padding": args.padding, "convention": args.convention,
              "bits": args.bits, "ao_rays": args.ao_rays, "ao_distance": args.ao_distance,
              "tangents": args.tangents, "unwrap": args.unwrap, "projection": args.projection,
              "match": args.match, "low_suffix": args.low_suffix, "high_suffix": args.high_suffix,
              "group_rays": tuple(args.group_rays) if args.group_rays else None,
              "curvature_distance": args.curvature_distance, "thickness_distance": args.thickness_distance,
              "ao_include_low": None if args.ao_include_low is None else args.ao_include_low == "on"}
    if args.cage_offset is not None:
        chosen["cage_offset"], chosen["cage_share"] = args.cage_offset
    return dataclasses.replace(HIGH_DEFAULTS, **{k: v for k, v in chosen.items() if v is not None})


def batch_outputs(args) -> list[Path]:
    """The files a batch task writes: the maps and bake.json (--high) or the texture, and --glb."""
    glb = getattr(args, "glb", None)
    files = list(output_paths(args.output, _high_options(args)).values()) if args.high is not None else [args.output]
    return files + ([glb] if glb is not None else [])


def run_high_bake(args) -> int:
    options = _high_options(args)
    glb = getattr(args, "glb", None)
    if args.write_cage is not None and args.cage_offset is None:
        raise UsageError("--write-cage", "writes the automatic cage: add --cage-offset D (or P%)")
    if options.unwrap and glb is None:
        raise UsageError("--unwrap", "makes new UVs for LOW: add --glb OUT.glb so the maps come with them")
    check_pack_output(args, glb)
    progress = _LazyProgress(f"bake {args.mesh.name} (texel rows)")
    try:
        result, written = bake_files(args.mesh, args.high, args.output, options, cage_path=args.cage, glb=glb,
                                     force=args.force, progress=progress, allow_external=args.allow_external_uris,
                                     write_cage=args.write_cage, name=args.name)
    finally:
        progress.close()
    pack_output(args, written.get("glb"))
    if isinstance(result, dict):  # a UDIM layout: one image per tile and map
        for tile, r in result.items():
            for line in r.warnings:
                print(f"bumpkit: warning: UDIM {tile}: {line}", file=sys.stderr)
            print(f"bumpkit: UDIM {tile}: {r.rays / 1e6:.2f} M rays, {r.missed_texels} texels missed, rays front "
                  f"{r.ray_front:.4g}, back {r.ray_back:.4g} [{r.seconds:.1f} s]", file=sys.stderr)
        print(f"wrote {args.output}/ ({len(written) - 1} maps of the UDIM tiles {', '.join(map(str, result))}, "
              f"{written['report'].name}; {options.size}x{options.size} each)", file=sys.stderr)
        return 0
    for line in result.warnings:
        hint = " (--ray-front/--ray-back)" if "ray distances" in line else ""
        print(f"bumpkit: warning: {line}{hint}", file=sys.stderr)
    for line in result.notes:
        print(f"bumpkit: {line}", file=sys.stderr)
    for g in result.groups:
        share = 100.0 * g["missed_rays"] / g["rays"] if g["rays"] else 0.0
        print(f"bumpkit: group {g['name']!r} ({', '.join(g['low'])} <- {', '.join(g['high'])}): {g['texels']} texels, "
              f"{share:.1f}% of rays missed, rays front {g['ray_front']:.4g}, back {g['ray_back']:.4g}",
              file=sys.stderr)
    lo, hi = result.height_range
    mrays = result.rays / max(result.seconds, 1e-9) / 1e6
    print(f"bumpkit: rays front {result.ray_front:.4g}, back {result.ray_back:.4g}"
          + (f"; height range {lo:.6g} .. {hi:.6g}" if result.height is not None else ""), file=sys.stderr)
    names = ", ".join(p.name for k, p in written.items() if k not in ("report", "glb"))
    print(f"wrote {args.output}/ ({names}, {written['report'].name}; {options.size}x{options.size}, "
          f"{options.samples} samples, {result.rays / 1e6:.2f} M rays at {mrays:.2f} M/s, "
          f"{result.missed_texels} texels missed) [{result.seconds:.1f} s]"
          + (f" and {written['glb']}" if "glb" in written else "")
          + (f", cage {written['cage']}" if "cage" in written else ""), file=sys.stderr)
    return 0


def run_pattern_bake(args) -> int:
    pattern = args.pattern or DEFAULT_PATTERN
    size = args.size if args.size is not None else DEFAULT_BAKE_SIZE
    padding = args.padding if args.padding is not None else DEFAULT_PADDING
    if padding < 0:
        raise UsageError("--padding", "full applies to a high-poly bake (--high)")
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
    check_pack_output(args, glb)
    mesh = load_mesh(args.mesh, allow_external=args.allow_external_uris)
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
    # every primitive goes into the one texture (one shared UV atlas), in its own object space
    atlas = scene_arrays(prims, where=str(args.mesh))
    result = bake_pattern(atlas.positions, atlas.uvs, atlas.triangles, pattern, size=size, padding=padding,
                          center=args.center, name=str(args.mesh))
    with OutputSet(force=args.force, inputs=[args.mesh]) as outputs:  # the image and GLB together, or neither
        if glb is not None:
            staged = outputs.stage(glb)
            write_glb(staged, with_base_colour_texture(prims, result.image, name=f"bumpkit {pattern}"),
                      force=args.force, inputs=[args.mesh])
            pack_output(args, staged)  # packed before it is published
        write_image(outputs.stage(args.output), result.image, force=args.force, inputs=[args.mesh])
    print(f"wrote {args.output} ({size}x{size} {pattern}, "
          f"{100.0 * result.coverage.mean():.1f}% of texels inside charts)"
          + (f" and {glb}" if glb is not None else ""), file=sys.stderr)
    return 0
