"""The surface pass: a mesh shaded with its material's special maps (``surface.glsl``).

Bump/normal, light, gloss, alpha and emissive maps are variants of one program
selected by defines (see the header of ``bumpkit/shaders/surface.glsl``).
``output="normal"`` writes the world-space shading normal N' instead of colour
(what :mod:`bumpkit.verify.height_check` compares); ``output="diffuse"`` writes max(N'.L, 0).
"""

from __future__ import annotations

from ..errors import InputError
from .camera import Camera
from .displace import DEFAULT_TEXELS_PER_SEGMENT, draw_displaced
from .frame import OUTPUTS, set_culling, set_frame_uniforms
from .instancing import draw_instanced, winding_groups
from .shaders import load_program


def surface_program(ctx, material, output: str = "color", extra_defines=None):
    if output not in OUTPUTS:
        raise InputError(f"surface output {output!r}: expected one of {', '.join(OUTPUTS)}")
    defines = material.defines()
    if OUTPUTS[output]:
        defines[OUTPUTS[output]] = 1
    defines.update(extra_defines or {})
    return load_program(ctx, "surface", defines)


def draw_surface(scene, camera: Camera, *, output: str = "color", move: bool = True,
                 texels_per_segment: float | None = None, look=None) -> None:
    """Draw ``scene.mesh`` with ``scene.material`` into the bound target.

    Parameters
    ----------
    scene : bumpkit.render.pipeline.Scene
    camera : Camera
    output : {"color", "normal", "diffuse"}

    look : optional
        Another lighting of the same surface: an object with ``defines(scene) -> dict``
        (added to the program's) and ``set_uniforms(program)`` (called after the material's),
        e.g. :class:`bumpkit.render.pbr.PbrLook`.

    A scene standing for several placements (``scene.instance_models``, see
    :func:`bumpkit.render.pipeline.place_all`) is drawn instanced, one call per winding.
    A material with a height map and a non-zero displacement scale is drawn by the
    displacement pass (:func:`bumpkit.render.displace.draw_displaced`) instead.
    """
    ctx = scene.ctx
    material = scene.textures.material
    if material.displaces and look is not None:
        raise InputError("a displaced material is drawn with the standard look only (the displacement "
                         "pass has no other lighting)")
    if material.displaces:
        draw_displaced(scene, camera, output=output, move=move,
                       texels_per_segment=texels_per_segment or getattr(scene, "texels_per_segment", None)
                       or DEFAULT_TEXELS_PER_SEGMENT)
        return
    models = getattr(scene, "instance_models", None)
    defines = dict(look.defines(scene)) if look is not None else {}
    if models is not None:
        defines["INSTANCED"] = 1
    program = surface_program(ctx, material, output, defines)
    set_frame_uniforms(program, camera, scene.light, scene.model)
    scene.textures.set_uniforms(program)
    if look is not None:
        look.set_uniforms(program)
    blend = material.alpha_mode == "blend" and output == "color"
    ctx.enable(ctx.DEPTH_TEST)
    if blend:
        ctx.enable(ctx.BLEND)
        # premultiplied accumulation; alpha accumulates coverage
        ctx.blend_func = (ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA, ctx.ONE, ctx.ONE_MINUS_SRC_ALPHA)
        ctx.fbo.depth_mask = False  # transparent surfaces do not hide each other
    try:
        if models is None:
            set_culling(ctx, material, scene.model)
            scene.mesh.draw(program)
        else:
            for group in winding_groups(models):  # mirrored placements wind the other way
                set_culling(ctx, material, models[group[0]])
                draw_instanced(scene.mesh, program, models[group])
    finally:
        ctx.disable(ctx.CULL_FACE)
        ctx.front_face = "ccw"
        if blend:
            ctx.disable(ctx.BLEND)
            ctx.fbo.depth_mask = True
