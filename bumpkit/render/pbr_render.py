"""The pbr look end to end: render (shading "pbr"), expose, tone map, encode.

:func:`default_look` says which look a loaded file gets by default: "pbr" for a glTF file
whose placed primitives use a material with ``pbrMetallicRoughness`` (what glTF viewers
show), else "standard".
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError
from .defaults import DEFAULT_SIZE, DEFAULT_VIEW
from .environment import Environment, default_environment
from .pipeline import ENCODINGS, encode_straight, render_frames
from .tonemap import DEFAULT_TONEMAP, auto_exposure, display_frame


def default_look(mesh_file) -> str:
    """"pbr" when a glTF file's placed primitives use a pbrMetallicRoughness material, else "standard"."""
    doc = getattr(mesh_file, "document", None)
    if doc is None:
        return "standard"
    used = {inst.primitive for inst in mesh_file.instances}
    for i, prim in enumerate(mesh_file.primitives):
        index = prim.material
        if i in used and isinstance(index, int) and 0 <= index < len(doc.materials or []):
            if doc.materials[index].pbrMetallicRoughness is not None:
                return "pbr"
    return "standard"


@dataclass(frozen=True)
class PbrResult:
    """Display images of :func:`render_pbr` and how they were exposed."""

    images: list
    ev: float
    auto_exposure: bool
    tonemap: str
    environment: str


def render_pbr(arrays, material=None, *, environment: Environment | None = None,
               tonemap: str = DEFAULT_TONEMAP, exposure: float | None = None, cache_dir=None,
               views=(DEFAULT_VIEW,), size=DEFAULT_SIZE, encoding: str = "srgb8", **kwargs) -> PbrResult:
    """Render with the pbr look, exposed and tone mapped; arguments as
    :func:`bumpkit.render.pipeline.render_mesh`.

    Parameters
    ----------
    environment : Environment, optional (default: :func:`default_environment`)
    tonemap : one of :data:`bumpkit.render.tonemap.TONEMAPS`
    exposure : EV (scale 2^EV before tone mapping), or None for :func:`auto_exposure`
    cache_dir : where the prefiltered environment is kept between processes (None: not kept)
    encoding : as render_mesh; "linear" returns the tone-mapped values as float
    """
    if encoding not in ENCODINGS:
        raise InputError(f"output encoding {encoding!r}: expected one of {', '.join(ENCODINGS)}")
    env = environment if environment is not None else default_environment()
    frames = render_frames(arrays, material, views=views, size=size, shading="pbr",
                           shading_options={"environment": env, "cache_dir": cache_dir}, **kwargs)
    ev = auto_exposure(frames) if exposure is None else float(exposure)
    shown = [encode_straight(display_frame(f, tonemap, ev), encoding) for f in frames]
    return PbrResult(shown, ev, exposure is None, tonemap, env.name)
