"""``bumpkit render``: a mesh with its special maps and the course's techniques, headless.

Thin layer: read the mesh and maps -> bumpkit.render -> write -> one summary line on stderr. Heavy modules are
imported inside the run functions.

Passes plug in through :func:`pass_options`: it turns the parsed flags into the
``shading`` / ``outline`` / ``post`` arguments of
:func:`bumpkit.render.pipeline.render_scene`; flags for other shading modes,
outlines and post ops are added to the parser in :func:`register` and read there.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from ..render import defaults as D
from .argtypes import (UsageError, add_max_pixels, add_max_triangles, camera_view, finite_float, image_size,
                       int_in, msaa_samples, nonneg_float, unit_float, vector3)
from .options import add_external_uris
from .render_course import add_course_options, course_pass_options
from ..errors import InputError
from ..io.animation import ANIMATION_SUFFIXES, write_animation
from ..io.images import read_image, write_image
from ..io.meshio import load_mesh
from ..io.outputs import check_output
from ..render.camera import parse_view
from ..render.context import get_context
from ..render.materials import Material, check_material
from ..render.pipeline import render_mesh
from ..render.environment import load_environment
from ..render.pbr_render import default_look, render_pbr
from ..render.prepare import prepare_file
from ..render.tonemap import AUTO_PERCENTILE, AUTO_TARGET, DEFAULT_TONEMAP, TONEMAPS
from ..render.frame import Light
from ..render.targets import parse_size
from ..maps.colour import linear_to_srgb, srgb_to_linear
from ..progress import ProgressDisplay

_FMT = argparse.ArgumentDefaultsHelpFormatter
#: Batch tasks of this command render: they need an OpenGL context.
USES_GL = True
BITS_DEFAULT = 8
INTEGER_SUFFIXES = (".png",)
EIGHT_BIT_SUFFIXES = (".jpg", ".jpeg", ".webp")  # 8-bit sRGB only; JPEG is flattened over black
FLOAT_SUFFIXES = (".exr", ".tif", ".tiff")


def _add_view_options(p, *, default_size: str) -> None:
    p.add_argument("--light", metavar="X,Y,Z", type=vector3(nonzero=True), default=None,
                   help="direction towards one directional light fixed in world space (default: a key "
                        "light above right of the camera and a fill from its lower left, turning with "
                        "the view, so every view shows the surface)")
    p.add_argument("--size", metavar="W[xH]", type=image_size, default=default_size, help="image size in pixels")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "render", formatter_class=_FMT,
        help="render a mesh with its special maps (normal, displacement, light, gloss, alpha, emissive)",
        description="Render MESH headlessly (OpenGL through EGL) with the maps given as flags or "
                    "found in its glTF material; flags override the material. Meshes without "
                    "tangents get MikkTSpace tangents (with a notice). Several --view flags give "
                    "one image with the views side by side.")
    p.add_argument("mesh", metavar="MESH", help="mesh file (.glb/.gltf/.obj/.ply/...)")
    p.add_argument("-o", "--output", required=True, metavar="OUT.png",
                   help="output image: RGBA PNG or lossless WebP (sRGB), JPEG (sRGB over black, "
                        "no alpha), or .exr/.tif for --bits 32 (linear float)")
    p.add_argument("--bits", type=int, choices=(8, 16, 32), default=BITS_DEFAULT,
                   help="8 or 16: sRGB PNG; 32: linear float EXR/TIFF")
    add_max_pixels(p)
    add_max_triangles(p)
    p.add_argument("-f", "--force", action="store_true", help="overwrite an existing output")
    add_external_uris(p)
    maps = p.add_argument_group("maps (override the mesh's material)")
    maps.add_argument("--base", metavar="IMG", help="base colour map (sRGB)")
    maps.add_argument("--base-color", metavar="R,G,B", type=vector3(lo=0.0, hi=1.0),
                      help="base colour factor (linear, each in [0, 1])")
    maps.add_argument("--normal-map", metavar="IMG", help="tangent-space normal map")
    maps.add_argument("--normal-convention", choices=("opengl", "directx"), default=None,
                      help="green channel convention of --normal-map (default: opengl, glTF's)")
    maps.add_argument("--normal-scale", type=finite_float, default=None, metavar="S",
                      help="normal map x/y scale (glTF normalTexture.scale; default: the material's, else 1)")
    maps.add_argument("--height", metavar="IMG", help="height map for --displace")
    maps.add_argument("--displace", type=finite_float, metavar="S", default=None,
                      help="displace along the normal by height x S (world units; height in [0, 1])")
    maps.add_argument("--height-offset", type=finite_float, default=0.0, metavar="H", help="height that stays in place")
    maps.add_argument("--lightmap", metavar="IMG",
                      help="light map (linear), on TEXCOORD_1 (made with xatlas if missing)")
    maps.add_argument("--gloss", metavar="IMG", help="gloss map (first channel; glTF roughness = 1 - gloss)")
    maps.add_argument("--roughness", metavar="IMG", help="roughness map: gloss = 1 - roughness")
    maps.add_argument("--specular", type=nonneg_float, default=None, metavar="S",
                      help=f"specular strength (default: {D.DEFAULT_SPECULAR})")
    maps.add_argument("--alpha", metavar="IMG", help="alpha map (alpha channel if it has one, else first)")
    maps.add_argument("--alpha-mode", choices=D.ALPHA_MODES, default=None,
                      help="alpha handling (default: mask when --alpha is given, else the material's)")
    maps.add_argument("--alpha-cutoff", type=unit_float, default=None, metavar="C",
                      help=f"mask cutoff (default: the material's, else {D.DEFAULT_ALPHA_CUTOFF})")
    maps.add_argument("--emissive", metavar="IMG", help="emissive map (sRGB), added after lighting")
    maps.add_argument("--occlusion", metavar="IMG",
                      help="ambient occlusion map (first channel), darkening the ambient light (glTF occlusionTexture)")
    maps.add_argument("--emissive-factor", metavar="R,G,B", type=vector3(lo=0.0), default=None,
                      help="emissive factor, each >= 0 (default 1,1,1 with --emissive)")
    maps.add_argument("--double-sided", action="store_true", help="light back faces with the reversed normal")
    view = p.add_argument_group("view")
    _add_view_options(view, default_size="x".join(map(str, D.DEFAULT_SIZE)))
    view.add_argument("--view", action="append", type=camera_view, metavar="NAME|AZ,EL",
                      help=f"camera: {', '.join(D.NAMED_VIEWS)} or azimuth,elevation in degrees "
                           f"(repeatable; default {D.DEFAULT_VIEW})")
    view.add_argument("--msaa", type=msaa_samples, default=D.DEFAULT_MSAA, metavar="N",
                      help="MSAA samples: 0 (off) or a power of two up to 64; more than the GPU "
                           "supports are clamped to its maximum")
    view.add_argument("--ambient", type=nonneg_float, default=D.DEFAULT_AMBIENT[0], metavar="A",
                      help="ambient light level")
    pbr = p.add_argument_group("the pbr look (--shading pbr; the default for glTF metallic-roughness materials)")
    pbr.add_argument("--env", metavar="FILE.hdr|.exr",
                     help="equirectangular environment lighting the pbr look (default: bumpkit's procedural "
                          "studio sky); prefiltered once and kept under $BUMPKIT_CACHE_DIR "
                          "(default ~/.cache/bumpkit)")
    pbr.add_argument("--tonemap", choices=TONEMAPS, default=DEFAULT_TONEMAP,
                     help="neutral: Khronos PBR Neutral; aces: ACES filmic (Hill's fit, as the glTF Sample "
                          "Viewer); none: exposure only, clipped")
    pbr.add_argument("--exposure", type=finite_float, default=None, metavar="EV",
                     help="exposure in stops before tone mapping (0: the environment as it is, what viewers "
                          f"show; default: auto, the {AUTO_PERCENTILE:g}th-percentile luminance of the mesh's "
                          f"pixels at {AUTO_TARGET:g}, so nothing clips)")
    view.add_argument("--turntable", type=int_in(2, 360), default=None, metavar="N",
                      help="N views around the up axis from the --view's azimuth and elevation: a sheet "
                           "(.png) or an animation (.webp, .gif)")
    view.set_defaults(func=run_render)
    add_course_options(p)


def pass_options(args) -> dict:
    """Flags -> the pass arguments of render_scene (shading mode, outline, post ops)."""
    course_pass_options(args)  # the course flags (bumpkit.cli.render_course)
    return {
        "shading": getattr(args, "shading", None) or "standard",
        "shading_options": getattr(args, "shading_options", None) or {},
        "outline": getattr(args, "outline", None),
        "outline_options": getattr(args, "outline_options", None) or {},
        "post": getattr(args, "post", None),
    }


def _triple(text: str) -> tuple[float, float, float]:
    """An ``X,Y,Z`` option's value (checked at parse time by :func:`~bumpkit.cli.argtypes.vector3`)."""
    x, y, z = (float(p) for p in text.split(","))
    return x, y, z


def output_suffix_problem(suffix: str, bits: int, *, bits_given: bool, animated: bool = False) -> str | None:
    """Why ``-o`` with this suffix cannot hold a render of ``bits`` (None when it can)."""
    if animated and suffix in ANIMATION_SUFFIXES:
        return None if bits == 8 else f"an animated {suffix} holds 8 bits: --bits {bits} writes a .png sheet"
    if bits == 32:
        return None if suffix in FLOAT_SUFFIXES else "--bits 32 writes a linear float .exr or .tif"
    if suffix in INTEGER_SUFFIXES or (bits == 8 and suffix in EIGHT_BIT_SUFFIXES):
        return None
    if suffix in FLOAT_SUFFIXES:
        return f"{suffix} holds the linear float render: add --bits 32"
    if suffix in EIGHT_BIT_SUFFIXES:
        return f"{suffix} holds 8 bits: --bits {bits} writes .png"
    depth = f"--bits {bits} writes" if bits_given else "render writes"
    names = ".png" if bits != 8 else ".png, .jpg or .webp"
    return f"{depth} sRGB {names} ({suffix or 'no suffix'} is not an image format it writes)"


def over_black(rgba):
    """(H, W, 4) uint8 sRGB, straight alpha -> (H, W, 3) uint8: composited over black in linear light."""
    import numpy as np

    rgb = srgb_to_linear(rgba[..., :3].astype(np.float32) / 255.0)
    rgb = linear_to_srgb(rgb * (rgba[..., 3:4].astype(np.float32) / 255.0))
    return np.clip(np.rint(rgb * 255.0), 0, 255).astype(np.uint8)


def flag_material_changes(args) -> tuple[dict, list[Path]]:
    """The Material fields the flags set (maps read from files) and the files read."""
    import numpy as np


    if args.gloss is not None and args.roughness is not None:
        raise UsageError("--roughness", "not allowed with argument --gloss (a roughness map is 1 - gloss)")
    if (args.height is None) != (args.displace is None):
        raise UsageError("--displace" if args.height is None else "--height",
                         "--height IMG and --displace S go together")
    changes, inputs, names = {}, [], {}

    def image(flag, field):
        path = getattr(args, flag)
        if path is None:
            return None
        inputs.append(Path(path))
        names[field] = str(path)
        return read_image(path)

    for flag, field in (("base", "base_map"), ("normal_map", "normal_map"), ("lightmap", "lightmap"),
                        ("gloss", "gloss_map"), ("alpha", "alpha_map"), ("emissive", "emissive_map"),
                        ("occlusion", "occlusion_map")):
        value = image(flag, field)
        if value is not None:
            changes[field] = value
    rough = image("roughness", "gloss_map")
    if rough is not None:
        r = rough if rough.ndim == 2 else rough[..., 0]
        maxval = {np.dtype(np.uint8): 255.0, np.dtype(np.uint16): 65535.0}.get(r.dtype, 1.0)
        changes["gloss_map"] = np.clip(1.0 - r.astype(np.float32) / maxval, 0.0, 1.0)
    if "gloss_map" in changes:
        changes["gloss"] = 1.0
    height = image("height", "height_map")
    if height is not None:
        changes.update(height_map=height, displace_scale=args.displace, height_offset=args.height_offset)
    if args.base_color:
        changes["base_color"] = (*_triple(args.base_color), 1.0)
    if args.normal_convention:
        changes["normal_convention"] = args.normal_convention
    if args.normal_scale is not None:
        changes["normal_scale"] = args.normal_scale
    if args.specular is not None:
        changes["specular"] = args.specular
    if args.alpha_mode is not None:
        changes["alpha_mode"] = args.alpha_mode
    elif "alpha_map" in changes:
        changes["alpha_mode"] = "mask"
    if args.alpha_cutoff is not None:
        changes["alpha_cutoff"] = args.alpha_cutoff
    if args.emissive_factor:
        changes["emissive"] = _triple(args.emissive_factor)
    elif "emissive_map" in changes:
        changes["emissive"] = (1.0, 1.0, 1.0)
    if args.double_sided:
        changes["double_sided"] = True
    changes["names"] = names
    return changes, inputs


PBR_ONLY_FLAGS = (("env", "--env"), ("exposure", "--exposure"))


def cache_dir() -> Path:
    """Where prefiltered environments are kept: $BUMPKIT_CACHE_DIR, else $XDG_CACHE_HOME/bumpkit."""
    if os.environ.get("BUMPKIT_CACHE_DIR"):
        return Path(os.environ["BUMPKIT_CACHE_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "bumpkit"


def turntable_views(views, n: int | None) -> list:
    """``--turntable N``: N (azimuth, elevation) views around +Y starting at the one --view."""
    if n is None:
        return views
    if len(views) > 1:
        raise UsageError("--turntable", "starts at one --view, not several")
    az, el = parse_view(views[0])
    return [(az + 360.0 * i / n, el) for i in range(n)]


def _exposure_text(result) -> str:
    how = (f"auto: {AUTO_PERCENTILE:g}th-percentile luminance at {AUTO_TARGET:g}" if result.auto_exposure
           else "given")
    return (f"pbr look, env {result.environment}, tonemap {result.tonemap}, "
            f"exposure EV {result.ev:+.2f} ({how})")


def run_render(args) -> int:
    import numpy as np


    t0 = time.perf_counter()
    out = Path(args.output)
    mesh_path = Path(args.mesh)
    # everything that can be refused is checked before the mesh is read and any notice printed
    size = parse_size(args.size)
    direction = _triple(args.light) if args.light is not None else None
    light = Light(direction, ambient=(args.ambient,) * 3)
    light.unit_direction()
    views = args.view or [D.DEFAULT_VIEW]
    for view in views:
        parse_view(view)
    views = turntable_views(views, args.turntable)
    suffix = out.suffix.lower()
    animated = args.turntable is not None and suffix in ANIMATION_SUFFIXES
    problem = output_suffix_problem(suffix, args.bits, bits_given=args.bits != BITS_DEFAULT, animated=animated)
    if problem:
        raise InputError(f"{out}: {problem}")
    passes = pass_options(args)
    if passes["shading"] not in ("auto", "pbr"):
        for attr, flag in PBR_ONLY_FLAGS:
            if getattr(args, attr, None) is not None:
                raise UsageError(flag, f"applies to the pbr look, not to --shading {passes['shading']}")
    changes, inputs = flag_material_changes(args)
    check_material(Material().with_(**changes))
    environment = load_environment(args.env) if args.env else None
    check_output(out, force=args.force, inputs=[mesh_path, *inputs])
    get_context()  # no GL: one clear error now, not after the work
    mesh_file = load_mesh(mesh_path, allow_external=args.allow_external_uris)
    if passes["shading"] == "auto":  # a pbr flag asks for the pbr look
        pbr_flag = any(getattr(args, attr, None) is not None for attr, _ in PBR_ONLY_FLAGS)
        passes["shading"] = "pbr" if pbr_flag else default_look(mesh_file)
    scene = prepare_file(mesh_file, changes=changes, where=str(mesh_path))
    for line in scene.warnings:
        print(f"bumpkit: warning: {line}", file=sys.stderr)
    for line in scene.notices:
        print(f"bumpkit: {line}", file=sys.stderr)
    meshes, materials, instances = scene.meshes, scene.materials, scene.instances
    encoding = {8: "srgb8", 16: "srgb16", 32: "linear"}[args.bits]
    look = ""
    with ProgressDisplay(f"render {mesh_path.name} (views)", total=len(views)) if len(views) > 1 else \
            _no_progress() as progress:
        common = dict(light=light, views=views, size=size, msaa=args.msaa, encoding=encoding,
                      instances=instances, progress=progress, outline=passes["outline"],
                      outline_options=passes["outline_options"], post=passes["post"])
        if passes["shading"] == "pbr":
            result = render_pbr(meshes, materials, environment=environment, tonemap=args.tonemap,
                                exposure=args.exposure, cache_dir=cache_dir(), **common)
            images, look = result.images, f", {_exposure_text(result)}"
        else:
            images = render_mesh(meshes, materials, shading=passes["shading"],
                                 shading_options=passes["shading_options"], **common)
    sheet = np.concatenate(images, axis=1)
    coverage = float((sheet[..., 3] > 0).mean())
    if animated:
        write_animation(out, images, force=args.force, inputs=[mesh_path, *inputs])
    else:
        if suffix in (".jpg", ".jpeg"):  # no alpha in JPEG: the picture over black, as it was lit
            sheet = over_black(sheet)
        write_image(out, sheet, force=args.force, inputs=[mesh_path, *inputs])
    triangles = sum(meshes[i].triangles.shape[0] for i, _ in instances)
    print(f"bumpkit: rendered {mesh_path.name} ({triangles} triangles, "
          f"{len(views)} view{'s' if len(views) > 1 else ''}, {size[0]}x{size[1]}{look}) -> {out} "
          f"[{coverage:.0%} covered, {time.perf_counter() - t0:.2f} s]", file=sys.stderr)
    return 0


class _no_progress:
    """One view is one frame: nothing to count."""

    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False
