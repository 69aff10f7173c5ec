"""The displacement pass: the mesh moved along its normals by a height map (``displace.glsl``).

Tessellation makes the mesh dense enough to carry the map: each input edge is
split into about ``length x texels_per_unit / texels_per_segment`` segments,
so at the default one segment per texel the displaced surface has a vertex per
texel of the height map. Tessellation levels stay at or below
``MAX_TESS_LEVEL`` = 12: Mesa llvmpipe (LLVM 15) drops and scrambles patches
from level 16 up although GL allows 64 (measured: 11% of a quad's pixels lost
at level 23), so edges longer than that are first split on the CPU
(:func:`subdivide_to`).
Normals of the displaced surface are recomputed in the evaluation shader from
its partial derivatives (see the shader's header), independent of any tangent
attribute.
"""

from __future__ import annotations

import numpy as np

from .camera import Camera, set_uniform
from .shaders import load_program
from ..mesh.model import MeshArrays
from .frame import OUTPUTS, set_culling, set_frame_uniforms
from .instancing import draw_instanced, winding_groups

DEFAULT_TEXELS_PER_SEGMENT = 1.0
MAX_TESS_LEVEL = 12


def texels_per_unit(positions, uvs, triangles, map_shape, weights=None) -> float:
    """Texels of a (H, W) map per world unit, averaged over the mesh (sqrt of area ratio).

    ``weights`` (m,): how many times each triangle counts (a mesh drawn at several
    placements, :class:`bumpkit.mesh.scene.PlacedScene`); default once each."""
    p = np.asarray(positions, np.float64)[triangles]
    t = np.asarray(uvs, np.float64)[triangles]
    w_tri = 1.0 if weights is None else np.asarray(weights, np.float64)
    world = (0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1) * w_tri).sum()
    e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    uv_area = (0.5 * np.abs(e1[:, 0] * e2[:, 1] - e2[:, 0] * e1[:, 1]) * w_tri).sum()
    h, w = map_shape[:2]
    if world <= 0 or uv_area <= 0:
        return float(max(h, w))
    return float(np.sqrt(uv_area * w * h / world))


def local_texel_scale(positions, uvs, triangles, mean_texels_per_unit: float, map_shape) -> np.ndarray:
    """(n,) float32: world size of a texel around each vertex / the mesh's mean texel size.

    Per triangle sqrt(world area / texel area) x mean texels per unit, averaged onto the
    vertices weighted by world area. 1 everywhere on a uniformly scaled UV layout; on a
    conformal layout (Spot's) it spans about 0.3 .. 3.
    """
    p = np.asarray(positions, np.float64)[triangles]
    t = np.asarray(uvs, np.float64)[triangles]
    h, w = map_shape[:2]
    world = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    e1, e2 = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
    texels = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e2[:, 0] * e1[:, 1]) * w * h
    ok = (texels > 0) & (world > 0)
    tri_scale = np.where(ok, np.sqrt(world / np.where(ok, texels, 1.0)) * mean_texels_per_unit, 0.0)
    weight = np.where(ok, world, 0.0)
    n = len(positions)
    num = np.zeros(n)
    den = np.zeros(n)
    for k in range(3):
        np.add.at(num, triangles[:, k], tri_scale * weight)
        np.add.at(den, triangles[:, k], weight)
    return np.where(den > 0, num / np.maximum(den, 1e-300), 1.0).astype(np.float32)


def max_edge_length(positions, triangles) -> float:
    """The longest triangle edge (model units)."""
    p = np.asarray(positions, np.float32)
    t = np.asarray(triangles)
    return float(max(np.linalg.norm(p[t[:, a]] - p[t[:, b]], axis=1).max() for a, b in ((0, 1), (1, 2), (2, 0))))


def subdivide_to(arrays, max_edge: float, max_rounds: int = 8, max_triangles: int = 2_000_000):
    """Split edges longer than ``max_edge`` (world units) at their midpoints until none is left.

    Edges are split by a global per-edge decision, so both triangles of an edge agree and
    the result has no cracks; a triangle with 1, 2 or 3 split edges becomes 2, 3 or 4
    triangles (same orientation). Only long edges are split, so large flat faces get
    dense while small triangles stay as they are. Every vertex attribute is interpolated
    linearly, normals renormalised. Stops after ``max_rounds`` rounds or before the
    triangle count would pass ``max_triangles``. Returns a new
    :class:`~bumpkit.render.pipeline.MeshArrays`.
    """

    names = ("positions", "normals", "uvs", "uvs1", "tangents", "colors", "scales")
    fields = {k: getattr(arrays, k) for k in names}
    if fields["scales"] is not None:
        fields["scales"] = np.asarray(fields["scales"], np.float32).reshape(-1, 1)
    tri = np.asarray(arrays.triangles, np.int64)
    for _ in range(max_rounds):
        p = fields["positions"]
        m = len(tri)
        edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])  # edge k of tri j at k*m+j
        key = np.sort(edges, axis=1)
        unique, inverse = np.unique(key, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        long = np.linalg.norm(p[unique[:, 0]] - p[unique[:, 1]], axis=1) > max_edge
        if not long.any():
            break
        split = long[inverse].reshape(3, m).T  # (m, 3): edges 01, 12, 20 split?
        if m + int(split.sum()) > max_triangles:
            break
        n = len(p)
        new_index = np.full(len(unique), -1, np.int64)
        new_index[long] = n + np.arange(int(long.sum()))
        for name, value in fields.items():
            if value is not None:
                mid = 0.5 * (value[unique[long, 0]] + value[unique[long, 1]])
                fields[name] = np.concatenate([value, mid]).astype(np.float32)
        mids = new_index[inverse].reshape(3, m).T  # (m, 3) midpoint ids or -1
        count = split.sum(axis=1)
        out = [tri[count == 0]]
        # rotate each split triangle so its pattern starts at edge 0: corners (a, b, c), edges ab, bc, ca
        for c in (1, 2, 3):
            sel = np.where(count == c)[0]
            if not len(sel):
                continue
            t, e, s_ = tri[sel], mids[sel], split[sel]
            if c == 1:
                shift = np.argmax(s_, axis=1)  # the split edge
            elif c == 2:
                shift = (np.argmin(s_, axis=1) + 1) % 3  # start after the unsplit edge
            else:
                shift = np.zeros(len(sel), np.int64)
            idx = (np.arange(3)[None, :] + shift[:, None]) % 3
            a, b, cc = (np.take_along_axis(t, idx, 1)[:, k] for k in range(3))
            mab, mbc, mca = (np.take_along_axis(e, idx, 1)[:, k] for k in range(3))
            if c == 1:
                out += [np.stack([a, mab, cc], 1), np.stack([mab, b, cc], 1)]
            elif c == 2:  # edges ab and bc split, ca kept
                out += [np.stack([a, mab, cc], 1), np.stack([mab, b, mbc], 1), np.stack([mab, mbc, cc], 1)]
            else:
                out += [np.stack(q, 1) for q in ((a, mab, mca), (mab, b, mbc), (mca, mbc, cc), (mab, mbc, mca))]
        tri = np.concatenate(out)
    if fields["scales"] is not None:
        fields["scales"] = fields["scales"].reshape(-1)
    if fields["normals"] is not None:
        nrm = fields["normals"]
        fields["normals"] = (nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-20)).astype(np.float32)
    return MeshArrays(triangles=tri.astype(np.int32), **fields)


def displaced_bounds(bounds: np.ndarray, material) -> np.ndarray:
    """Bounding box grown by the largest displacement."""
    h = np.asarray(material.height_map)
    hmax = 1.0 if h.dtype.kind != "f" else float(np.abs(h).max())
    reach = abs(float(material.displace_scale)) * (hmax + abs(float(material.height_offset)))
    return np.stack([bounds[0] - reach, bounds[1] + reach])


def draw_displaced(scene, camera: Camera, *, output: str = "color",
                   texels_per_segment: float = DEFAULT_TEXELS_PER_SEGMENT, move: bool = True) -> None:
    """Draw the displaced mesh into the bound target.

    Parameters
    ----------
    scene : bumpkit.render.pipeline.Scene
        Its material must have ``height_map``; ``scene.texels_per_unit`` sets the density.
    output : {"color", "normal", "diffuse"}
    texels_per_segment : float
        Texels of the height map per tessellated segment (1 = a vertex per texel).
    move : bool
        False keeps the vertices on the input surface while still writing the displaced
        surface's normals (verification at corresponding surface points).

    Where tessellation would add nothing (unmoved vertices, or every edge of the mesh
    within one segment: ``scene.max_edge``) and the material has no base-colour or gloss
    map, the surface is drawn without it (``displace_surface.glsl``, same surface).
    """

    ctx = scene.ctx
    material = scene.textures.material
    models = getattr(scene, "instance_models", None)
    segment = float(texels_per_segment) / max(float(scene.texels_per_unit), 1e-300)  # world length
    untessellated = (not move or getattr(scene, "max_edge", np.inf) <= segment) and all(
        getattr(material, f) is None for f in ("base_map", "gloss_map"))
    if untessellated:  # every level would be 1: the same surface without tessellation
        defines = {k: 1 for k, on in ((OUTPUTS[output], OUTPUTS[output] is not None),
                                      ("INSTANCED", models is not None)) if on}
        program = load_program(ctx, "displace_surface", defines)
        set_frame_uniforms(program, camera, scene.light, scene.model)
        scene.textures.set_uniforms(program)
        set_uniform(program, "u_displace_scale", float(material.displace_scale))
        set_uniform(program, "u_height_offset", float(material.height_offset))
        set_uniform(program, "u_move", 1.0 if move else 0.0)
        _draw(scene, program, models, patches=False)
        return
    defines = {k: v for k, v in material.defines().items() if k in ("HAS_BASE_MAP", "HAS_GLOSS_MAP")}
    if scene.mesh.has("in_uv1") and any(material.uv_set(f) == 1 for f in ("base_map", "gloss_map")
                                        if getattr(material, f) is not None):
        defines["NEEDS_UV1"] = 1  # the base colour or gloss map samples TEXCOORD_1
    if OUTPUTS[output]:
        defines[OUTPUTS[output]] = 1
    if models is not None:
        defines["INSTANCED"] = 1
    program = load_program(ctx, "displace", defines)
    set_frame_uniforms(program, camera, scene.light, scene.model)
    scene.textures.set_uniforms(program)
    program["u_displace_scale"].value = float(material.displace_scale)
    program["u_height_offset"].value = float(material.height_offset)
    program["u_texels_per_unit"].value = float(scene.texels_per_unit)
    # unmoved vertices need no density: the normals are evaluated per fragment
    program["u_texels_per_segment"].value = float(texels_per_segment) if move else 1e30
    program["u_max_tess_level"].value = float(MAX_TESS_LEVEL)
    program["u_move"].value = 1.0 if move else 0.0
    _draw(scene, program, models, patches=True)


def _draw(scene, program, models, *, patches: bool) -> None:
    """The mesh drawn once (``scene.model``) or at each of ``models`` (instanced), depth tested."""
    ctx = scene.ctx
    material = scene.textures.material
    ctx.enable(ctx.DEPTH_TEST)
    try:
        if models is None:
            set_culling(ctx, material, scene.model)
            scene.mesh.draw(program, patches=patches)
        else:
            for group in winding_groups(models):  # mirrored placements wind the other way
                set_culling(ctx, material, models[group[0]])
                draw_instanced(scene.mesh, program, models[group], patches=patches)
    finally:
        ctx.disable(ctx.CULL_FACE)
        ctx.front_face = "ccw"
