"""The "pbr" look: the glTF 2.0 metallic-roughness BRDF under image-based lighting.

The surface pass (``surface.glsl`` compiled with ``LOOK_PBR``; the BRDF is
``lib_pbr.glsl``) lit by an :class:`~bumpkit.render.environment.Environment`, split-sum
prefiltered (:mod:`bumpkit.render.ibl`). This is shading mode "pbr" of
:func:`bumpkit.render.pipeline.render_scene` (``shading_options={"environment": env}``),
which draws linear radiance; :func:`bumpkit.render.pbr_render.render_pbr` adds exposure
and tone mapping (:mod:`bumpkit.render.tonemap`).
"""

from __future__ import annotations

from dataclasses import dataclass

from .camera import set_uniform
from .environment import Environment, default_environment
from .surface import draw_surface

#: texture unit of the first environment texture (the material's maps take the units below)
ENV_FIRST_UNIT = 12


@dataclass
class PbrLook:
    """What :func:`bumpkit.render.surface.draw_surface` needs for the pbr look."""

    environment: Environment
    textures: object  # bumpkit.render.ibl.EnvironmentTextures

    def defines(self, scene) -> dict:
        d = {"LOOK_PBR": 1}
        if scene.mesh.has("in_color"):
            d["HAS_VERTEX_COLOR"] = 1
        return d

    def set_uniforms(self, program) -> None:
        set_uniform(program, "u_env_levels", float(self.textures.levels))
        set_uniform(program, "u_env_intensity", float(self.environment.intensity))
        set_uniform(program, "u_env_rotation", self.environment.rotation())
        self.textures.bind(program, ENV_FIRST_UNIT)


def draw_pbr(scene, camera, *, environment: Environment | None = None, cache_dir=None) -> None:
    """Shading mode "pbr": draw ``scene`` lit by ``environment`` (default: bumpkit's studio sky)."""
    env = environment if environment is not None else default_environment()
    draw_surface(scene, camera, look=PbrLook(env, env.textures(scene.ctx, cache_dir=cache_dir)))
