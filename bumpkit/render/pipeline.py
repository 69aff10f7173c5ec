"""Mesh + material + views -> images: the render pipeline behind ``bumpkit render``.

A draw goes: upload (:class:`Scene`) -> for each camera: bind an offscreen
float target (optionally MSAA) -> the shading pass -> optional outline pass ->
resolve -> optional post passes on the colour texture -> read back -> sRGB
encode. Passes plug in by name:

``SHADING_MODES``
    mode -> draw function, called as ``function(scene, camera, **options)``
    with the target bound; it draws the mesh. ``"standard"`` is the surface pass.
``OUTLINE_METHODS``
    method -> draw function, called after shading as
    ``function(scenes, camera, **options)`` with the list of every scene in the frame.
post passes
    ``bumpkit.render.post.apply_post(ctx, texture, ops) -> texture`` on the
    resolved linear colour texture.

Colour is linear inside the pipeline (sRGB textures are decoded on sampling)
and encoded to sRGB on read-back; alpha is coverage/opacity (straight alpha out).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from ..mesh.model import MeshArrays, MeshFile, Primitive
from ..mesh.transform import box_corners, normal_matrix, placement_bounds, transformed_bounds
from ..progress import report as report_progress
from .camera import Camera, frame_bounds, parse_view
from .cel import (
    draw_cel,
    draw_culling_outline,
    draw_laplacian_outline,
    draw_prewitt_outline,
    draw_sobel_outline,
)
from .context import get_context
from .defaults import DEFAULT_MSAA, DEFAULT_SIZE, DEFAULT_VIEW
from .displace import (
    MAX_TESS_LEVEL,
    displaced_bounds,
    local_texel_scale,
    max_edge_length,
    subdivide_to,
    texels_per_unit,
)
from .frame import Light
from .gpumesh import GpuMesh
from .materials import UV_MAPS, Material, MaterialTextures, check_material
from .pbr import draw_pbr
from .post import apply_post
from .prepare import prepare_file
from .pattern_pass import draw_procedural_scene
from .surface import draw_surface
from .targets import RenderTarget, check_size
from ..maps.colour import linear_to_srgb

# imported, not named by string: the layering test (tests/test_layout.py) sees these imports
SHADING_MODES: dict[str, Callable] = {"standard": draw_surface, "cel": draw_cel,
                                      "procedural": draw_procedural_scene, "pbr": draw_pbr}
OUTLINE_METHODS: dict[str, Callable] = {
    "culling": draw_culling_outline,
    "laplacian": draw_laplacian_outline,
    "sobel": draw_sobel_outline,
    "prewitt": draw_prewitt_outline,
}
DEFAULT_BACKGROUND = (0.0, 0.0, 0.0, 0.0)
#: shading modes whose pass draws a scene's placements instanced (the surface pass); the
#: others, and every outline, get one scene per placement
INSTANCED_SHADING = frozenset({"standard", "pbr"})


def _resolve(table: dict, key: str, what: str):
    draw = table.get(key)
    if draw is None:
        raise InputError(f"{what} {key!r}: expected one of {', '.join(sorted(table)) or '(none available)'}")
    return draw


@dataclass
class Scene:
    """What every pass receives: the context, the mesh on the GPU, its material, the light."""

    ctx: object
    mesh: object  # GpuMesh
    textures: MaterialTextures
    light: Light
    model: np.ndarray = field(default_factory=lambda: np.eye(4, dtype=np.float32))
    arrays: MeshArrays | None = None
    texels_per_unit: float = 1.0
    bounds: np.ndarray | None = None  # world-space box including any displacement
    texels_per_segment: float = 1.0  # displacement density (see make_scene)
    instance_models: np.ndarray | None = None  # (k, 4, 4): drawn once per matrix (see place_all)
    max_edge: float = float("inf")  # a displaced mesh's longest edge (model units; see draw_displaced)

    @property
    def material(self) -> Material:
        return self.textures.material

    def release(self) -> None:
        self.mesh.release()
        self.textures.release()


def check_mesh_for_material(arrays: MeshArrays, material: Material, name: str = "mesh") -> None:
    """Raise InputError when the mesh lacks an attribute the material's maps need."""
    if arrays.normals is None:
        raise InputError(f"{name}: has no vertex normals (compute them first)")
    needs_uv = [f for f in (*UV_MAPS, "height_map") if getattr(material, f) is not None and material.uv_set(f) == 0]
    needs_uv1 = [f for f in UV_MAPS if getattr(material, f) is not None and material.uv_set(f) == 1]
    if needs_uv1 and arrays.uvs1 is None:
        raise InputError(f"{name}: has no second texture coordinates (TEXCOORD_1), needed by "
                         f"{', '.join(f.replace('_', ' ') for f in needs_uv1)}")
    if needs_uv and arrays.uvs is None:
        raise InputError(f"{name}: has no texture coordinates (TEXCOORD_0), needed by "
                         f"{', '.join(f.replace('_', ' ') for f in needs_uv)}; unwrap it first "
                         "(bumpkit unwrap MESH -o OUT.glb)")
    if material.lightmap is not None and arrays.uvs1 is None:
        raise InputError(f"{name}: the light map needs lightmap UVs (TEXCOORD_1)")
    if material.normal_map is not None and arrays.tangents is None:
        raise InputError(f"{name}: the normal map needs tangents (compute them first)")
    if material.displaces and material.normal_map is not None:
        raise InputError(f"{name}: a displacement and a normal map together are not supported: "
                         "the displaced geometry carries the relief the normal map would")


def make_scene(ctx, arrays: MeshArrays, material: Material, light: Light | None = None, *,
               model=None, mipmaps: bool = True, subdivide: bool = True, target_size=None,
               extent: float | None = None, name: str = "mesh") -> Scene:
    """Validate and upload a mesh and material.

    ``subdivide=False`` skips the CPU pre-split of a displaced mesh (enough when only its
    normals are wanted at the undisplaced points, as in :mod:`bumpkit.verify.height_check`).
    ``target_size`` (w, h) lets a displaced mesh be only as dense as the image can show:
    a vertex per texel, or per pixel-sized patch of texels when the map is finer than the
    image (``texels_per_unit x box diagonal / image size`` texels per segment, at least 1).
    ``extent``: the world size that image frames, when it shows more than this mesh (one
    mesh of a scene, drawn at many placements); default the mesh's box diagonal.
    """
    material = check_material(material)
    check_mesh_for_material(arrays, material, name)
    density = 1.0
    tps = 1.0
    scales = None
    if material.displaces:
        from dataclasses import replace as _replace

        density = texels_per_unit(arrays.positions, arrays.uvs, arrays.triangles, material.height_map.shape)
        if arrays.scales is None:
            scales = (local_texel_scale(arrays.positions, arrays.uvs, arrays.triangles, density,
                                        material.height_map.shape)
                      if material.displace_relative else np.ones(len(arrays.positions), np.float32))
            arrays = _replace(arrays, scales=scales)
        if target_size is not None:
            diagonal = float(np.linalg.norm(arrays.positions.max(0) - arrays.positions.min(0))) \
                if extent is None else float(extent)
            tps = max(1.0, density * diagonal / max(check_size(target_size)))
        if subdivide:
            # tessellation levels stay low on llvmpipe: split longer edges on the CPU first
            arrays = subdivide_to(arrays, MAX_TESS_LEVEL * tps / density)
        scales = arrays.scales
    mesh = GpuMesh(ctx, arrays.positions, arrays.triangles, normals=arrays.normals, uvs=arrays.uvs,
                   uvs1=arrays.uvs1 if (material.lightmap is not None or material.uses_uv1) else None,
                   tangents=arrays.tangents if material.normal_map is not None else None,
                   colors=arrays.colors, scales=scales)
    textures = MaterialTextures(ctx, material, mipmaps=mipmaps)
    local = mesh.bounds if not material.displaces else displaced_bounds(mesh.bounds, material)
    scene = Scene(ctx, mesh, textures, light or Light(), np.eye(4, dtype=np.float32), arrays, density,
                  local, tps, max_edge=max_edge_length(arrays.positions, arrays.triangles)
                  if material.displaces else float("inf"))
    return scene if model is None else place(scene, model)


def place(scene: Scene, model) -> Scene:
    """The same uploaded mesh and textures drawn with world matrix ``model`` (an instance).

    The returned scene shares GPU objects with ``scene``: release only the one
    :func:`make_scene` returned. ``bounds`` become the world-space box.
    """
    model = np.asarray(model, np.float64)
    normal_matrix(model)  # a singular matrix cannot be lit: refuse it here
    if scene.material.displaces or scene.arrays is None:
        bounds = transformed_bounds(box_corners(scene.bounds), model)
    else:
        bounds = transformed_bounds(scene.arrays.positions, model)
    return replace(scene, model=model.astype(np.float32), bounds=bounds.astype(np.float32))


def place_all(scene: Scene, models) -> Scene:
    """The uploaded mesh drawn once per world matrix of ``models`` (k, 4, 4), in one instanced
    draw per winding where the pass supports it (:data:`INSTANCED_SHADING`; others get
    :func:`expand_instances`). Shares GPU objects with ``scene`` as :func:`place` does;
    ``bounds`` become the world box of every placement."""
    models = np.asarray(models, np.float64)
    normal_matrix(models)  # a singular matrix cannot be lit: refuse it here
    points = box_corners(scene.bounds) if scene.material.displaces or scene.arrays is None \
        else scene.arrays.positions
    bounds = placement_bounds(points, models)
    return replace(scene, model=np.eye(4, dtype=np.float32), bounds=bounds.astype(np.float32),
                   instance_models=models.astype(np.float32))


def expand_instances(scenes) -> list[Scene]:
    """Scenes with ``instance_models`` as one placed scene per matrix (for passes that draw one model)."""
    out = []
    for scene in scenes:
        if scene.instance_models is None:
            out.append(scene)
        else:
            out.extend(place(replace(scene, instance_models=None), m) for m in scene.instance_models)
    return out


def placed_scenes(scenes: list[Scene], placements) -> list[Scene]:
    """``(mesh index, matrix)`` placements of uploaded ``scenes``: several placements of one
    opaque or masked mesh become one :func:`place_all` scene; the others (and blended
    materials, whose draw order matters) one :func:`place` scene each."""
    by_mesh: dict[int, list] = {}
    order = []
    for index, matrix in placements:
        scene = scenes[index]
        groupable = scene.material.alpha_mode != "blend"
        if groupable and index in by_mesh:
            by_mesh[index].append(matrix)
            continue
        if groupable:
            by_mesh[index] = [matrix]
        order.append((index, matrix, groupable))
    drawn = []
    for index, matrix, groupable in order:
        models = by_mesh[index] if groupable else [matrix]
        drawn.append(place(scenes[index], models[0]) if len(models) == 1 else place_all(scenes[index], models))
    return drawn


def cameras_for(bounds, views, size, **kwargs) -> list[Camera]:
    """Cameras framing ``bounds`` from each view (names or ``AZ,EL`` strings, or (az, el) pairs)."""
    w, h = check_size(size)
    cams = []
    for view in views:
        az, el = parse_view(view) if isinstance(view, str) else view
        label = view if isinstance(view, str) else f"{az:g},{el:g}"
        cams.append(frame_bounds(bounds, az, el, w / h, name=label, **kwargs))
    return cams


#: output encodings of render_mesh: sRGB 8-bit, sRGB 16-bit, linear float
ENCODINGS = ("srgb8", "srgb16", "linear")


def _straight(linear_rgba: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    rgba = np.asarray(linear_rgba, np.float32)
    alpha = np.clip(rgba[..., 3:4], 0.0, 1.0)
    rgb = np.where(alpha > 0, rgba[..., :3] / np.maximum(alpha, 1e-6), 0.0)
    return rgb, alpha


def encode_srgb8(linear_rgba: np.ndarray) -> np.ndarray:
    """(H, W, 4) float linear, premultiplied by coverage -> (H, W, 4) uint8 sRGB, straight alpha."""
    return encode_image(linear_rgba, "srgb8")


def encode_image(linear_rgba: np.ndarray, encoding: str = "srgb8") -> np.ndarray:
    """Frame -> output pixels: uint8 / uint16 sRGB, or float32 linear (all straight alpha)."""
    return _encode(*_straight(linear_rgba), encoding)


def encode_straight(rgba: np.ndarray, encoding: str = "srgb8") -> np.ndarray:
    """As :func:`encode_image` for a (H, W, 4) float linear image with straight alpha."""
    rgba = np.asarray(rgba, np.float32)
    return _encode(rgba[..., :3], np.clip(rgba[..., 3:4], 0.0, 1.0), encoding)


def _encode(rgb: np.ndarray, alpha: np.ndarray, encoding: str) -> np.ndarray:
    if encoding == "linear":
        return np.concatenate([np.maximum(rgb, 0.0), alpha], axis=-1).astype(np.float32)
    if encoding not in ENCODINGS:
        raise InputError(f"output encoding {encoding!r}: expected one of {', '.join(ENCODINGS)}")
    dtype, top = (np.uint8, 255.0) if encoding == "srgb8" else (np.uint16, 65535.0)
    out = np.empty(rgb.shape[:2] + (4,), dtype)
    out[..., :3] = np.round(linear_to_srgb(rgb) * top)
    out[..., 3] = np.round(alpha[..., 0] * top)
    return out


def render_scene(scene, cameras, size, *, shading: str = "standard", shading_options=None,
                 outline: str | None = None, outline_options=None, post=None,
                 msaa: int = DEFAULT_MSAA, background=DEFAULT_BACKGROUND, output: str = "color",
                 fmt: str = "rgba32f", progress=None) -> list[np.ndarray]:
    """Render one scene, or several into the same frames (a file's primitives), from each camera.

    Parameters
    ----------
    scene : Scene or list of Scene
    cameras : list of Camera
    size : (width, height)
    shading, shading_options : key of :data:`SHADING_MODES` and its keyword options
    outline, outline_options : key of :data:`OUTLINE_METHODS` (or None/"none") and options
    post : post ops for ``bumpkit.render.post.apply_post`` (None: none)
    msaa : MSAA samples (0 = off)
    background : RGBA clear colour (linear, premultiplied)
    output : "color", "normal" or "diffuse" (standard shading only)
    fmt : render target format (see :data:`bumpkit.render.targets.FORMATS`)
    progress : callable, optional
        Called as ``progress(frames_done, n_cameras)`` after each frame (:mod:`bumpkit.progress`).

    Returns
    -------
    list of (H, W, 4) float32
        Linear colour (premultiplied by coverage) and coverage, row 0 = top, one per
        camera; for ``output="normal"``, world-space normals and coverage.
    """
    scenes = list(scene) if isinstance(scene, (list, tuple)) else [scene]
    ctx = scenes[0].ctx
    draw = _resolve(SHADING_MODES, shading, "shading mode")
    draw_outline = _resolve(OUTLINE_METHODS, outline, "outline method") if outline not in (None, "none") else None
    if shading not in INSTANCED_SHADING or draw_outline is not None:
        scenes = expand_instances(scenes)
    options = dict(shading_options or {})
    if shading == "standard":
        options["output"] = output
    target = RenderTarget(ctx, size, fmt, samples=msaa)
    images = []
    try:
        for n_done, camera in enumerate(cameras):
            target.use(clear=background)
            # opaque and masked primitives first, blended ones over them
            for item in sorted(scenes, key=lambda s: s.material.alpha_mode == "blend"):
                draw(item, camera, **options)
            if draw_outline is not None:
                # once per frame with every primitive: an edge outline needs one depth/normal
                # buffer holding all of them, or each would outline its own hidden parts
                draw_outline(scenes, camera, **(outline_options or {}))
            if post:

                texture = apply_post(ctx, target.resolve(), post)
                try:
                    images.append(_read_texture(texture))
                finally:
                    texture.release()
            else:
                images.append(target.read().astype(np.float32))
            report_progress(progress, n_done + 1, len(cameras))
    finally:
        ctx.disable(ctx.DEPTH_TEST)
        target.release()
    return images


def _read_texture(texture) -> np.ndarray:
    w, h = texture.size
    data = np.frombuffer(texture.read(), np.float32).reshape(h, w, texture.components)
    if texture.components < 4:
        data = np.concatenate([data, np.ones((h, w, 4 - texture.components), np.float32)], axis=2)
    return np.ascontiguousarray(data[::-1])


def _placements(instances, n: int):
    for item in instances:
        index, matrix = (item.primitive, item.matrix) if hasattr(item, "matrix") else item
        if not 0 <= int(index) < n:
            raise InputError(f"instance of mesh {index}: only {n} meshes")
        yield int(index), matrix


def union_bounds(scenes) -> np.ndarray:
    boxes = np.stack([s.bounds for s in scenes])
    return np.stack([boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)])


def _from_loaded(loaded, material, instances):
    """A MeshFile or Primitive -> (MeshArrays list, materials, instances), as the CLI prepares them."""
    scene = prepare_file(loaded, materials=material)
    for line in scene.warnings + scene.notices:
        warnings.warn(line, stacklevel=3)
    return scene.meshes, scene.materials, scene.instances if instances is None else instances


def render_mesh(arrays, material=None, *, encoding: str = "srgb8", **kwargs) -> list[np.ndarray]:
    """Render a mesh with a material from named views; returns sRGB uint8 RGBA images.

    Parameters
    ----------
    arrays : MeshArrays, a list of them (drawn together), a loaded
        :class:`~bumpkit.mesh.model.MeshFile` or one :class:`~bumpkit.mesh.model.Primitive`
        A MeshFile or Primitive is prepared as ``bumpkit render`` does: its own
        materials (unless ``material`` is given), missing normals and tangents computed
        (each notice a :class:`UserWarning`), and a MeshFile's scene instances.
    material : Material, or a list (one per mesh), optional
    instances : sequence of :class:`bumpkit.mesh.model.Instance` (or (index, (4, 4) matrix)
        pairs), optional
        Where each mesh is drawn: ``index`` into ``arrays``, world matrix (a file's
        scene, ``MeshFile.instances``). Default: each mesh once, untransformed. The
        cameras frame the world-space bounds of every instance.
    light : Light, optional
    views : sequence of str or (azimuth, elevation)
    size : (width, height)
    msaa : int
        MSAA samples (0 = off).
    cameras : list of Camera, optional
        Overrides ``views``.
    encoding : {"srgb8", "srgb16", "linear"}
        Output pixels: uint8 or uint16 sRGB, or float32 linear colour.
    **kwargs
        Passed to :func:`render_scene` (shading, outline, post, background ...).

    Returns
    -------
    list of (H, W, 4) images (uint8 by default), straight alpha, row 0 = top.
    """
    if encoding not in ENCODINGS:
        raise InputError(f"output encoding {encoding!r}: expected one of {', '.join(ENCODINGS)}")
    return [encode_image(image, encoding) for image in render_frames(arrays, material, **kwargs)]


def render_frames(arrays, material=None, *, light: Light | None = None,
                  views=(DEFAULT_VIEW,), size=DEFAULT_SIZE, msaa: int = DEFAULT_MSAA, cameras=None,
                  ctx=None, instances=None, **kwargs) -> list[np.ndarray]:
    """:func:`render_mesh` before encoding: the (H, W, 4) float32 linear frames of
    :func:`render_scene` (colour premultiplied by coverage), one per camera."""
    if isinstance(arrays, (MeshFile, Primitive)):
        arrays, material, instances = _from_loaded(arrays, material, instances)
    items = arrays if isinstance(arrays, (list, tuple)) else [arrays]
    for item in items:
        if not isinstance(item, MeshArrays):
            raise InputError(f"render_mesh: expected MeshArrays, a MeshFile or a Primitive, "
                             f"not {type(item).__name__}")

    ctx = ctx or get_context()
    meshes = list(arrays) if isinstance(arrays, (list, tuple)) else [arrays]
    materials = list(material) if isinstance(material, (list, tuple)) else [material] * len(meshes)
    scenes = []
    try:
        for mesh, mat in zip(meshes, materials, strict=True):
            scenes.append(make_scene(ctx, mesh, mat or Material(), light, target_size=size))
        drawn = scenes if instances is None else placed_scenes(scenes, list(_placements(instances, len(scenes))))
        if not drawn:
            raise InputError("nothing to draw: the scene places no mesh")
        if cameras is None:
            cameras = cameras_for(union_bounds(drawn), views, size)
        return render_scene(drawn, cameras, size, msaa=msaa, **kwargs)
    finally:
        for scene in scenes:
            scene.release()
