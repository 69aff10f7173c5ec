"""bumpkit: a tangent-space bump mapping asset pipeline.

``import bumpkit`` is cheap: it imports no moderngl, trimesh, xatlas or scipy.
Public functions are loaded from their modules on first use.
"""

from __future__ import annotations

import importlib

from .errors import BumpkitError, InputError, OutputError, RenderError

__version__ = "0.1.0"

# public name -> module that defines it (loaded lazily, PEP 562)
_LAZY = {
    "apply_filters": "maps.filters",
    "bake_pattern": "bake.pattern_atlas",
    "bake_maps": "bake.highpoly",
    "BakeOptions": "bake.highpoly",
    "write_course_sheet": "demo.course_sheet",
    "get_context": "render.context",
    "render_mesh": "render.pipeline",
    "verify_mesh": "verify.height_check",
    "run_verification": "verify.run",
    "height_to_normal": "maps.normalmap",
    "height_to_normal_map": "maps.normalmap",
    "encode_normals": "maps.normalmap",
    "decode_normals": "maps.normalmap",
    "normal_to_height": "maps.integrate",
    "read_image": "io.images",
    "write_image": "io.images",
    "load_mesh": "io.meshio",
    "write_glb": "io.gltf_write",
    "unwrap": "mesh.unwrap",
    "lightmap_uvs": "mesh.unwrap",
    "vertex_normals": "mesh.geometry",
    "compute_tangents": "mesh.tangents",
    "corner_tangents": "mesh.tangents",
    "primitive_tangents": "mesh.tangents",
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
