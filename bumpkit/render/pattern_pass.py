"""The procedural-texture pass: a mesh coloured by one of the course's patterns.

The pattern is evaluated per fragment at the interpolated object-space position
(``bumpkit/shaders/procedural_pattern.glsl``, with the patterns in
``procedural_lib.glsl``); :mod:`bumpkit.maps.patterns` evaluates the same formulas
in numpy. Output is linear colour, like every bumpkit pass: the course's
unlit pattern is written sRGB-decoded, so the frame, once encoded for display,
shows exactly the course's colours.
"""

from __future__ import annotations

import numpy as np

from ..maps.patterns import PATTERNS, check_pattern
from .camera import Camera, set_uniform
from .post import park_framebuffer
from .shaders import load_program
from .frame import Light, check_undisplaced, front_face, set_frame_uniforms
from .targets import RenderTarget

#: pattern name -> PATTERN define of procedural_lib.glsl
PATTERN_DEFINES = {name: i + 1 for i, name in enumerate(PATTERNS)}


def procedural_program(ctx, pattern: str, *, lit: bool = False, normal_map: bool = False,
                       bake: bool = False, linear: bool = True, uv1: bool = False):
    """The program drawing ``pattern``; see the header of procedural_pattern.glsl for the variants."""
    defines = {"PATTERN": PATTERN_DEFINES[check_pattern(pattern)]}
    if bake:
        defines["BAKE"] = 1
    elif lit:
        defines["LIT"] = 1
        if normal_map:
            defines["HAS_NORMAL_MAP"] = 1
            if uv1:
                defines["NEEDS_UV1"] = 1  # the normal map samples TEXCOORD_1
    elif linear:
        defines["LINEAR_OUTPUT"] = 1
    return load_program(ctx, "procedural_pattern", defines)


def pattern_origin(bounds, center: bool) -> np.ndarray:
    """Where the patterns are centred: the object-space origin (the course), or the box centre."""
    if not center:
        return np.zeros(3, np.float32)
    lo, hi = np.asarray(bounds, np.float64)
    return ((lo + hi) / 2.0).astype(np.float32)


def draw_procedural(ctx, mesh, camera: Camera, light, pattern: str, *, lit: bool = False,
                    textures=None, model=None, center: bool = False) -> None:
    """Draw ``mesh`` coloured by ``pattern`` into the bound target (depth-tested).

    Parameters
    ----------
    ctx : moderngl.Context
    mesh : bumpkit.render.gpumesh.GpuMesh
        Needs normals when ``lit``; tangents and UVs when the material has a normal map.
    camera : Camera
    light : bumpkit.render.surface.Light
    pattern : one of :data:`bumpkit.maps.patterns.PATTERNS`
    lit : False draws the course's unlit pattern; True uses it as the base colour
        under the standard surface's lighting (bump-mapped when ``textures`` has a
        normal map).
    textures : bumpkit.render.materials.MaterialTextures, optional
    model : (4, 4) model matrix, optional
    center : centre the pattern on the mesh's bounding box instead of the object-space
        origin (for meshes modelled away from their origin)
    """

    normal_map = bool(lit and textures is not None and textures.material.normal_map is not None
                      and mesh.has("in_tangent"))
    uv1 = normal_map and textures.material.uv_set("normal_map") == 1 and mesh.has("in_uv1")
    program = procedural_program(ctx, pattern, lit=lit, normal_map=normal_map, uv1=uv1)
    set_frame_uniforms(program, camera, light, model)
    set_uniform(program, "u_pattern_origin", pattern_origin(mesh.bounds, center))
    if textures is not None:
        textures.set_uniforms(program)
    ctx.enable(ctx.DEPTH_TEST)
    ctx.front_face = front_face(model)
    try:
        mesh.draw(program)
    finally:
        ctx.front_face = "ccw"


def draw_procedural_scene(scene, camera: Camera, *, pattern: str = "star", lit: bool = True,
                          center: bool = False, **_ignored) -> None:
    """Pipeline shading mode ``procedural``: the scene's mesh lit with ``pattern`` as base colour.

    Uses the material's normal map (bump-mapped normals), gloss and specular factors.
    """

    check_undisplaced(scene, "the procedural texture pass")
    draw_procedural(scene.ctx, scene.mesh, camera, scene.light, pattern, lit=lit,
                    textures=scene.textures, model=scene.model, center=center)


def render_procedural(ctx, mesh, camera: Camera, size, pattern: str, *, light=None, lit: bool = False,
                      samples: int = 0, background=(0.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    """Render ``mesh`` with ``pattern`` into a new float target; (H, W, 4) float32 linear, row 0 = top.

    Alpha is 1 where the mesh covers the pixel, 0 elsewhere.
    """

    target = RenderTarget(ctx, size, "rgba32f", samples=samples)
    try:
        target.use(clear=background)
        draw_procedural(ctx, mesh, camera, light or Light(), pattern, lit=lit)
        return target.read()
    finally:
        park_framebuffer(ctx)
        target.release()
