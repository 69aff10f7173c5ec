"""Tangent frames: MikkTSpace, the course's per-vertex formula, and the frame repair.

:func:`compute_tangents` (arrays in, glTF tangents out) is the one entry point of the
array core; :func:`primitive_tangents` applies it to a loaded
:class:`~bumpkit.mesh.model.Primitive` (normals, unwrapping, vertex splitting).
"""

from .compute import DEFAULT_METHOD, METHODS, CornerTangents, TangentResult, compute_tangents, corner_tangents
from .primitive import TangentStats, primitive_tangents, weld_primitive

__all__ = ["DEFAULT_METHOD", "METHODS", "CornerTangents", "TangentResult", "TangentStats",
           "compute_tangents", "corner_tangents", "primitive_tangents", "weld_primitive"]
