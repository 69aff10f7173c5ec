"""Bake a procedural pattern into a texture over a mesh's UV atlas.

The mesh is rasterised in texture space (``gl_Position`` from its UVs, the
``BAKE`` variant of ``procedural_pattern.glsl``), each texel getting the pattern
at the object-space surface point it maps to, so the pattern travels as an
ordinary base-colour texture (in a glTF file, say). The texels around every
chart are then filled outwards (:func:`bumpkit.bake.padding.pad_map`) so bilinear filtering and
mipmaps near a chart border never pull in the empty background: no seams.

Conventions: UVs are internal v-up (:mod:`bumpkit.conventions`); the image is
returned row 0 = top, so texel (row, col) holds UV ((col + 0.5) / W,
1 - (row + 0.5) / H). Values are the course's display colours (sRGB-encoded
8-bit), ready to be a glTF ``baseColorTexture``.

Textures are sampled with wrapping (GL_REPEAT, glTF's default), so UVs outside
[0, 1] are wrapped into the unit square when baking (up to :data:`MAX_UV_TILES`
tiles per axis) and chart padding wraps across the texture's edges. Where
charts overlap (mirrored halves, tiling) the last triangle drawn wins.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..io.images import encode_png
from ..maps.patterns import check_pattern
from ..mesh.model import FileMaterial
from ..render.context import get_context
from ..render.gpumesh import GpuMesh
from ..render.post import park_framebuffer
from ..render.pattern_pass import pattern_origin, procedural_program
from ..render.targets import RenderTarget
from .padding import pad_map

DEFAULT_BAKE_SIZE = 1024
MAX_BAKE_SIZE = 8192
#: texels filled around each chart; 8 keeps bilinear sampling seam-free down to mip level 3
DEFAULT_PADDING = 8
_UV_TOLERANCE = 1e-4
#: UV tiles per axis wrapped into the texture (tiling UVs beyond this are refused)
MAX_UV_TILES = 4


@dataclass
class PatternBake:
    """image: (H, W, 3) uint8 sRGB colour; coverage: (H, W) bool, texels inside a triangle."""

    image: np.ndarray
    coverage: np.ndarray


def _check_size(size) -> int:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or not 1 <= size <= MAX_BAKE_SIZE:
        raise InputError(f"bake size {size!r}: must be an integer in [1, {MAX_BAKE_SIZE}]")
    return int(size)


def bake_pattern(positions: np.ndarray, uvs: np.ndarray, triangles: np.ndarray, pattern: str, *,
                 size: int = DEFAULT_BAKE_SIZE, padding: int = DEFAULT_PADDING, center: bool = False,
                 ctx=None, name: str = "mesh") -> PatternBake:
    """Bake a procedural pattern (:data:`bumpkit.maps.patterns.PATTERNS`) over a mesh's UVs.

    Parameters
    ----------
    positions : (n, 3) float32 object-space positions (the pattern's V)
    uvs : (n, 2) float32 internal v-up texture coordinates in [0, 1]
    triangles : (m, 3) int
    pattern : pattern name
    size : texture width and height in texels
    padding : texels filled around every chart (:func:`bumpkit.bake.padding.pad_map`)
    center : centre the pattern on the bounding box of the positions the triangles use,
        instead of the object-space origin (the course's V)
    ctx : moderngl.Context, optional
    name : how error messages name the mesh

    Returns
    -------
    PatternBake
    """

    pattern = check_pattern(pattern)
    size = _check_size(size)
    if isinstance(padding, bool) or not isinstance(padding, (int, np.integer)) or not 0 <= padding <= 256:
        raise InputError(f"bake padding {padding!r}: must be an integer in [0, 256]")
    if uvs is None:
        raise InputError(f"{name}: has no texture coordinates to bake into; unwrap it first "
                         "(bumpkit tangents unwraps a mesh without UVs)")
    uvs = np.asarray(uvs, np.float32)
    positions = np.asarray(positions, np.float32)
    if uvs.ndim != 2 or uvs.shape != (positions.shape[0], 2):
        raise InputError(f"{name}: UVs of shape {uvs.shape} do not match {positions.shape[0]} vertices")
    if not np.isfinite(uvs).all() or not np.isfinite(positions).all():
        raise InputError(f"{name}: positions or UVs contain NaN or Inf")
    used = np.unique(np.asarray(triangles).ravel()) if np.size(triangles) else np.zeros(0, int)
    tiles = [(0, 0)]
    if used.size:
        lo = np.floor(uvs[used].min(axis=0) + _UV_TOLERANCE).astype(int)
        hi = np.floor(uvs[used].max(axis=0) - _UV_TOLERANCE).astype(int)
        if np.any(hi - lo + 1 > MAX_UV_TILES):
            raise InputError(f"{name}: UVs span {hi[0] - lo[0] + 1} x {hi[1] - lo[1] + 1} unit tiles "
                             f"(u {uvs[used, 0].min():.3g}..{uvs[used, 0].max():.3g}, v "
                             f"{uvs[used, 1].min():.3g}..{uvs[used, 1].max():.3g}); at most "
                             f"{MAX_UV_TILES} per axis are wrapped into one texture")
        tiles = [(i, j) for i in range(lo[0], hi[0] + 1) for j in range(lo[1], hi[1] + 1)]
    ctx = ctx or get_context()
    mesh = GpuMesh(ctx, positions, triangles, uvs=uvs)
    target = RenderTarget(ctx, (size, size), "rgba32f")
    try:
        target.use(clear=(0.0, 0.0, 0.0, 0.0))
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE | ctx.BLEND)
        program = procedural_program(ctx, pattern, bake=True)
        if "u_pattern_origin" in program:
            box = positions[used] if used.size else positions
            program["u_pattern_origin"].value = tuple(
                float(x) for x in pattern_origin(np.stack([box.min(axis=0), box.max(axis=0)]), center))
        for i, j in tiles:  # UVs outside [0, 1] wrap, as a repeat sampler reads them
            program["u_uv_offset"].value = (float(-i), float(-j))
            mesh.draw(program)
        rgba = target.read()
    finally:
        park_framebuffer(ctx).use()
        target.release()
        mesh.release()
    coverage = rgba[..., 3] > 0.5
    colour = pad_map(rgba[..., :3], coverage, padding)
    image = np.rint(np.clip(colour, 0.0, 1.0) * 255.0).astype(np.uint8)
    return PatternBake(image, coverage)


def with_base_colour_texture(primitives, image: np.ndarray, *, name: str = "baked") -> list:
    """Copies of ``primitives`` whose material is ``image`` as base colour (for a glTF file).

    primitives : list of :class:`bumpkit.io.meshio.Primitive`; image : (H, W, 3|4) uint8 sRGB.
    The input's materials are replaced (the baked texture is the whole material).
    """
    import dataclasses

    material = FileMaterial(name=name, base_color_texture=encode_png(np.ascontiguousarray(image)),
                        mime_type="image/png")
    return [dataclasses.replace(p, material=material, source_ref=None) for p in primitives]


def sample_bilinear(image: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear lookup like a GL_REPEAT sampler at internal v-up UVs.

    image: (H, W, C) array, row 0 = top; uv: (k, 2). Returns (k, C) float64.
    """
    img = np.asarray(image, np.float64)
    h, w = img.shape[:2]
    x = np.asarray(uv[:, 0], np.float64) * w - 0.5
    y = (1.0 - np.asarray(uv[:, 1], np.float64)) * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    x0 = x0.astype(int)
    y0 = y0.astype(int)
    xs = (np.stack([x0, x0 + 1]) % w)
    ys = np.stack([y0, y0 + 1]) % h
    top = img[ys[0], xs[0]] * (1 - fx) + img[ys[0], xs[1]] * fx
    bottom = img[ys[1], xs[0]] * (1 - fx) + img[ys[1], xs[1]] * fx
    return top * (1 - fy) + bottom * fy
