"""A labelled contact sheet of every course technique, for ``bumpkit demo``.

Rows: colour conversions and 3x3 filters (on a rendered frame of the bundled
Spot mesh, CPU :func:`bumpkit.maps.filters.apply_filters`), cel shading with each
ramp and outline method, the four procedural textures (on a sphere, the shape
they were designed for, then lit and baked on Spot), and the renderer's
special maps (normal, gloss, alpha, emissive, light and displacement maps from
the bundled SheetMetal002 textures). Every tile comes from the same library
calls the commands use.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io.bundled import fixtures_dir
from ..errors import InputError
from ..bake.pattern_atlas import bake_pattern
from ..io.images import read_image, write_image
from ..io.meshio import load_mesh
from ..io.outputs import check_output
from ..maps.filters import apply_filters
from ..mesh.geometry import vertex_normals
from ..mesh.meshgen import uv_sphere
from ..mesh.model import Primitive
from ..render.camera import direction_from_angles
from ..render.context import get_context
from ..render.materials import Material
from ..render.pipeline import cameras_for, make_scene, render_scene
from ..render.prepare import prepare_primitive
from ..render.frame import Light
from ..maps.colour import linear_to_srgb

DEFAULT_TILE = 160
LABEL_HEIGHT = 16
GAP = 4
BACKGROUND = (0.08, 0.08, 0.09)   # linear, the tiles' backdrop (transparency shows as this)
SHEET_COLOUR = (255, 255, 255)
#: camera (azimuth, elevation): Spot seen from the front-left, three-quarter
SPOT_VIEW = (-120.0, 15.0)
#: the sphere seen so the star, the beach ball's gores and the bands all show
SPHERE_VIEW = (30.0, 20.0)
#: the light sits this far (azimuth, elevation degrees) from the camera: upper left of the view
LIGHT_FROM_VIEW = (-40.0, 35.0)


def _over_background(linear_rgba: np.ndarray) -> np.ndarray:
    """Premultiplied linear frame -> opaque sRGB uint8 RGB over :data:`BACKGROUND`."""

    a = np.clip(linear_rgba[..., 3:4], 0.0, 1.0)
    rgb = linear_rgba[..., :3] + (1.0 - a) * np.asarray(BACKGROUND, np.float32)
    return np.rint(linear_to_srgb(rgb) * 255.0).astype(np.uint8)


class _Renderer:
    """The scenes and cameras the tiles share."""

    def __init__(self, tile: int):

        self.ctx = get_context()
        self.size = (tile, tile)
        fx = fixtures_dir()
        spot = load_mesh(fx / "meshes" / "spot_triangulated.obj").primitives[0]
        normals = spot.normals if spot.normals is not None else vertex_normals(spot.positions, spot.triangles)
        self.spot = Primitive(spot.positions, spot.triangles, normals=normals, uvs=spot.uvs, name="spot")
        pos, nrm, uv, tri = uv_sphere(48, 96)
        self.sphere = Primitive(pos, tri, normals=nrm, uvs=uv, uvs1=uv, name="sphere")
        tex = fx / "textures" / "SheetMetal002"
        # a quarter of the 1K maps is plenty for a tile, and keeps the displacement's
        # tessellation (set by the height map's texel density) quick on a software renderer
        self.maps = {k: np.ascontiguousarray(read_image(tex / f"SheetMetal002_1K-PNG_{k}.png")[::4, ::4])
                     for k in ("Color", "NormalGL", "Roughness", "Opacity", "Displacement")}

    def render(self, prim, material=None, *, view=None, msaa=4, **passes) -> np.ndarray:

        if view is None:
            view = SPHERE_VIEW if prim is self.sphere else SPOT_VIEW
        light = Light(direction=tuple(direction_from_angles(view[0] + LIGHT_FROM_VIEW[0],
                                                            min(view[1] + LIGHT_FROM_VIEW[1], 85.0))),
                      ambient=(0.12, 0.12, 0.12))

        material = material or Material(base_color=(0.9, 0.75, 0.55, 1.0))
        arrays, _ = prepare_primitive(prim, material, where=prim.name)
        scene = make_scene(self.ctx, arrays, material, light)
        try:
            camera = cameras_for(scene.bounds, [view], self.size)[0]
            frame = render_scene(scene, [camera], self.size, msaa=msaa, **passes)[0]
        finally:
            scene.release()
        return _over_background(frame)


def _tiles(tile: int) -> list[tuple[str, list[tuple[str, np.ndarray]]]]:

    r = _Renderer(tile)
    rows = []

    frame = r.render(r.spot, shading="procedural", shading_options={"pattern": "beachball"})
    colour = [("frame", frame)] + [(op, apply_filters(frame, op, edge="clamp")) for op in ("gray", "sepia", "heat")]
    rows.append(("Colour conversion", colour))
    rows.append(("3x3 filters", [(op, apply_filters(frame, op, edge="clamp"))
                                 for op in ("blur", "sharpen", "dilate", "erode", "laplacian", "sobel", "prewitt")]))

    cel = [("cel classic ramp", r.render(r.spot, shading="cel", shading_options={"ramp": "classic"})),
           ("cel 3 bands", r.render(r.spot, shading="cel", shading_options={"ramp": "bands", "bands": 3}))]
    for method in ("culling", "laplacian", "sobel", "prewitt"):
        cel.append((f"outline {method}", r.render(r.spot, shading="cel", shading_options={"bands": 3},
                                                  outline=method, outline_options={"width": 2})))
    cel.append(("cel + normal map", r.render(r.sphere, Material(base_color=(0.9, 0.75, 0.55, 1.0),
                                                                normal_map=r.maps["NormalGL"]),
                                             shading="cel", shading_options={"bands": 4})))
    rows.append(("Cel shading", cel))

    procedural = [(name, r.render(r.sphere, shading="procedural",
                                  shading_options={"pattern": name, "lit": False}))
                  for name in ("bands", "checker", "beachball", "star")]
    procedural.append(("star, lit, on Spot", r.render(r.spot, shading="procedural",
                                                      shading_options={"pattern": "star"})))
    baked = bake_pattern(r.spot.positions, r.spot.uvs, r.spot.triangles, "star", size=512, ctx=r.ctx)
    procedural.append(("star baked (UVs)", baked.image))
    procedural.append(("baked star as base map", r.render(r.spot, Material(base_map=baked.image))))
    rows.append(("Procedural textures", procedural))

    m = r.maps
    gloss = (1.0 - m["Roughness"][..., 0].astype(np.float32) / 255.0) if m["Roughness"].ndim == 3 \
        else 1.0 - m["Roughness"].astype(np.float32) / 255.0
    special = [
        ("normal map", Material(base_map=m["Color"], normal_map=m["NormalGL"])),
        ("gloss map", Material(base_map=m["Color"], gloss_map=gloss, gloss=1.0, specular=1.0)),
        ("alpha map", Material(base_map=m["Color"], alpha_map=m["Opacity"], alpha_mode="mask")),
        ("emissive map", Material(base_color=(0.2, 0.2, 0.2, 1.0), emissive_map=m["Color"], emissive=(1.0, 0.6, 0.2))),
        ("light map", Material(base_map=m["Color"], lightmap=m["Displacement"])),
        ("displacement", Material(base_map=m["Color"], height_map=m["Displacement"], displace_scale=0.08)),
    ]
    rows.append(("Special maps", [(label, r.render(r.sphere, mat)) for label, mat in special]))
    return rows


def render_course_sheet(tile: int = DEFAULT_TILE) -> np.ndarray:
    """The contact sheet as an (H, W, 3) uint8 sRGB image (row 0 = top)."""
    from PIL import Image, ImageDraw, ImageFont

    if isinstance(tile, bool) or not isinstance(tile, int) or not 32 <= tile <= 1024:
        raise InputError(f"course sheet tile size {tile!r}: must be an integer in [32, 1024]")
    rows = _tiles(tile)
    n_cols = max(len(items) for _, items in rows)
    title_w = 130
    cell_h = tile + LABEL_HEIGHT
    width = title_w + n_cols * (tile + GAP) + GAP
    height = len(rows) * (cell_h + GAP) + GAP
    sheet = Image.new("RGB", (width, height), SHEET_COLOUR)
    draw = ImageDraw.Draw(sheet)
    font = ImageFont.load_default()
    for i, (title, items) in enumerate(rows):
        y = GAP + i * (cell_h + GAP)
        draw.text((GAP, y + tile // 2 - 6), title, fill=(0, 0, 0), font=font)
        for j, (label, image) in enumerate(items):
            x = title_w + GAP + j * (tile + GAP)
            img = Image.fromarray(np.ascontiguousarray(image[..., :3]))
            if img.size != (tile, tile):
                img = img.resize((tile, tile), Image.Resampling.LANCZOS)
            sheet.paste(img, (x, y))
            draw.text((x + 2, y + tile + 2), label, fill=(0, 0, 0), font=font)
    return np.asarray(sheet)


def write_course_sheet(out_path, *, force: bool = False, tile: int = DEFAULT_TILE) -> Path:
    """Render the course contact sheet and write it as a PNG.

    Parameters
    ----------
    out_path : path of the PNG to write
    force : overwrite an existing file
    tile : tile size in pixels

    Returns
    -------
    pathlib.Path of the written file.
    """

    out = check_output(out_path, force=force)   # fail before rendering
    if out.suffix.lower() != ".png":
        raise InputError(f"{out}: the course sheet is written as .png")
    write_image(out, render_course_sheet(tile), force=force)
    return out
