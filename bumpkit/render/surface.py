"""The surface pass: a mesh shaded with its material's special maps (``surface.glsl``).

Bump/normal, light, gloss, alpha and emissive maps are variants of one program
selected by defines (see the header of ``bumpkit/shaders/surface.glsl``).
``output="normal"`` writes the world-space shading normal N' instead of colour
(what :mod:`bumpkit.verify.normalmap` compares); ``output="diffuse"`` writes max(N'.L, 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .camera import Camera, set_uniform
from .defaults import DEFAULT_AMBIENT, DEFAULT_LIGHT_COLOR, DEFAULT_LIGHT_DIR
from .shaders import load_program

OUTPUTS = {"color": None, "normal": "OUTPUT_NORMAL", "diffuse": "OUTPUT_DIFFUSE"}


@dataclass(frozen=True)
class Light:
    """One directional light. direction: towards the light, world space (normalised here)."""

    direction: tuple = DEFAULT_LIGHT_DIR
    color: tuple = DEFAULT_LIGHT_COLOR
    ambient: tuple = DEFAULT_AMBIENT

    def unit_direction(self) -> np.ndarray:
        d = np.asarray(self.direction, np.float64)
        n = np.linalg.norm(d)
        if d.shape != (3,) or not np.isfinite(n) or n == 0.0:
            raise InputError(f"light direction {self.direction}: expected a non-zero 3-vector")
        return (d / n).astype(np.float32)


def parse_vector(text: str, what: str = "vector") -> tuple:
    try:
        values = tuple(float(p) for p in text.split(","))
    except ValueError:
        raise InputError(f"{what} {text!r}: expected X,Y,Z") from None
    if len(values) != 3 or not all(np.isfinite(values)):
        raise InputError(f"{what} {text!r}: expected three finite numbers X,Y,Z")
    return values


def set_frame_uniforms(program, camera: Camera, light: Light, model=None) -> None:
    """The standard uniforms every program uses (u_model ... u_ambient)."""
    model = np.eye(4, dtype=np.float32) if model is None else np.asarray(model, np.float32)
    normal_matrix = np.linalg.inv(model[:3, :3]).T
    set_uniform(program, "u_model", model)
    set_uniform(program, "u_view", camera.view)
    set_uniform(program, "u_proj", camera.proj)
    set_uniform(program, "u_normal_matrix", normal_matrix)
    set_uniform(program, "u_camera_pos", camera.position)
    set_uniform(program, "u_light_dir", light.unit_direction())
    set_uniform(program, "u_light_color", np.asarray(light.color, np.float32))
    set_uniform(program, "u_ambient", np.asarray(light.ambient, np.float32))


def front_face(model=None) -> str:
    """GL front-face winding under ``model``: "cw" when it mirrors (negative determinant).

    glTF 2.0 3.7.4: the determinant of the node's global transform defines the winding
    order; this also keeps ``gl_FrontFacing`` (two-sided lighting) right.
    """
    if model is None:
        return "ccw"
    return "cw" if np.linalg.det(np.asarray(model, np.float64)[:3, :3]) < 0.0 else "ccw"


def set_culling(ctx, material, model=None) -> None:
    """Winding under ``model`` and back-face culling for single-sided materials
    (glTF 2.0 material.doubleSided = false)."""
    ctx.front_face = front_face(model)
    if material.double_sided:
        ctx.disable(ctx.CULL_FACE)
    else:
        ctx.cull_face = "back"
        ctx.enable(ctx.CULL_FACE)


def surface_program(ctx, material, output: str = "color", extra_defines=None):
    if output not in OUTPUTS:
        raise InputError(f"surface output {output!r}: expected one of {', '.join(OUTPUTS)}")
    defines = material.defines()
    if OUTPUTS[output]:
        defines[OUTPUTS[output]] = 1
    defines.update(extra_defines or {})
    return load_program(ctx, "surface", defines)


def draw_surface(scene, camera: Camera, *, output: str = "color", move: bool = True,
                 texels_per_segment: float | None = None) -> None:
    """Draw ``scene.mesh`` with ``scene.material`` into the bound target.

    Parameters
    ----------
    scene : bumpkit.render.pipeline.Scene
    camera : Camera
    output : {"color", "normal", "diffuse"}

    A material with a height map and a non-zero displacement scale is drawn by the
    displacement pass (:func:`bumpkit.render.displace.draw_displaced`) instead.
    """
    ctx = scene.ctx
    material = scene.textures.material
    if material.displaces:
        from .displace import draw_displaced

        from .displace import DEFAULT_TEXELS_PER_SEGMENT

        draw_displaced(scene, camera, output=output, move=move,
                       texels_per_segment=texels_per_segment or getattr(scene, "texels_per_segment", None)
                       or DEFAULT_TEXELS_PER_SEGMENT)
        return
    program = surface_program(ctx, material, output)
    set_frame_uniforms(program, camera, scene.light, scene.model)
    scene.textures.set_uniforms(program)
    blend = material.alpha_mode == "blend" and output == "color"
    ctx.enable(ctx.DEPTH_TEST)
    set_culling(ctx, material, scene.model)
    if blend:
        ctx.enable(ctx.BLEND)
        # premultiplied accumulation; alpha accumulates coverage
        ctx.blend_func = (ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA, ctx.ONE, ctx.ONE_MINUS_SRC_ALPHA)
        ctx.fbo.depth_mask = False  # transparent surfaces do not hide each other
    try:
        scene.mesh.draw(program)
    finally:
        ctx.disable(ctx.CULL_FACE)
        ctx.front_face = "ccw"
        if blend:
            ctx.disable(ctx.BLEND)
            ctx.fbo.depth_mask = True
