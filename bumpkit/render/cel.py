"""Cel shading and outlines (the course's "cel-shading").

Shading (``cel_surface.glsl``): ambient + diffuse, no specular; the diffuse term
is a 1D ramp texture read at s = max(0, L.N)::

    colour = base * (ambient + ramp(s) * light_colour)

with the bump-mapped normal N' when the material has a normal map. Ramps:

``classic``  the smooth ramp, ramp(s) = s (plain Lambert), linearly filtered;
``bands``    the thresholded ramp: ``bands`` flat levels k / (bands - 1),
             k = 0 .. bands - 1, band k covering s in [k / bands, (k + 1) / bands)
             (the last band includes s = 1); nearest filtering so the levels stay exact;
an image     a user's ramp, left (s = 0) to right (s = 1), its middle row; 8/16-bit
             images are sRGB colour (decoded), float images linear; nearest filtering,
             so a few-texel ramp keeps its hard steps.

Outlines, drawn after the shading into the same target:

``culling``  the back-face-culling trick: back faces pushed out along their normals
             by ``width`` pixels (in screen space) and drawn in the outline colour;
             the front faces cover them except in a band around the silhouette.
             Normals of vertices sharing a position are averaged for the push, so
             hard edges (split normals) do not open gaps in the outline.
``laplacian`` / ``sobel`` / ``prewitt``
             an edge filter over a deferred buffer of view-space normals and linear
             depth (depth in units of the mesh's bounding-box diagonal); a pixel whose
             normal or depth response exceeds ``threshold`` is outline. Responses are
             scaled so a unit step between neighbouring pixels gives 1 with each
             filter; the nine samples are ``width / 2`` pixels apart (at least 1), so
             the line is about ``width`` pixels wide.

These plug into :mod:`bumpkit.render.pipeline` (``SHADING_MODES["cel"]``,
``OUTLINE_METHODS``), called as ``function(scene, camera, **options)`` with the
frame's target bound.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..maps.filters import GRADIENT_KERNELS, KERNELS
from .camera import Camera, set_uniform
from .shaders import load_program
from ..maps.patterns import check_pattern
from .gpumesh import GpuMesh
from .post import fullscreen_vao, park_framebuffer
from .pattern_pass import PATTERN_DEFINES, pattern_origin
from .frame import check_undisplaced, scene_list, set_frame_uniforms
from .targets import RenderTarget
from ..maps.colour import srgb_to_linear
from .textures import GL_LINEAR, GL_NEAREST, as_rgba_float
from .frame import front_face

RAMP_KINDS = ("classic", "bands")
DEFAULT_RAMP = "bands"
DEFAULT_BANDS = 3
MAX_BANDS = 256
RAMP_SIZE = 256
MAX_RAMP_WIDTH = 16384

OUTLINE_METHODS = ("none", "culling", "laplacian", "sobel", "prewitt")
EDGE_FILTERS = {"laplacian": 0, "sobel": 1, "prewitt": 2}
#: each filter's response to a unit step edge (the scale the outline pass divides out)
EDGE_STEP_GAIN = {"laplacian": 3.0, "sobel": 4.0, "prewitt": 3.0}
DEFAULT_OUTLINE = "none"
DEFAULT_OUTLINE_WIDTH = 2.0
#: edge response above which a pixel is outline; the silhouette against the background
#: gives >= 1 with every filter, the smooth interior of a 64-px sphere < 0.3
DEFAULT_OUTLINE_THRESHOLD = 0.5
DEFAULT_DEPTH_WEIGHT = 1.0
DEFAULT_OUTLINE_COLOR = (0.0, 0.0, 0.0)
#: texture unit of the ramp: above those the material's maps take (0 ..)
RAMP_UNIT = 12
GBUFFER_UNIT = 13


# --- ramps (pure numpy) ------------------------------------------------------------------------
def check_bands(bands) -> int:
    if isinstance(bands, bool) or not isinstance(bands, (int, np.integer)) or not 1 <= bands <= MAX_BANDS:
        raise InputError(f"bands must be an integer in [1, {MAX_BANDS}], got {bands!r}")
    return int(bands)


def banded_ramp(bands: int = DEFAULT_BANDS, size: int = RAMP_SIZE) -> np.ndarray:
    """Thresholded ramp: (size, 3) float32 with ``bands`` levels k / (bands - 1).

    Texel i stands for s = i / (size - 1) (the shader maps s onto texel centres).
    """
    bands = check_bands(bands)
    s = np.arange(size, dtype=np.float64) / (size - 1)
    k = np.minimum(np.floor(s * bands), bands - 1)
    level = np.ones_like(s) if bands == 1 else k / (bands - 1)
    return np.repeat(level.astype(np.float32)[:, None], 3, axis=1)


def classic_ramp(size: int = RAMP_SIZE) -> np.ndarray:
    """Smooth ramp ramp(s) = s: (size, 3) float32."""
    s = np.linspace(0.0, 1.0, size, dtype=np.float32)
    return np.repeat(s[:, None], 3, axis=1)


def ramp_from_image(image: np.ndarray, name: str = "ramp image") -> np.ndarray:
    """A user's ramp image -> (W, 3) float32 linear: its middle row, left = unlit, right = lit."""

    a = np.asarray(image)
    if a.ndim not in (2, 3) or a.shape[1] < 1 or a.shape[1] > MAX_RAMP_WIDTH:
        raise InputError(f"{name}: expected an image 1..{MAX_RAMP_WIDTH} pixels wide, got shape {a.shape}")
    rgba = as_rgba_float(a, name)
    row = rgba[rgba.shape[0] // 2, :, :3]
    if a.dtype.kind != "f":
        row = srgb_to_linear(row)
    return np.ascontiguousarray(row, dtype=np.float32)


def make_ramp(ramp=DEFAULT_RAMP, bands: int = DEFAULT_BANDS) -> tuple[np.ndarray, bool]:
    """(W, 3) float32 ramp and whether to sample it nearest (True) or linearly.

    ``ramp`` is ``"classic"``, ``"bands"`` or an image array (see the module notes).
    """
    if isinstance(ramp, str):
        kind = ramp.strip().lower()
        if kind == "classic":
            return classic_ramp(), False
        if kind == "bands":
            return banded_ramp(bands), True
        raise InputError(f"ramp {ramp!r}: expected classic, bands or a ramp image")
    return ramp_from_image(ramp), True


def upload_ramp(ctx, ramp=DEFAULT_RAMP, bands: int = DEFAULT_BANDS):
    """The ramp as a W x 1 RGBA32F texture, clamped at both ends."""
    values, nearest = make_ramp(ramp, bands)
    rgba = np.ones((1, values.shape[0], 4), np.float32)
    rgba[0, :, :3] = values
    tex = ctx.texture((values.shape[0], 1), 4, rgba.tobytes(), dtype="f4")
    tex.repeat_x = tex.repeat_y = False
    f = GL_NEAREST if nearest else GL_LINEAR
    tex.filter = (f, f)
    return tex


# --- passes ------------------------------------------------------------------------------------
def _material_defines(scene) -> dict:
    material = scene.textures.material
    defines = {}
    if material.base_map is not None:
        defines["HAS_BASE_MAP"] = 1
    if material.normal_map is not None and scene.mesh.has("in_tangent"):
        defines["HAS_NORMAL_MAP"] = 1
    if material.alpha_mode == "mask":
        defines["ALPHA_MASK"] = 1
    if scene.mesh.has("in_uv1") and any(material.uv_set(f) == 1 for f in ("base_map", "normal_map")
                                        if getattr(material, f) is not None):
        defines["NEEDS_UV1"] = 1
    return defines


def draw_cel(scene, camera: Camera, *, ramp=DEFAULT_RAMP, bands: int = DEFAULT_BANDS,
             procedural: str | None = None, procedural_center: bool = False, **_ignored) -> None:
    """Draw ``scene`` cel-shaded into the bound target (depth-tested).

    Parameters
    ----------
    scene : bumpkit.render.pipeline.Scene
    camera : Camera
    ramp : ``"classic"``, ``"bands"`` or a ramp image array
    bands : number of levels of the ``bands`` ramp
    procedural : optional pattern name (:data:`bumpkit.maps.patterns.PATTERNS`) used as base colour
    procedural_center : centre the pattern on the mesh's bounding box, not the object origin
    """

    check_undisplaced(scene, "cel shading")
    ctx = scene.ctx
    defines = _material_defines(scene)
    if procedural:
        defines["PATTERN"] = PATTERN_DEFINES[check_pattern(procedural)]
    program = load_program(ctx, "cel_surface", defines)
    set_frame_uniforms(program, camera, scene.light, scene.model)
    set_uniform(program, "u_pattern_origin", pattern_origin(scene.mesh.bounds, procedural_center))
    scene.textures.set_uniforms(program)
    ramp_tex = upload_ramp(ctx, ramp, bands)

    try:
        ramp_tex.use(location=RAMP_UNIT)
        program["u_ramp"].value = RAMP_UNIT
        ctx.enable(ctx.DEPTH_TEST)
        ctx.front_face = front_face(scene.model)
        scene.mesh.draw(program)
    finally:
        ctx.front_face = "ccw"
        ramp_tex.release()


def check_outline_width(width) -> float:
    """``width`` as a float, or InputError unless it is in (0, 64] pixels."""
    try:
        w = float(width)
    except (TypeError, ValueError):
        raise InputError(f"outline width {width!r}: expected a number of pixels") from None
    if not np.isfinite(w) or not 0.0 < w <= 64.0:
        raise InputError(f"outline width {width!r}: must be in (0, 64] pixels")
    return w


def draw_culling_outline(scenes, camera: Camera, *, width=DEFAULT_OUTLINE_WIDTH,
                         color=DEFAULT_OUTLINE_COLOR, **_ignored) -> None:
    """Outline by back faces pushed out ``width`` pixels and drawn in ``color`` (bound target).

    ``scenes``: a Scene or a list of them (every primitive of the frame).
    """
    check_undisplaced(scenes, "the culling outline")
    for scene in scene_list(scenes):
        _draw_culling_outline(scene, camera, width, color)


def outline_normals(positions: np.ndarray, normals: np.ndarray) -> np.ndarray | None:
    """Normals averaged over vertices that share a position, or None when none differ.

    A mesh with hard edges has several vertices per corner with different normals;
    pushed out along those, the back faces pull apart and the outline has gaps at
    every hard edge. Pushed along the average, they stay joined.

    positions : (n, 3) float32; normals : (n, 3) float32. Returns (n, 3) float32.
    """
    _, group = np.unique(np.asarray(positions, np.float32), axis=0, return_inverse=True)
    group = group.ravel()
    n = np.asarray(normals, np.float64)
    total = np.zeros((group.max() + 1, 3))
    np.add.at(total, group, n)
    smooth = total[group]
    length = np.linalg.norm(smooth, axis=1, keepdims=True)
    # opposite normals on one position (a zero sum) keep their own
    smooth = np.where(length > 1e-6, smooth / np.maximum(length, 1e-12), n)
    if np.allclose(smooth, n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12), atol=1e-6):
        return None
    return smooth.astype(np.float32)


def _draw_culling_outline(scene, camera, width, color) -> None:

    ctx = scene.ctx
    width = check_outline_width(width)
    arrays = getattr(scene, "arrays", None)
    smooth = None
    if arrays is not None and arrays.normals is not None:
        smooth = outline_normals(arrays.positions, arrays.normals)
    mesh = scene.mesh if smooth is None else GpuMesh(ctx, arrays.positions, arrays.triangles, normals=smooth)
    try:
        _draw_pushed_back_faces(ctx, scene, mesh, camera, width, color)
    finally:
        if mesh is not scene.mesh:
            mesh.release()


def _draw_pushed_back_faces(ctx, scene, mesh, camera, width, color) -> None:

    program = load_program(ctx, "outline_culling")
    set_frame_uniforms(program, camera, scene.light, scene.model)
    vw, vh = ctx.viewport[2], ctx.viewport[3]
    set_uniform(program, "u_viewport", np.array([vw, vh], np.float32))
    set_uniform(program, "u_width", float(width))
    # a hundredth of a percent of the depth range: enough to lose every tie with the front faces
    set_uniform(program, "u_depth_push", 1e-4)
    set_uniform(program, "u_outline_color", np.asarray(color, np.float32))

    ctx.enable(ctx.DEPTH_TEST | ctx.CULL_FACE)
    ctx.front_face = front_face(scene.model)
    ctx.cull_face = "front"  # keep the back faces only
    try:
        mesh.draw(program)
    finally:
        ctx.cull_face = "back"
        ctx.front_face = "ccw"
        ctx.disable(ctx.CULL_FACE)


def _check_threshold(threshold) -> float:
    try:
        t = float(threshold)
    except (TypeError, ValueError):
        raise InputError(f"outline threshold {threshold!r}: expected a number") from None
    if not np.isfinite(t) or t <= 0.0:
        raise InputError(f"outline threshold {threshold!r}: must be a positive number")
    return t


def render_gbuffer(scenes, camera: Camera, size):
    """Deferred buffer (view normal, depth / bbox diagonal) of every scene, as a new RGBA32F RenderTarget."""

    scenes = scene_list(scenes)
    ctx = scenes[0].ctx
    target = RenderTarget(ctx, size, "rgba32f")
    target.use(clear=(0.0, 0.0, 0.0, 0.0))
    program = load_program(ctx, "outline_gbuffer")
    lo = np.min([s.bounds[0] for s in scenes], axis=0)
    hi = np.max([s.bounds[1] for s in scenes], axis=0)
    set_uniform(program, "u_depth_scale", float(max(np.linalg.norm(hi - lo), 1e-12)))
    ctx.enable(ctx.DEPTH_TEST)

    for scene in scenes:
        set_frame_uniforms(program, camera, scene.light, scene.model)
        ctx.front_face = front_face(scene.model)
        scene.mesh.draw(program)
    ctx.front_face = "ccw"
    return target


def draw_edge_outline(scenes, camera: Camera, *, method: str = "sobel", width=DEFAULT_OUTLINE_WIDTH,
                      threshold=DEFAULT_OUTLINE_THRESHOLD, depth_weight=DEFAULT_DEPTH_WEIGHT,
                      color=DEFAULT_OUTLINE_COLOR, **_ignored) -> None:
    """Outline by an edge filter over a deferred normal/depth buffer, blended over the bound target.

    ``scenes``: a Scene or a list of them; all go into one buffer, so a primitive hidden
    behind another is not outlined through it.
    """

    if method not in EDGE_FILTERS:
        raise InputError(f"edge outline {method!r}: expected one of {', '.join(EDGE_FILTERS)}")
    scenes = scene_list(scenes)
    check_undisplaced(scenes, f"the {method} outline")
    ctx = scenes[0].ctx
    width = check_outline_width(width)
    threshold = _check_threshold(threshold)
    frame = ctx.fbo
    viewport = ctx.viewport
    size = (viewport[2], viewport[3])
    gbuffer = render_gbuffer(scenes, camera, size)
    try:
        frame.use()
        ctx.viewport = viewport
        program = load_program(ctx, "outline_edge", {"EDGE_FILTER": EDGE_FILTERS[method]})
        if method == "laplacian":
            kx, ky = KERNELS["laplacian"], np.zeros((3, 3), np.float32)
        else:
            kx, ky = GRADIENT_KERNELS[method]
        # scaled so a unit step between neighbouring pixels responds 1 with every filter
        # (Laplacian 3, Sobel 4, Prewitt 3 unscaled): one threshold means the same for all three
        kx, ky = kx / EDGE_STEP_GAIN[method], ky / EDGE_STEP_GAIN[method]
        program["u_weights"].write(np.ascontiguousarray(kx, np.float32).tobytes())
        if "u_weights_y" in program:
            program["u_weights_y"].write(np.ascontiguousarray(ky, np.float32).tobytes())
        # samples on both sides of an edge respond: offsets of width/2 give a line ~width px wide
        set_uniform(program, "u_width", max(1, int(round(width / 2.0))))
        set_uniform(program, "u_threshold", threshold)
        set_uniform(program, "u_depth_weight", float(depth_weight))
        set_uniform(program, "u_outline_color", np.asarray(color, np.float32))
        gbuffer.texture.use(location=GBUFFER_UNIT)
        program["u_gbuffer"].value = GBUFFER_UNIT
        ctx.disable(ctx.DEPTH_TEST)
        ctx.enable(ctx.BLEND)
        # premultiplied "over": the outline covers the frame where e = 1
        ctx.blend_func = (ctx.ONE, ctx.ONE_MINUS_SRC_ALPHA, ctx.ONE, ctx.ONE_MINUS_SRC_ALPHA)

        fullscreen_vao(ctx, program).render(vertices=3)
    finally:
        ctx.disable(ctx.BLEND)
        ctx.blend_func = (ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA)
        ctx.enable(ctx.DEPTH_TEST)
        if ctx.fbo is gbuffer.fbo:
            park_framebuffer(ctx).use()
        gbuffer.release()
        frame.use()
        ctx.viewport = viewport


def draw_laplacian_outline(scene, camera, **options) -> None:
    draw_edge_outline(scene, camera, method="laplacian", **options)


def draw_sobel_outline(scene, camera, **options) -> None:
    draw_edge_outline(scene, camera, method="sobel", **options)


def draw_prewitt_outline(scene, camera, **options) -> None:
    draw_edge_outline(scene, camera, method="prewitt", **options)
