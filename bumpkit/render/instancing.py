"""Many placements of one uploaded mesh drawn in one call (GL instancing).

A file's scene can place one mesh thousands of times (a forest, bolts, tiles). Drawing
each placement on its own costs a program set-up and a draw call per placement; here the
mesh keeps its one set of vertex buffers and the placements become a per-instance buffer
of model matrices (``in_model``, ``in_normal_matrix``: ``surface.glsl`` compiled with
``INSTANCED``, see ``lib_transform.glsl``).

Mirrored placements (negative determinant) are drawn in a call of their own with the
winding flipped (glTF 2.0 3.7.4, :func:`bumpkit.render.frame.front_face`); the shader
flips their tangent w itself (``model_tangent``). That is what
:func:`bumpkit.mesh.transform.transform_arrays` does to a flattened copy, which
``tests/test_render_instancing.py`` compares with pixel by pixel.
"""

from __future__ import annotations

import numpy as np

from ..mesh.transform import normal_matrix


def instance_data(models: np.ndarray) -> np.ndarray:
    """(k, 4, 4) world matrices -> (k, 25) float32 per-instance attributes (GL column-major)."""
    models = np.asarray(models, np.float64)
    normals = normal_matrix(models)
    return np.concatenate([models.transpose(0, 2, 1).reshape(-1, 16),
                           normals.transpose(0, 2, 1).reshape(-1, 9)], axis=1).astype(np.float32)


def winding_groups(models: np.ndarray) -> list[np.ndarray]:
    """Indices of the placements that keep the winding and of those that mirror it (non-empty ones)."""
    det = np.linalg.det(np.asarray(models, np.float64)[:, :3, :3])
    return [idx for idx in (np.nonzero(det >= 0.0)[0], np.nonzero(det < 0.0)[0]) if idx.size]


def draw_instanced(mesh, program, models: np.ndarray, *, patches: bool = False) -> None:
    """Draw ``mesh`` (a GpuMesh) once per matrix of ``models`` (k, 4, 4) with ``program``
    (compiled with ``INSTANCED``; as 3-vertex patches for tessellation with ``patches``);
    the caller sets the winding for them."""
    import moderngl

    ctx = mesh.ctx
    buffer = ctx.buffer(instance_data(models).tobytes())
    try:
        vao = mesh.vertex_array(program, instances=(buffer, "16f 9f/i", "in_model", "in_normal_matrix"))
        try:
            if patches:
                ctx.patch_vertices = 3
            vao.render(moderngl.PATCHES if patches else moderngl.TRIANGLES, instances=len(models))
        finally:
            vao.release()
    finally:
        buffer.release()
