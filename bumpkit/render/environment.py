"""The environment the "pbr" look is lit by: an equirectangular radiance image.

:func:`default_environment` is bumpkit's own procedural studio sky (package data
``bumpkit/envs/studio.hdr``, made by ``tools/make_default_env.py``; MIT, see
``bumpkit/envs/LICENSE.md``); :func:`load_environment` reads a ``.hdr``/``.exr`` through
:func:`bumpkit.io.hdr.read_hdr_image`; :func:`uniform_environment` is the white furnace.
The mapping and prefiltering are :mod:`bumpkit.render.ibl`'s.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from importlib import resources

import numpy as np

from ..errors import InputError
from ..io.hdr import read_hdr_image
from .ibl import EnvironmentTextures, check_environment, environment_key, environment_textures

DEFAULT_ENVIRONMENT = "studio.hdr"
#: an environment file is refused above this many pixels (16k x 8k), before decoding
MAX_ENVIRONMENT_PIXELS = 16384 * 8192


@dataclass(frozen=True)
class Environment:
    """Linear radiance (H, W, 3) float32, row 0 = +Y, centre column looking along -Z.

    ``intensity`` scales it; ``rotation_deg`` turns it about +Y (positive: counter-clockwise
    seen from above).
    """

    radiance: np.ndarray
    name: str = "environment"
    intensity: float = 1.0
    rotation_deg: float = 0.0
    key: str = field(default="", compare=False)

    def __post_init__(self):
        radiance = check_environment(self.radiance, self.name)
        if not (np.isfinite(self.intensity) and self.intensity >= 0.0):
            raise InputError(f"environment intensity {self.intensity}: must be finite and >= 0")
        if not np.isfinite(self.rotation_deg):
            raise InputError(f"environment rotation {self.rotation_deg}: must be finite")
        object.__setattr__(self, "radiance", radiance)
        object.__setattr__(self, "key", environment_key(radiance))

    def rotation(self) -> np.ndarray:
        """(3, 3) float32 world -> environment direction (turns the lookup by -rotation_deg)."""
        a = np.radians(self.rotation_deg)
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]], np.float32)

    def textures(self, ctx, *, cache_dir=None) -> EnvironmentTextures:
        """Its prefiltered GL textures (computed once per context; on disk in ``cache_dir``)."""
        return environment_textures(ctx, self.radiance, self.key, cache_dir=cache_dir, name=self.name)


def default_environment() -> Environment:
    """bumpkit's procedural studio sky (see the module notes)."""
    path = resources.files("bumpkit").joinpath("envs", DEFAULT_ENVIRONMENT)
    with resources.as_file(path) as real:
        return Environment(read_hdr_image(real), name=f"default ({DEFAULT_ENVIRONMENT})")


def load_environment(path: str | os.PathLike, *, max_pixels: int = MAX_ENVIRONMENT_PIXELS) -> Environment:
    """An equirectangular ``.hdr``/``.exr`` file as an Environment (InputError when unusable)."""
    return Environment(read_hdr_image(path, max_pixels=max_pixels), name=str(path))


def uniform_environment(radiance=(1.0, 1.0, 1.0), size: tuple[int, int] = (16, 8)) -> Environment:
    """The same radiance from every direction (the white furnace)."""
    w, h = size
    value = np.asarray(radiance, np.float32).reshape(1, 1, 3)
    return Environment(np.broadcast_to(value, (h, w, 3)).copy(), name="uniform")
