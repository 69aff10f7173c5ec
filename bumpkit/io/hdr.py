"""Radiance ``.hdr`` (RGBE) images, read with their header checked before any pixel is decoded.

The format (Greg Ward, "Real Pixels", Graphics Gems II, 1991; Radiance's ``color.c``):
``#?RADIANCE`` (or ``#?RGBE``), ``NAME=value`` lines, a blank line, then a resolution
line ``-Y H +X W`` (rows top to bottom, the only orientation bumpkit accepts), then
run-length encoded or flat RGBE pixels. ``imagecodecs.rgbe_decode`` decodes the
pixels once the header (:func:`bumpkit.io.imageheader.radiance_header`) has shown the size is
within the pixel limit, inside :func:`bumpkit.io.images.decode_image` (the one decoder).

:func:`read_radiance_image` / :func:`encode_radiance` are the readers and writers;
:func:`read_hdr_image` reads any HDR file bumpkit takes (``.hdr``, ``.exr`` through
:func:`bumpkit.io.images.read_image`) as finite, non-negative float32 RGB.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import InputError
from .imageheader import RADIANCE_MAGICS
from .images import decode_image, read_image

HDR_SUFFIXES = (".hdr", ".pic")
EXR_SUFFIXES = (".exr",)
def decode_radiance(data: bytes, name: str, *, max_pixels: int | None = None) -> np.ndarray:
    """Radiance RGBE bytes -> (H, W, 3) float32, row 0 = top.

    Raises
    ------
    InputError
        Not a Radiance file, an unknown pixel format or orientation, more pixels than
        ``max_pixels`` (default :func:`bumpkit.io.images.current_pixel_limit`), or
        truncated/corrupt pixel data.
    """
    if not bytes(data[:10]).startswith(RADIANCE_MAGICS):
        raise InputError(f"{name}: not a Radiance HDR file (no #?RADIANCE signature)")
    image = decode_image(data, name, max_pixels=max_pixels)  # the one decoder: header, limit, pixels
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.float32:
        raise InputError(f"{name}: decoded {image.shape} {image.dtype}, not RGB float")
    return image


def encode_radiance(image: np.ndarray) -> bytes:
    """(H, W, 3) non-negative float -> Radiance RGBE bytes (run-length encoded)."""
    import imagecodecs

    a = np.ascontiguousarray(np.asarray(image, np.float32)[..., :3])
    return bytes(imagecodecs.rgbe_encode(a, rle=True))


def _read_bytes(path: Path) -> bytes:
    try:
        if not path.is_file():
            raise InputError(f"{path}: no such file" if not path.exists() else f"{path}: not a regular file")
        with open(path, "rb") as fh:
            return fh.read()
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror or exc}") from None


def read_hdr_image(path: str | os.PathLike, *, max_pixels: int | None = None) -> np.ndarray:
    """A high-dynamic-range image file -> (H, W, 3) float32 linear RGB, row 0 = top.

    ``.hdr``/``.pic`` are Radiance RGBE (:func:`decode_radiance`); ``.exr`` goes through
    :func:`bumpkit.io.images.read_image` (its header checks and pixel limit). Gray is
    spread to RGB; alpha is dropped.

    Raises
    ------
    InputError
        Unknown suffix, unreadable or corrupt file, over the pixel limit, NaN/Inf or
        negative values.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in HDR_SUFFIXES:
        image = decode_radiance(_read_bytes(p), str(p), max_pixels=max_pixels)
    elif suffix in EXR_SUFFIXES:
        image = read_image(p, max_pixels=max_pixels)
        if image.dtype.kind != "f":
            raise InputError(f"{p}: an environment EXR holds float pixels, not {image.dtype}")
        if image.ndim == 2:
            image = image[:, :, None]
        image = image[:, :, :3] if image.shape[2] >= 3 else np.repeat(image[:, :, :1], 3, axis=2)
    else:
        raise InputError(f"{p}: an environment is a Radiance .hdr or an OpenEXR .exr file, "
                         f"not {suffix or 'a file without suffix'}")
    image = np.ascontiguousarray(image, np.float32)
    if not np.isfinite(image).all():
        raise InputError(f"{p}: contains NaN or Inf values")
    if image.min() < 0.0:
        raise InputError(f"{p}: contains negative radiance (min {float(image.min()):.4g})")
    return image
