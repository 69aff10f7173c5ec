"""What every mesh pass shares: the light, the per-frame uniforms, culling, output variants.

The surface, displacement, cel and procedural passes all import these from here, so
none of them imports another for its helpers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .camera import Camera, set_uniform
from .defaults import DEFAULT_AMBIENT, DEFAULT_LIGHT_COLOR, DEFAULT_LIGHT_DIR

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


def scene_list(scenes) -> list:
    return list(scenes) if isinstance(scenes, (list, tuple)) else [scenes]


def check_undisplaced(scenes, what: str) -> None:
    """These passes draw the base mesh: refuse a displaced material rather than ignore it."""
    for scene in scene_list(scenes):
        if scene.textures.material.displaces:
            raise InputError(f"{what} draws the mesh undisplaced: a displaced material needs the standard "
                             "shading, without cel shading, outlines or procedural textures")
