"""Colour conversions from the course: gray, sepia and heat signature.

Pure functions on float images in [0, 1] with colour in the last axis
(``(..., 3)`` RGB). :func:`bumpkit.maps.filters.apply_filters` wraps them for
8/16-bit images and alpha channels; the GPU post pass
(``bumpkit/shaders/post_colour.glsl``) evaluates the same formulas with the
same constants, which it receives from this module as uniforms.

Notes
-----
gray   = 0.299 R + 0.587 G + 0.114 B (NTSC / BT.601 luma,
         :data:`bumpkit.conventions.LUMA_WEIGHTS`).
sepia  = clamp(gray * (1.2, 1.0, 0.8), 0, 1): the course's "facteurs NTSC +
         modulation du niveau de gris par composante RVB (1.2, 1.0, 0.8)".
heat   = gray looked up in a thermal ramp (the course's heat-signature shader
         reads a 1D texture at s = gray). The ramp is :data:`HEAT_RAMP`:
         piecewise linear, cold black-blue through cyan, green, yellow and red to
         white-hot. It is evaluated analytically (not from an 8-bit texture) so
         the CPU and GPU agree to float precision.
"""

from __future__ import annotations

import numpy as np

from ..conventions import LUMA_WEIGHTS

#: Per-channel modulation of gray for sepia (the course's constants).
SEPIA_TINT = np.array([1.2, 1.0, 0.8], dtype=np.float32)

#: Thermal ramp: stop positions (k,) and RGB colours (k, 3), piecewise linear
#: from cold (dark blue) to white-hot.
HEAT_STOPS = np.array([0.0, 0.15, 0.35, 0.5, 0.65, 0.85, 1.0], dtype=np.float32)
HEAT_COLOURS = np.array([
    [0.0, 0.0, 0.5],   # coldest: dark blue
    [0.0, 0.0, 1.0],   # blue
    [0.0, 1.0, 1.0],   # cyan
    [0.0, 1.0, 0.0],   # green
    [1.0, 1.0, 0.0],   # yellow
    [1.0, 0.0, 0.0],   # red
    [1.0, 1.0, 1.0],   # hottest: white
], dtype=np.float32)
HEAT_RAMP = (HEAT_STOPS, HEAT_COLOURS)

COLOUR_OPS = ("gray", "sepia", "heat")


def luma(rgb: np.ndarray) -> np.ndarray:
    """BT.601 luma of an RGB image.

    Parameters
    ----------
    rgb : (..., 3) float array, values in [0, 1].

    Returns
    -------
    (...) float32.
    """
    rgb = np.asarray(rgb, dtype=np.float32)
    return (rgb[..., 0] * LUMA_WEIGHTS[0] + rgb[..., 1] * LUMA_WEIGHTS[1]
            + rgb[..., 2] * LUMA_WEIGHTS[2]).astype(np.float32)


def gray(rgb: np.ndarray) -> np.ndarray:
    """Gray conversion, returned as RGB with R = G = B = luma: (..., 3) float32."""
    g = luma(rgb)
    return np.repeat(g[..., None], 3, axis=-1)


def sepia(rgb: np.ndarray) -> np.ndarray:
    """Sepia: luma times (1.2, 1.0, 0.8), clamped to [0, 1]: (..., 3) float32."""
    g = luma(rgb)
    return np.clip(g[..., None] * SEPIA_TINT, 0.0, 1.0).astype(np.float32)


def heat_ramp(s: np.ndarray) -> np.ndarray:
    """The thermal ramp at ``s`` (clamped to [0, 1]): (...) -> (..., 3) float32."""
    s = np.clip(np.asarray(s, dtype=np.float32), 0.0, 1.0)
    out = np.empty(s.shape + (3,), dtype=np.float32)
    for c in range(3):
        out[..., c] = np.interp(s, HEAT_STOPS, HEAT_COLOURS[:, c])
    return out


def heat(rgb: np.ndarray) -> np.ndarray:
    """Heat signature: luma mapped through :data:`HEAT_RAMP`: (..., 3) float32."""
    return heat_ramp(luma(rgb))


COLOUR_FUNCTIONS = {"gray": gray, "sepia": sepia, "heat": heat}


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 sRGB decode, float in [0, 1]."""
    c = np.asarray(c, np.float32)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 sRGB encode, float in [0, 1] (clipped)."""
    c = np.clip(np.asarray(c, np.float32), 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * np.power(c, 1 / 2.4) - 0.055).astype(np.float32)
