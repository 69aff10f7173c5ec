"""Scene radiance -> display values: exposure and tone mapping (the Khronos Sample Viewer's operators).

``neutral``
    Khronos PBR Neutral (Khronos, "PBR Neutral" tone mapping specification, 2024): base
    colours under a white light of radiance 1 come out as they are up to 0.76, highlights
    compress towards white with a little desaturation.
``aces``
    ACES filmic, Stephen Hill's fit of the RRT + ODT as the Sample Viewer's
    ``toneMapACES_Hill`` (sRGB -> ACES AP1-ish input matrix, rational fit, output matrix).
``none``
    Exposure only, clipped at 1 by the 8-bit encoding.

All operate on linear RGB (H, W, 3) float arrays, after ``2 ** EV`` exposure; the sRGB
encoding of the output is :func:`bumpkit.render.pipeline.encode_straight`'s.

Auto exposure (:func:`auto_exposure`): the EV that puts the 99th percentile of the covered
pixels' luminance at :data:`AUTO_TARGET` before tone mapping, so a plain untextured mesh
never clips and a dark one is not black.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

TONEMAPS = ("neutral", "aces", "none")
DEFAULT_TONEMAP = "neutral"
#: the luminance the 99th-percentile covered pixel gets under auto exposure (neutral's
#: compression starts at 0.76: 1.0 maps to 0.88, below 8-bit white)
AUTO_TARGET = 1.0
AUTO_PERCENTILE = 99.0
#: auto exposure stays within this many EV of 0
AUTO_EV_LIMIT = 10.0
#: Rec. 709 / sRGB primaries' luminance weights
LUMINANCE = np.array([0.2126, 0.7152, 0.0722], np.float32)

# toneMapACES_Hill (glTF Sample Viewer tonemapping.glsl), GLSL mat3 columns written as rows here
_ACES_IN = np.array([[0.59719, 0.35458, 0.04823],
                     [0.07600, 0.90834, 0.01566],
                     [0.02840, 0.13383, 0.83777]], np.float32)
_ACES_OUT = np.array([[1.60475, -0.53108, -0.07367],
                      [-0.10208, 1.10813, -0.00605],
                      [-0.00327, -0.07276, 1.07602]], np.float32)


def _rrt_and_odt_fit(v: np.ndarray) -> np.ndarray:
    a = v * (v + 0.0245786) - 0.000090537
    b = v * (0.983729 * v + 0.4329510) + 0.238081
    return a / b


def aces_hill(rgb: np.ndarray) -> np.ndarray:
    """ACES filmic (Hill's fit) of linear RGB (..., 3) -> [0, 1]."""
    c = np.asarray(rgb, np.float32) @ _ACES_IN.T
    c = _rrt_and_odt_fit(c) @ _ACES_OUT.T
    return np.clip(c, 0.0, 1.0).astype(np.float32)


def pbr_neutral(rgb: np.ndarray) -> np.ndarray:
    """Khronos PBR Neutral of linear RGB (..., 3) -> [0, 1] (the specification's reference code)."""
    start, desaturation = 0.8 - 0.04, 0.15
    c = np.asarray(rgb, np.float32)
    x = c.min(axis=-1, keepdims=True)
    offset = np.where(x < 0.08, x - 6.25 * x * x, 0.04)
    c = c - offset
    peak = c.max(axis=-1, keepdims=True)
    d = 1.0 - start
    safe = np.maximum(peak, 1e-12)
    new_peak = 1.0 - d * d / (safe + d - start)
    g = 1.0 - 1.0 / (desaturation * (safe - new_peak) + 1.0)
    compressed = c * (new_peak / safe)
    compressed = compressed * (1.0 - g) + new_peak * g
    return np.clip(np.where(peak < start, c, compressed), 0.0, 1.0).astype(np.float32)


def tonemap(rgb: np.ndarray, operator: str = DEFAULT_TONEMAP, ev: float = 0.0) -> np.ndarray:
    """Linear radiance (..., 3) x 2^ev through ``operator`` (one of :data:`TONEMAPS`)."""
    if operator not in TONEMAPS:
        raise InputError(f"tone mapping {operator!r}: expected one of {', '.join(TONEMAPS)}")
    if not np.isfinite(ev):
        raise InputError(f"exposure {ev}: must be finite")
    c = np.maximum(np.asarray(rgb, np.float32), 0.0) * np.float32(2.0 ** ev)
    if operator == "aces":
        return aces_hill(c)
    if operator == "neutral":
        return pbr_neutral(c)
    return c


def luminance(rgb: np.ndarray) -> np.ndarray:
    return np.asarray(rgb, np.float32)[..., :3] @ LUMINANCE


def auto_exposure(frames) -> float:
    """EV putting the 99th-percentile luminance of the covered pixels of ``frames`` at :data:`AUTO_TARGET`.

    ``frames``: (H, W, 4) linear premultiplied renders (alpha = coverage). 0 when nothing
    lit is covered; limited to +-:data:`AUTO_EV_LIMIT`.
    """
    values = []
    for frame in frames:
        f = np.asarray(frame, np.float32)
        px = f[f[..., 3] > 0.5]
        values.append(luminance(px) / px[:, 3])  # luminance is linear: of the straight colour
    lum = np.concatenate(values) if values else np.zeros(0, np.float32)
    if lum.size == 0:
        return 0.0
    top = float(np.percentile(lum, AUTO_PERCENTILE))
    if top <= 0.0:
        return 0.0
    return float(np.clip(np.log2(AUTO_TARGET / top), -AUTO_EV_LIMIT, AUTO_EV_LIMIT))


def display_frame(frame: np.ndarray, operator: str, ev: float) -> np.ndarray:
    """A (H, W, 4) linear premultiplied render -> (H, W, 4) display values, straight alpha.

    The colour of each covered pixel exposed and tone mapped, 0 where nothing is drawn (only
    the covered pixels go through the operator: the cost follows the mesh, not the frame).
    """
    f = np.asarray(frame, np.float32)
    covered = f[..., 3] > 0.0
    out = np.zeros_like(f)
    out[..., 3] = f[..., 3]
    px = f[covered]
    out[covered, :3] = tonemap(px[:, :3] / np.maximum(px[:, 3:4], 1e-6), operator, ev)
    return out
