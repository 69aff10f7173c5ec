"""Image-based lighting: an equirectangular environment, split-sum prefiltered on the CPU.

The split-sum approximation (Karis, "Real Shading in Unreal Engine 4", SIGGRAPH 2013;
as the Khronos glTF Sample Viewer does it, ``ibl_filtering.frag``):

- specular: the environment convolved with the GGX lobe for roughness r = i / (n - 1)
  at level i of one mip chain (n = V = R assumed), each output direction the weighted
  mean of the source directions l with weight D_GGX(n.h) max(n.l, 0) dω, h = (n + l) / |n + l|
  (the limit of the viewer's importance-sampled sum of L(l) n.l / sum n.l, done here as an
  exact sum over texels); level 0 is the environment itself (a mirror);
- diffuse: the cosine-weighted mean of the environment, E / π (the viewer's
  "Lambertian" map), so a uniform environment of radiance L gives L;
- the BRDF LUT: (A, B) with E_spec = F0 A + B over (n.v, roughness), GGX importance
  sampled with the height-correlated Smith visibility (glTF 2.0 spec appendix B).

The equirectangular mapping, one convention (the shader's ``equirect_uv`` in
``lib_pbr.glsl`` is its GLSL form): direction d (glTF +Y up) -> column
u = 0.5 + atan2(d.x, -d.z) / 2π, row (0 = top) acos(d.y) / π; so the image centre
looks along -Z, the direction the glTF default camera looks.

:func:`prefilter` computes all three once; with ``cache_dir`` the result is kept on disk
keyed by the environment's pixel hash, and :func:`environment_textures` keeps the GL
textures per context.
"""

from __future__ import annotations

import hashlib
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..io.outputs import write_bytes_atomic
from .textures import upload_mip_chain, upload_texture

#: widest specular level 0 kept (wider environments are box-filtered down to it)
BASE_WIDTH = 256
#: the smallest specular level's width (the roughness-1 level)
MIN_WIDTH = 8
IRRADIANCE_WIDTH = 32
LUT_SIZE = 64
LUT_SAMPLES = 512
#: bumped when the prefilter's output changes, so old disk caches are not reused
CACHE_VERSION = 1
_CHUNK = 1024


@dataclass(frozen=True)
class Prefiltered:
    """The split-sum inputs of one environment.

    Attributes
    ----------
    specular : list of (H_i, W_i, 3) float32, W_i = W_0 / 2^i, roughness i / (len - 1)
    irradiance : (h, w, 3) float32, cosine-weighted mean radiance (E / π)
    lut : (LUT_SIZE, LUT_SIZE, 2) float32, row = roughness, column = n.v (texel centres)
    key : hex digest of the environment's pixels and the prefilter's parameters
    """

    specular: list
    irradiance: np.ndarray
    lut: np.ndarray
    key: str


def equirect_directions(height: int, width: int) -> tuple[np.ndarray, np.ndarray]:
    """((H, W, 3) unit directions at texel centres, (H,) solid angle of a texel in each row)."""
    theta = (np.arange(height) + 0.5) * np.pi / height
    phi = (np.arange(width) + 0.5) * 2.0 * np.pi / width - np.pi
    st = np.sin(theta)[:, None]
    d = np.stack([st * np.sin(phi)[None, :], np.broadcast_to(np.cos(theta)[:, None], (height, width)),
                  -st * np.cos(phi)[None, :]], axis=-1)
    solid = (2.0 * np.pi / width) * (np.pi / height) * np.sin(theta)
    return d.astype(np.float32), solid.astype(np.float32)


def _box_resize(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """Area-average ``image`` down to (height, width) (each output texel the mean of its span)."""
    out = image.astype(np.float64)
    for axis, n in ((0, height), (1, width)):
        edges = np.round(np.linspace(0, out.shape[axis], n + 1)).astype(int)
        counts = np.diff(edges).reshape([-1 if a == axis else 1 for a in range(3)])
        out = np.add.reduceat(out, edges[:-1], axis=axis) / counts
    return out.astype(np.float32)


def check_environment(image: np.ndarray, name: str = "environment") -> np.ndarray:
    """An (H, W, 3) equirectangular radiance image, checked: finite, >= 0, about 2:1, >= 8x4."""
    a = np.asarray(image, np.float32)
    if a.ndim != 3 or a.shape[2] != 3:
        raise InputError(f"{name}: expected an (H, W, 3) radiance image, got shape {a.shape}")
    h, w = a.shape[:2]
    if w < MIN_WIDTH or h < MIN_WIDTH // 2 or not 1.5 <= w / h <= 2.5:
        raise InputError(f"{name}: {w}x{h} is not an equirectangular environment (2:1, at least "
                         f"{MIN_WIDTH}x{MIN_WIDTH // 2})")
    if not np.isfinite(a).all() or a.min() < 0.0:
        raise InputError(f"{name}: radiance must be finite and non-negative")
    return a


def _ggx_convolve(src: np.ndarray, out_h: int, out_w: int, alpha: float) -> np.ndarray:
    """Each output direction n: the D_GGX(n.h) max(n.l, 0) dω-weighted mean of ``src``."""
    sd, solid = equirect_directions(*src.shape[:2])
    sd = sd.reshape(-1, 3)
    radiance = src.reshape(-1, 3).astype(np.float32)
    area = np.repeat(solid, src.shape[1])
    nd = equirect_directions(out_h, out_w)[0].reshape(-1, 3)
    a2 = np.float32(alpha * alpha)
    out = np.empty((nd.shape[0], 3), np.float32)
    for start in range(0, nd.shape[0], _CHUNK):
        cos_nl = nd[start:start + _CHUNK] @ sd.T
        nh2 = np.maximum(cos_nl + 1.0, 0.0) * 0.5  # (n.h)^2 with h the half vector of n and l
        denom = nh2 * (a2 - 1.0) + 1.0
        w = a2 / (np.pi * denom * denom) * np.maximum(cos_nl, 0.0) * area
        out[start:start + _CHUNK] = (w @ radiance) / np.maximum(w.sum(axis=1, keepdims=True), 1e-30)
    return out.reshape(out_h, out_w, 3)


def _irradiance(src: np.ndarray, width: int) -> np.ndarray:
    small = _box_resize(src, width // 2, width)
    sd, solid = equirect_directions(width // 2, width)
    sd = sd.reshape(-1, 3)
    w = np.maximum(sd @ sd.T, 0.0) * np.repeat(solid, width)[None, :]
    w /= w.sum(axis=1, keepdims=True)  # exact for a uniform environment
    return (w @ small.reshape(-1, 3)).reshape(width // 2, width, 3).astype(np.float32)


def _hammersley(n: int) -> tuple[np.ndarray, np.ndarray]:
    i = np.arange(n, dtype=np.uint32)
    bits = i.copy()
    bits = ((bits << 16) | (bits >> 16)) & 0xFFFFFFFF
    bits = ((bits & 0x55555555) << 1) | ((bits & 0xAAAAAAAA) >> 1)
    bits = ((bits & 0x33333333) << 2) | ((bits & 0xCCCCCCCC) >> 2)
    bits = ((bits & 0x0F0F0F0F) << 4) | ((bits & 0xF0F0F0F0) >> 4)
    bits = ((bits & 0x00FF00FF) << 8) | ((bits & 0xFF00FF00) >> 8)
    return i / n, bits.astype(np.float64) / 2.0 ** 32


def visibility_ggx(n_dot_l, n_dot_v, alpha):
    """Height-correlated Smith visibility V = G / (4 n.l n.v) (glTF 2.0 spec, appendix B.3.2)."""
    a2 = alpha * alpha
    gv = n_dot_l * np.sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2)
    gl = n_dot_v * np.sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2)
    total = gv + gl
    return np.where(total > 0.0, 0.5 / np.where(total > 0.0, total, 1.0), 0.0)


def brdf_lut(size: int = LUT_SIZE, samples: int = LUT_SAMPLES) -> np.ndarray:
    """(size, size, 2) float32 split-sum (A, B): rows roughness, columns n.v, at texel centres.

    E_spec(n.v, r) = F0 A + B for Schlick's Fresnel; GGX importance sampling of h
    (alpha = r^2) with Hammersley points, A = 4/N sum (1 - Fc) V v.h n.l / n.h, B the same
    with Fc = (1 - v.h)^5 (the Sample Viewer's ``LUT`` pass).
    """
    xi1, xi2 = _hammersley(samples)
    c = (np.arange(size) + 0.5) / size
    n_dot_v = c[None, :, None]
    alpha = (c * c)[:, None, None]
    vx, vz = np.sqrt(1.0 - n_dot_v * n_dot_v), n_dot_v
    a2 = alpha * alpha
    cos_h = np.sqrt((1.0 - xi2) / (1.0 + (a2 - 1.0) * xi2))
    sin_h = np.sqrt(1.0 - cos_h * cos_h)
    phi = 2.0 * np.pi * xi1
    hx = sin_h * np.cos(phi)
    v_dot_h = vx * hx + vz * cos_h
    n_dot_l = 2.0 * v_dot_h * cos_h - vz
    ok = n_dot_l > 0.0
    nl = np.where(ok, n_dot_l, 0.0)
    v_pdf = visibility_ggx(nl, n_dot_v, alpha) * v_dot_h * nl / cos_h
    fc = (1.0 - v_dot_h) ** 5
    a = 4.0 * np.where(ok, (1.0 - fc) * v_pdf, 0.0).mean(axis=2)
    b = 4.0 * np.where(ok, fc * v_pdf, 0.0).mean(axis=2)
    return np.stack([a, b], axis=-1).astype(np.float32)


def environment_key(radiance: np.ndarray) -> str:
    a = np.ascontiguousarray(radiance, np.float32)
    h = hashlib.sha256(f"bumpkit-ibl-{CACHE_VERSION}-{BASE_WIDTH}-{LUT_SIZE}-{LUT_SAMPLES}-{a.shape}".encode())
    h.update(a.tobytes())
    return h.hexdigest()


def _compute(radiance: np.ndarray, key: str) -> Prefiltered:
    h, w = radiance.shape[:2]
    base = min(BASE_WIDTH, 1 << int(np.floor(np.log2(w))))
    level0 = _box_resize(radiance, base // 2, base)
    n_levels = int(np.log2(base // MIN_WIDTH)) + 1
    levels = [level0]
    pyramid = {base: level0}
    for i in range(1, n_levels):
        out_w = base >> i
        src_w = min(2 * out_w, BASE_WIDTH // 2)
        src = pyramid.setdefault(src_w, _box_resize(level0, src_w // 2, src_w))
        roughness = i / (n_levels - 1)
        levels.append(_ggx_convolve(src, out_w // 2, out_w, roughness * roughness))
    return Prefiltered(levels, _irradiance(level0, min(IRRADIANCE_WIDTH, base)), brdf_lut(), key)


def _load_cached(path: Path, key: str) -> Prefiltered | None:
    try:
        with np.load(path, allow_pickle=False) as data:
            n = int(data["levels"])
            return Prefiltered([data[f"specular{i}"] for i in range(n)], data["irradiance"], data["lut"], key)
    except (OSError, KeyError, ValueError):
        return None  # a missing or damaged cache file is recomputed


def _store(path: Path, result: Prefiltered) -> None:
    buf = io.BytesIO()
    arrays = {f"specular{i}": a for i, a in enumerate(result.specular)}
    np.savez(buf, levels=len(result.specular), irradiance=result.irradiance, lut=result.lut, **arrays)
    try:
        write_bytes_atomic(path, buf.getvalue(), force=True)
    except Exception:  # noqa: BLE001 - a cache that cannot be written is only slower next time
        pass


def prefilter(radiance: np.ndarray, *, cache_dir: str | Path | None = None,
              name: str = "environment") -> Prefiltered:
    """Split-sum prefilter an equirectangular environment (see the module notes).

    Parameters
    ----------
    radiance : (H, W, 3) float, linear, row 0 = up (+Y)
    cache_dir : folder to keep the result in, keyed by :func:`environment_key` (None: no disk cache)
    """
    radiance = check_environment(radiance, name)
    key = environment_key(radiance)
    path = Path(cache_dir) / f"ibl-{key[:32]}.npz" if cache_dir is not None else None
    if path is not None and path.is_file():
        cached = _load_cached(path, key)
        if cached is not None:
            return cached
    result = _compute(radiance, key)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        _store(path, result)
    return result


@dataclass
class EnvironmentTextures:
    """GL textures of a prefiltered environment: specular mip chain, irradiance, BRDF LUT."""

    specular: object
    irradiance: object
    lut: object
    levels: int

    def bind(self, program, first_unit: int) -> None:
        for offset, (uniform, texture) in enumerate((("u_env_specular", self.specular),
                                                     ("u_env_irradiance", self.irradiance),
                                                     ("u_brdf_lut", self.lut))):
            if program.get(uniform, None) is not None:
                texture.use(location=first_unit + offset)
                program[uniform].value = first_unit + offset


def environment_textures(ctx, radiance: np.ndarray, key: str, *, cache_dir=None,
                         name: str = "environment") -> EnvironmentTextures:
    """The GL textures of environment ``radiance`` (its :func:`environment_key` ``key``).

    Prefiltered and uploaded once per context (kept in ``ctx.extra``), the prefilter read
    from / kept in ``cache_dir`` when given.
    """
    cache = ctx.extra.setdefault("ibl", {}) if isinstance(getattr(ctx, "extra", None), dict) else {}
    found = cache.get(key)
    if found is None:
        pre = prefilter(radiance, cache_dir=cache_dir, name=name)
        specular = upload_mip_chain(ctx, pre.specular, repeat_x=True)
        irradiance = upload_texture(ctx, pre.irradiance, mipmaps=False)
        irradiance.repeat_y = False  # wraps around the up axis, not across the poles
        # (A, B, 0): two channels would be read as gray + alpha; row 0 = top = roughness 1
        ab0 = np.concatenate([pre.lut, np.zeros(pre.lut.shape[:2] + (1,), np.float32)], axis=2)
        lut = upload_texture(ctx, ab0[::-1], mipmaps=False, repeat=False)
        found = cache[key] = EnvironmentTextures(specular, irradiance, lut, len(pre.specular))
    return found
