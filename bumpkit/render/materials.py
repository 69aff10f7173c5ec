"""The special maps one draw uses, validated, and their upload to GL textures.

A :class:`Material` holds numpy images (row 0 = top) and factors; it knows
nothing about files. :func:`check_material` rejects maps that cannot be what
they claim (a one-channel "normal map" is a height map; a 32-bit integer image
is no texture), with a message naming the map.

Channel rules (documented handling rather than errors where a map is usable):
gloss / height maps use the first channel of an RGB(A) image; an alpha map with
2 or 4 channels uses its last (alpha) channel, otherwise its first; a float
normal map whose values go below zero is taken as raw [-1, 1] vectors and
re-encoded to [0, 1].
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..conventions import DEFAULT_CONVENTION, GREEN_SIGN
from ..errors import InputError

from .defaults import (ALPHA_MODES, DEFAULT_ALPHA_CUTOFF, DEFAULT_BASE_COLOR, DEFAULT_GLOSS,  # noqa: F401
                       DEFAULT_SPECULAR)
from .camera import set_uniform
from .textures import upload_texture

MAX_MAP_SIZE = 16384
#: maps the surface pass samples through a UV set and transform of their own (u_uvt_NAME, u_uvs_NAME)
UV_MAPS = {"base_map": "base", "normal_map": "normal", "gloss_map": "gloss", "alpha_map": "alpha",
           "emissive_map": "emissive", "occlusion_map": "occlusion", "metallic_map": "metallic"}

#: map field -> shader define
MAP_DEFINES = {
    "base_map": "HAS_BASE_MAP",
    "normal_map": "HAS_NORMAL_MAP",
    "lightmap": "HAS_LIGHTMAP",
    "gloss_map": "HAS_GLOSS_MAP",
    "alpha_map": "HAS_ALPHA_MAP",
    "emissive_map": "HAS_EMISSIVE_MAP",
    "occlusion_map": "HAS_OCCLUSION_MAP",
    "metallic_map": "HAS_METALLIC_MAP",
}
#: map field -> (sampler uniform, sRGB colour data?)
MAP_SAMPLERS = {
    "base_map": ("u_base_map", True),
    "normal_map": ("u_normal_map", False),
    "lightmap": ("u_lightmap", False),
    "gloss_map": ("u_gloss_map", False),
    "alpha_map": ("u_alpha_map", False),
    "emissive_map": ("u_emissive_map", True),
    "occlusion_map": ("u_occlusion_map", False),
    "metallic_map": ("u_metallic_map", False),
    "height_map": ("u_height_map", False),
}
#: maps the shaders read the red channel of (check_material leaves them one channel)
SCALAR_MAPS = frozenset({"gloss_map", "alpha_map", "occlusion_map", "metallic_map", "height_map"})


NORMAL_FRAMES = ("orthonormal", "mikktspace")


@dataclass
class Material:
    """Factors and optional maps, each an (H, W[, C]) uint8/uint16/float image, row 0 = top.

    Attributes
    ----------
    base_color : RGBA linear factor (multiplies ``base_map``, sRGB-decoded)
    normal_map : tangent-space normal map, RGB, in ``normal_convention``
    normal_scale : glTF normalTexture.scale (scales the map's x and y)
    normal_frame : how the tangent frame is rebuilt per pixel: "orthonormal" (T
        Gram-Schmidt against the normalised N) or "mikktspace" (MikkTSpace's own
        reconstruction: the interpolated, unnormalised T and N, B = w cross(N, T), what a
        baker synced to MikkTSpace encodes for; see ``encode`` in ``bumpkit/csrc/bake.c``)
    lightmap : linear irradiance, sampled with TEXCOORD_1 (``uvs1``); replaces the
        ambient + diffuse lighting
    gloss_map : gloss in [0, 1] (glTF roughness = 1 - gloss), times ``gloss``
    alpha_map : opacity in [0, 1]; without it the base colour's alpha is used
    alpha_mode : "opaque", "mask" (discard below ``alpha_cutoff``) or "blend"
    emissive_map : sRGB emissive colour, times ``emissive`` (linear RGB), added after lighting
    occlusion_map : ambient occlusion in [0, 1] (first channel; glTF occlusionTexture's red),
        darkening the ambient (indirect) light only, as glTF defines it:
        ambient x (1 + occlusion_strength x (ao - 1)); not applied over a light map
    height_map : displacement height in [0, 1] (first channel), moved by ``displace_scale``
    metallic, metallic_map : glTF metallicFactor and the metallic-roughness texture's blue
        channel (first channel here), in [0, 1]; only the "pbr" look reads them
    double_sided : glTF doubleSided: back faces drawn, lit with the reversed normal. False
        culls back faces (glTF's default for its materials; bumpkit's default for meshes
        without a material is True, since their winding carries no such promise)
    displace_relative : scale the displacement at each vertex by the local texel size over
        the mesh's mean (what a tangent-space normal map of the same height stands for on
        a UV layout whose scale varies, e.g. a conformal one)
    """

    base_color: tuple = DEFAULT_BASE_COLOR
    base_map: np.ndarray | None = None
    normal_map: np.ndarray | None = None
    normal_scale: float = 1.0
    normal_convention: str = DEFAULT_CONVENTION
    normal_frame: str = "orthonormal"
    lightmap: np.ndarray | None = None
    gloss_map: np.ndarray | None = None
    gloss: float = DEFAULT_GLOSS
    specular: float = DEFAULT_SPECULAR
    alpha_map: np.ndarray | None = None
    alpha_mode: str = "opaque"
    alpha_cutoff: float = DEFAULT_ALPHA_CUTOFF
    emissive_map: np.ndarray | None = None
    emissive: tuple = (0.0, 0.0, 0.0)
    occlusion_map: np.ndarray | None = None
    occlusion_strength: float = 1.0
    metallic: float = 0.0
    metallic_map: np.ndarray | None = None
    height_map: np.ndarray | None = None
    displace_scale: float = 0.0
    height_offset: float = 0.0
    displace_relative: bool = False
    double_sided: bool = True
    names: dict = field(default_factory=dict)  # map field -> source name for messages
    #: map field -> UV set (0: TEXCOORD_0, 1: TEXCOORD_1); unlisted maps use 0 (the light map 1)
    uv_sets: dict = field(default_factory=dict)
    #: map field -> (3, 3) affine transform of the internal (v-up) UVs before sampling
    #: (glTF KHR_texture_transform, see bumpkit.render.gltfmaterial.texture_transform_matrix)
    uv_transforms: dict = field(default_factory=dict)

    def uv_set(self, fld: str) -> int:
        return int(self.uv_sets.get(fld, 1 if fld == "lightmap" else 0))

    @property
    def uses_uv1(self) -> bool:
        """True when a map other than the light map samples TEXCOORD_1."""
        return any(getattr(self, f) is not None and self.uv_set(f) == 1 for f in UV_MAPS)

    @property
    def displaces(self) -> bool:
        return self.height_map is not None and float(self.displace_scale) != 0.0

    def defines(self) -> dict:
        d = {define: 1 for fld, define in MAP_DEFINES.items() if getattr(self, fld) is not None}
        if self.uses_uv1:
            d["NEEDS_UV1"] = 1
        if self.normal_map is not None and self.normal_frame == "mikktspace":
            d["NORMAL_FRAME_MIKKTSPACE"] = 1
        if self.alpha_mode == "mask":
            d["ALPHA_MASK"] = 1
        elif self.alpha_mode == "blend":
            d["ALPHA_BLEND"] = 1
        return d

    def with_(self, **changes) -> "Material":
        return replace(self, **changes)


def _label(material: Material, fld: str) -> str:
    source = material.names.get(fld)
    return f"{fld.replace('_', ' ')} {source}" if source else fld.replace("_", " ")


def _check_image(a, label: str) -> np.ndarray:
    a = np.asarray(a)
    if a.dtype not in (np.uint8, np.uint16) and a.dtype.kind != "f":
        raise InputError(f"{label}: unsupported pixel type {a.dtype} (expected 8-bit, 16-bit or float)")
    if a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in (1, 2, 3, 4)):
        raise InputError(f"{label}: expected an (H, W) or (H, W, 1..4) image, got shape {a.shape}")
    h, w = a.shape[:2]
    if not (1 <= h <= MAX_MAP_SIZE and 1 <= w <= MAX_MAP_SIZE):
        raise InputError(f"{label}: size {w}x{h} outside 1..{MAX_MAP_SIZE}")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        raise InputError(f"{label}: contains NaN or Inf")
    return a


def channel(a: np.ndarray, index: int) -> np.ndarray:
    return a if a.ndim == 2 else a[:, :, index]


def check_material(material: Material) -> Material:
    """Validate every map and factor; returns a material whose maps are ready to upload.

    Raises
    ------
    InputError
        Naming the map and what is wrong (pixel type, shape, channel count, values).
    """
    m = material
    if m.alpha_mode not in ALPHA_MODES:
        raise InputError(f"alpha mode {m.alpha_mode!r}: expected one of {', '.join(ALPHA_MODES)}")
    if not 0.0 <= float(m.alpha_cutoff) <= 1.0:
        raise InputError(f"alpha cutoff {m.alpha_cutoff}: must be in [0, 1]")
    if m.normal_frame not in NORMAL_FRAMES:
        raise InputError(f"normal frame {m.normal_frame!r}: expected one of {', '.join(NORMAL_FRAMES)}")
    if m.normal_convention not in GREEN_SIGN:
        raise InputError(f"normal-map convention {m.normal_convention!r}: expected one of {', '.join(GREEN_SIGN)}")
    for fld, uv_set in m.uv_sets.items():
        if uv_set not in (0, 1):
            raise InputError(f"{_label(m, fld)}: TEXCOORD_{uv_set}: only TEXCOORD_0 and TEXCOORD_1 are supported")
    for fld, t in m.uv_transforms.items():
        t = np.asarray(t, np.float64)
        if t.shape != (3, 3) or not np.isfinite(t).all():
            raise InputError(f"{_label(m, fld)}: texture transform must be a finite 3x3 matrix")
    for value, label in ((m.normal_scale, "normal scale"), (m.displace_scale, "displacement scale"),
                         (m.gloss, "gloss"), (m.specular, "specular")):
        if not np.isfinite(float(value)):
            raise InputError(f"{label} {value}: must be finite")
    if not 0.0 <= float(m.occlusion_strength) <= 1.0:
        raise InputError(f"occlusion strength {m.occlusion_strength}: must be in [0, 1]")
    if not 0.0 <= float(m.metallic) <= 1.0:
        raise InputError(f"metallic {m.metallic}: must be in [0, 1]")
    changes = {}
    for fld in MAP_DEFINES.keys() | {"height_map"}:
        a = getattr(m, fld)
        if a is None:
            continue
        label = _label(m, fld)
        a = _check_image(a, label)
        channels = 1 if a.ndim == 2 else a.shape[2]
        if fld == "normal_map":
            if channels < 3:
                raise InputError(f"{label}: a normal map needs 3 channels (RGB), got {channels}; "
                                 "a one-channel image is a height map (give it as the height map)")
            a = a[:, :, :3]
            if a.dtype.kind == "f" and a.min() < -1e-3:
                a = (a.astype(np.float32) + 1.0) * 0.5  # raw [-1, 1] vectors -> [0, 1] encoding
        elif fld in ("gloss_map", "height_map", "occlusion_map", "metallic_map"):
            a = channel(a, 0)
        elif fld == "alpha_map":
            a = channel(a, channels - 1 if channels in (2, 4) else 0)
        if fld in ("gloss_map", "alpha_map", "height_map", "occlusion_map", "metallic_map",
                   "lightmap") and a.dtype.kind == "f":
            if a.min() < 0.0 or (fld != "lightmap" and a.max() > 1.0 + 1e-6):
                raise InputError(f"{label}: float values outside [0, 1] "
                                 f"(range {float(a.min()):.4g} .. {float(a.max()):.4g})")
        changes[fld] = a
    return replace(m, **changes)


def normal_uv_frame(transform) -> np.ndarray:
    """(2, 2) float32: turns a transformed normal map's x/y into the untransformed tangent frame.

    The normal texture is sampled at ``t = A uv + b`` (``A`` the linear part of
    ``transform``, internal v-up UVs) while the tangents follow ``uv``. For the height the
    map stands for, ``grad_uv h = A^T grad_t H``: the map's x/y (the slopes in the texture's
    axes) belong in the tangent frame as ``A^T xy``. Only the orthogonal part ``Q`` of the
    polar decomposition ``A = Q P`` is applied (``Q^T``): a rotation or mirror turns the
    relief with the texture, a scale (tiling) leaves the map's strength as glTF viewers do.

    Parameters
    ----------
    transform : (3, 3) array or None (identity)
    """
    if transform is None:
        return np.eye(2, dtype=np.float32)
    a = np.asarray(transform, np.float64)[:2, :2]
    u, _, vt = np.linalg.svd(a)
    return (u @ vt).T.astype(np.float32)


class MaterialTextures:
    """GL textures of a checked material, bound to fixed texture units per draw.

    A map is uploaded on the first draw whose program samples it, so a map only another
    look reads (the metallic map, under the standard look) costs nothing.
    """

    def __init__(self, ctx, material: Material, *, mipmaps: bool = True):

        self.ctx = ctx
        self.material = material
        self.mipmaps = mipmaps
        self.textures = {}  # sampler uniform -> uploaded texture

    def _texture(self, fld: str, sampler: str, srgb: bool):
        texture = self.textures.get(sampler)
        if texture is None:
            # mipmapped normal maps average to shorter vectors; the shader renormalises.
            # Heights are sampled at exact level 0 (the displacement derivatives need texels)
            use_mips = self.mipmaps and fld != "height_map"
            texture = self.textures[sampler] = upload_texture(
                self.ctx, getattr(self.material, fld), srgb=srgb, mipmaps=use_mips, scalar=fld in SCALAR_MAPS,
                name=_label(self.material, fld))
        return texture

    def bind(self, program) -> None:
        for unit, (fld, (sampler, srgb)) in enumerate(MAP_SAMPLERS.items()):
            if getattr(self.material, fld) is not None and program.get(sampler, None) is not None:
                self._texture(fld, sampler, srgb).use(location=unit)
                program[sampler].value = unit

    def set_uniforms(self, program) -> None:

        m = self.material
        set_uniform(program, "u_base_color", np.asarray(m.base_color, np.float32))
        set_uniform(program, "u_normal_scale", float(m.normal_scale))
        set_uniform(program, "u_green_sign", float(GREEN_SIGN[m.normal_convention]))
        set_uniform(program, "u_gloss", float(m.gloss))
        set_uniform(program, "u_specular", float(m.specular))
        set_uniform(program, "u_alpha_cutoff", float(m.alpha_cutoff))
        set_uniform(program, "u_emissive", np.asarray(m.emissive, np.float32))
        set_uniform(program, "u_occlusion_strength", float(m.occlusion_strength))
        set_uniform(program, "u_metallic", float(m.metallic))
        set_uniform(program, "u_double_sided", bool(m.double_sided))
        for fld, short in UV_MAPS.items():
            set_uniform(program, f"u_uvt_{short}", np.asarray(m.uv_transforms.get(fld, np.eye(3)), np.float32))
            set_uniform(program, f"u_uvs_{short}", float(m.uv_set(fld)))
        set_uniform(program, "u_normal_uv_frame", normal_uv_frame(m.uv_transforms.get("normal_map")))
        self.bind(program)

    def release(self) -> None:
        for texture in self.textures.values():
            texture.release()
        self.textures.clear()
