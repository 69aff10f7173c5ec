"""What every mesh pass shares: the light, the per-frame uniforms, culling, output variants.

The surface, displacement, cel and procedural passes all import these from here, so
none of them imports another for its helpers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .camera import Camera, set_uniform
from .defaults import DEFAULT_AMBIENT, DEFAULT_FILL_COLOR, DEFAULT_FILL_DIR, DEFAULT_LIGHT_COLOR, DEFAULT_LIGHT_DIR

OUTPUTS = {"color": None, "normal": "OUTPUT_NORMAL", "diffuse": "OUTPUT_DIFFUSE", "uv": "OUTPUT_UV"}


LIGHT_SPACES = ("world", "camera")


def _unit3(value, what: str) -> np.ndarray:
    d = np.asarray(value, np.float64)
    n = np.linalg.norm(d) if d.shape == (3,) else 0.0
    if d.shape != (3,) or not np.isfinite(n) or n == 0.0:
        raise InputError(f"{what} {value}: expected a non-zero 3-vector")
    return d / n


@dataclass(frozen=True)
class Light:
    """A directional key light, an optional diffuse fill light and ambient light.

    ``Light()`` is the default rig, tied to the camera so that every view shows the
    surface: the key from above right of the viewer (:data:`DEFAULT_LIGHT_DIR` in camera
    space: +x right, +y up, +z towards the viewer) and a fill from the lower left
    (:data:`DEFAULT_FILL_DIR`, :data:`DEFAULT_FILL_COLOR`). ``Light(direction)`` is one
    light fixed in the world (towards the light, normalised here) and no fill.

    Attributes
    ----------
    direction : 3-vector towards the key light, or None for the camera rig
    color, ambient : linear RGB
    space : "world" or "camera", the space of ``direction`` and ``fill_direction``
        (default: camera for the rig, world for a given direction)
    fill_direction, fill_color : the fill light (default: the rig's, or none)
    """

    direction: tuple | None = None
    color: tuple = DEFAULT_LIGHT_COLOR
    ambient: tuple = DEFAULT_AMBIENT
    space: str | None = None
    fill_direction: tuple | None = None
    fill_color: tuple | None = None

    @property
    def rig(self) -> bool:
        return self.direction is None

    def unit_direction(self) -> np.ndarray:
        """The key direction (in :attr:`light_space`), unit float32; InputError if unusable."""
        return _unit3(DEFAULT_LIGHT_DIR if self.rig else self.direction, "light direction").astype(np.float32)

    @property
    def light_space(self) -> str:
        space = self.space or ("camera" if self.rig else "world")
        if space not in LIGHT_SPACES:
            raise InputError(f"light space {space!r}: expected one of {', '.join(LIGHT_SPACES)}")
        return space

    def world(self, camera: Camera) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(key direction, key colour, fill direction, fill colour) in world space for ``camera``."""
        key = self.unit_direction().astype(np.float64)
        fill_dir = self.fill_direction if self.fill_direction is not None else \
            (DEFAULT_FILL_DIR if self.rig else (0.0, 0.0, 1.0))
        fill_color = self.fill_color if self.fill_color is not None else \
            (DEFAULT_FILL_COLOR if self.rig else (0.0, 0.0, 0.0))
        fill = _unit3(fill_dir, "fill light direction")
        if self.light_space == "camera":  # camera -> world: the inverse of the view's rotation
            to_world = np.asarray(camera.view, np.float64)[:3, :3].T
            key, fill = to_world @ key, to_world @ fill
        return (key.astype(np.float32), np.asarray(self.color, np.float32), fill.astype(np.float32),
                np.asarray(fill_color, np.float32))


def set_frame_uniforms(program, camera: Camera, light: Light, model=None) -> None:
    """The standard uniforms every program uses (u_model ... u_ambient)."""
    model = np.eye(4, dtype=np.float32) if model is None else np.asarray(model, np.float32)
    normal_matrix = np.linalg.inv(model[:3, :3]).T
    set_uniform(program, "u_model", model)
    set_uniform(program, "u_view", camera.view)
    set_uniform(program, "u_proj", camera.proj)
    set_uniform(program, "u_normal_matrix", normal_matrix)
    set_uniform(program, "u_camera_pos", camera.position)
    key, key_color, fill, fill_color = light.world(camera)
    set_uniform(program, "u_light_dir", key)
    set_uniform(program, "u_light_color", key_color)
    set_uniform(program, "u_fill_dir", fill)
    set_uniform(program, "u_fill_color", fill_color)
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
