"""bumpkit: a tangent-space bump mapping asset pipeline.

``import bumpkit`` is cheap: it imports no moderngl, trimesh, xatlas or scipy.
Public functions are loaded from their modules on first use.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

from .errors import BumpkitError, InputError, OutputError, RenderError  # noqa: E402

# public name -> module that defines it (loaded lazily, PEP 562)
_LAZY = {
    "apply_filters": "filters",
    "bake_pattern": "bake",
    "write_course_sheet": "course_sheet",
    "get_context": "render.context",
    "render_mesh": "render.pipeline",
    "verify_mesh": "verify",
    "run_verification": "verify",
    "height_to_normal": "normalmap",
    "height_to_normal_map": "normalmap",
    "encode_normals": "normalmap",
    "decode_normals": "normalmap",
    "normal_to_height": "integrate",
    "read_image": "images",
    "write_image": "images",
    "load_mesh": "meshio",
    "write_glb": "gltf",
    "unwrap": "unwrap",
    "lightmap_uvs": "unwrap",
    "vertex_normals": "geometry",
    "compute_tangents": "tangents",
    "corner_tangents": "tangents",
}

__all__ = ["BumpkitError", "InputError", "OutputError", "RenderError", "__version__", *_LAZY]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'bumpkit' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(__all__)
