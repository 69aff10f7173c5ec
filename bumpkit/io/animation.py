"""Animated images (a turntable): frames -> animated WebP (lossless, alpha kept) or GIF, via Pillow.

Written to a temporary file beside the target and moved into place
(:func:`bumpkit.io.outputs.atomic_output`).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import OutputError
from .outputs import atomic_output

ANIMATION_SUFFIXES = (".webp", ".gif")
DEFAULT_FRAME_MS = 100


def write_animation(path: str | os.PathLike, frames, *, frame_ms: int = DEFAULT_FRAME_MS, force: bool = False,
                    inputs=()) -> Path:
    """Write (H, W, 4) uint8 sRGB RGBA frames (straight alpha) as an endlessly looping animation.

    WebP keeps alpha (lossless); GIF has a palette and 1-bit transparency: pixels under
    half coverage become transparent, Pillow picks the palette.
    """
    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in ANIMATION_SUFFIXES:
        raise OutputError(f"{out}: an animation is written as {' or '.join(ANIMATION_SUFFIXES)}")
    from PIL import Image

    images = []
    for frame in frames:
        a = np.ascontiguousarray(frame)
        if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] != 4:
            raise OutputError(f"{out}: animation frames are (H, W, 4) uint8, got {a.dtype} {a.shape}")
        images.append(Image.fromarray(a, "RGBA"))
    if not images:
        raise OutputError(f"{out}: no frames to write")
    with atomic_output(out, force=force, inputs=inputs) as tmp:
        options = {"save_all": True, "append_images": images[1:], "duration": int(frame_ms), "loop": 0}
        if suffix == ".webp":
            images[0].save(tmp, format="WEBP", lossless=True, **options)
        else:
            images[0].save(tmp, format="GIF", disposal=2, **options)
    return out
