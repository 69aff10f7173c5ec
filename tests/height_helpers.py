"""Synthetic height maps for the tests and the benchmarks in tools/ (which import this folder)."""

from __future__ import annotations

import numpy as np

from bumpkit.maps.normalmap import height_to_normal


def fbm(size: int = 256, seed: int = 0, slope: float = 2.0) -> np.ndarray:
    """A tileable fBm height field in [0, 1]: random phases, amplitude 1/k^slope, no mean (float32)."""
    rng = np.random.default_rng(seed)
    f = np.fft.fftfreq(size)
    k = np.hypot(*np.meshgrid(f, f))
    k[0, 0] = 1.0
    spectrum = (rng.normal(size=(size, size)) + 1j * rng.normal(size=(size, size))) / k ** slope
    spectrum[0, 0] = 0.0
    h = np.real(np.fft.ifft2(spectrum))
    return ((h - h.min()) / (h.max() - h.min())).astype(np.float32)


def smooth_map(size: int = 256) -> np.ndarray:
    """An 8-bit smooth normal map: fBm with a 1/k^2.5 spectrum, 20 texel units of relief."""
    n = height_to_normal(fbm(size, slope=2.5), height_range=20.0, texel_size=1.0, edge="wrap",
                         convention="opengl")
    return np.clip(np.round((n * 0.5 + 0.5) * 255), 0, 255).astype(np.uint8)
