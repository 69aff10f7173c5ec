"""A triangle mesh in GPU buffers, drawable with any bumpkit program.

Every program uses the standard attribute names ``in_position`` (vec3),
``in_normal`` (vec3), ``in_uv0`` / ``in_uv1`` (vec2, internal v-up UVs),
``in_tangent`` (vec4, glTF w convention) and ``in_color`` (vec4). A
:class:`GpuMesh` keeps one buffer per attribute and builds, per program, a
vertex array that binds just the attributes that program declares.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, RenderError

#: attribute name -> (components, mesh field)
ATTRIBUTES = {
    "in_position": (3, "positions"),
    "in_normal": (3, "normals"),
    "in_uv0": (2, "uvs"),
    "in_uv1": (2, "uvs1"),
    "in_tangent": (4, "tangents"),
    "in_color": (4, "colors"),
    "in_scale": (1, "scales"),  # per-vertex displacement scale factor (displace.glsl)
}


def _as_attribute(name: str, array, n: int | None, components: int) -> np.ndarray:
    a = np.ascontiguousarray(array, dtype=np.float32)
    if a.ndim != 2 or a.shape[1] != components or (n is not None and a.shape[0] != n):
        want = f"({n if n is not None else 'n'}, {components})"
        raise InputError(f"mesh attribute {name}: expected shape {want}, got {a.shape}")
    if not np.isfinite(a).all():
        raise InputError(f"mesh attribute {name}: contains NaN or Inf")
    return a


class GpuMesh:
    """Vertex and index buffers of one indexed triangle mesh.

    Parameters
    ----------
    ctx : moderngl.Context
    positions : (n, 3) float32
    triangles : (m, 3) int
        Indices into the vertex arrays.
    normals, tangents, uvs, uvs1, colors, scales : optional
        (n, 3), (n, 4), (n, 2), (n, 2), (n, 4), (n,) float32.
    """

    def __init__(self, ctx, positions, triangles, *, normals=None, uvs=None, uvs1=None,
                 tangents=None, colors=None, scales=None):
        self.ctx = ctx
        positions = _as_attribute("positions", positions, None, 3)
        n = positions.shape[0]
        tri = np.ascontiguousarray(triangles)
        if tri.ndim != 2 or tri.shape[1] != 3 or tri.shape[0] == 0:
            raise InputError(f"mesh triangles: expected shape (m, 3) with m > 0, got {tri.shape}")
        if tri.min() < 0 or tri.max() >= n:
            raise InputError(f"mesh triangles: indices outside [0, {n})")
        self.n_vertices = n
        self.n_triangles = tri.shape[0]
        self.bounds = np.stack([positions.min(axis=0), positions.max(axis=0)])
        if scales is not None:
            scales = np.asarray(scales, np.float32).reshape(-1, 1)
        fields = {"positions": positions, "normals": normals, "uvs": uvs, "uvs1": uvs1,
                  "tangents": tangents, "colors": colors, "scales": scales}
        self.buffers = {}
        for attr, (components, field) in ATTRIBUTES.items():
            value = fields[field]
            if value is None:
                continue
            data = _as_attribute(field, value, n, components)
            self.buffers[attr] = (ctx.buffer(data.tobytes()), f"{components}f" if components > 1 else "f")
        self.index_buffer = ctx.buffer(tri.astype(np.uint32).tobytes())
        self._vaos = {}

    def has(self, attribute: str) -> bool:
        return attribute in self.buffers

    def vertex_array(self, program, *, instances=None):
        """The vertex array binding this mesh to ``program`` (cached per program).

        ``instances``: a ``(buffer, format, *attribute names)`` entry of per-instance data
        (:mod:`bumpkit.render.instancing`) bound as well; that vertex array is not cached:
        the caller releases it.
        """
        key = program.glo
        vao = self._vaos.get(key) if instances is None else None
        if vao is not None:
            return vao
        content = []
        for attr in ATTRIBUTES:
            if attr not in program:
                continue
            if attr not in self.buffers:
                raise RenderError(f"the program needs vertex attribute {attr}, which the mesh lacks")
            buffer, fmt = self.buffers[attr]
            content.append((buffer, fmt, attr))
        if instances is not None:
            return self.ctx.vertex_array(program, [*content, instances], index_buffer=self.index_buffer,
                                         index_element_size=4)
        vao = self.ctx.vertex_array(program, content, index_buffer=self.index_buffer,
                                    index_element_size=4)
        self._vaos[key] = vao
        return vao

    def draw(self, program, *, patches: bool = False) -> None:
        """Draw all triangles with ``program`` (as 3-vertex patches for tessellation)."""
        import moderngl

        vao = self.vertex_array(program)
        if patches:
            self.ctx.patch_vertices = 3
            vao.render(moderngl.PATCHES)
        else:
            vao.render(moderngl.TRIANGLES)

    def release(self) -> None:
        for vao in self._vaos.values():
            vao.release()
        for buffer, _ in self.buffers.values():
            buffer.release()
        self.index_buffer.release()
        self._vaos.clear()
        self.buffers.clear()
