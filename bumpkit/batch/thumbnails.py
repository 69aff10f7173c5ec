"""Small JPEG previews of a batch's image outputs, made at batch time for the review page.

A 4096² normal map is tens of MiB decoded; 5,000 of them on one page would not open. So the
worker that wrote an image also writes a preview of it, at most :data:`THUMBNAIL_PX` pixels on
its longer side, to ``OUTPUT_ROOT/.bumpkit-thumbnails/<the output's path under the root>.jpg``
(beside the manifest, never among the recipe's own outputs). The page shows the preview and
links the full image.

Pixels map to 8 bits as stored: 8/16-bit samples divided by their maximum, floats (a height
EXR) stretched from their minimum to their maximum; alpha is dropped; gray stays gray.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path

import numpy as np

from ..errors import BumpkitError
from ..io.images import encode_eight_bit, quantise, read_image, unit_samples
from ..io.outputs import write_bytes_atomic

#: the folder under the output root that holds the previews
THUMBNAIL_DIR = ".bumpkit-thumbnails"
#: longer side of a preview, in pixels (the page draws it at 160 CSS px: sharp at 1.6x zoom)
THUMBNAIL_PX = 256
#: what a batch makes previews of (the same suffixes the page shows as images)
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".webp", ".tif", ".tiff", ".exr")


@functools.lru_cache(maxsize=4096)
def _real_dir(folder: str) -> str:
    return os.path.realpath(folder)


def real_path(path) -> str:
    """``path`` absolute with its folder's links resolved; folders are cached (a library's
    outputs share few), so 30,000 outputs cost a few hundred ``realpath`` calls, not 30,000."""
    folder, name = os.path.split(os.path.abspath(path))
    return os.path.join(_real_dir(folder), name)


def thumbnail_path(output, root) -> Path:
    """Where the preview of ``output`` (a file under the output ``root``) goes.

    Raises
    ------
    ValueError
        ``output`` is not under ``root``.
    """
    rel = os.path.relpath(real_path(output), _real_dir(os.path.abspath(root)))
    if rel == os.curdir or rel.split(os.sep)[0] == os.pardir:
        raise ValueError(f"{output} is not under {root}")
    return Path(root) / THUMBNAIL_DIR / (Path(rel).as_posix() + ".jpg")


def preview_pixels(image: np.ndarray, size: int = THUMBNAIL_PX) -> np.ndarray:
    """``(H, W[, C])`` image of any stored dtype -> ``uint8`` ``(h, w)`` or ``(h, w, 3)``, longer side <= ``size``."""
    from PIL import Image

    arr = np.asarray(image)
    if arr.ndim == 3:
        arr = arr[..., :1] if arr.shape[2] <= 2 else arr[..., :3]  # alpha dropped
    unit = unit_samples(arr)
    if arr.dtype.kind == "f":
        finite = unit[np.isfinite(unit)]
        lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
        unit = np.nan_to_num((unit - lo) / (hi - lo if hi > lo else 1.0))
    pixels = quantise(unit, 8)
    im = Image.fromarray(pixels[..., 0] if pixels.ndim == 3 and pixels.shape[2] == 1 else pixels)
    im.thumbnail((size, size), Image.Resampling.BILINEAR, reducing_gap=2.0)
    return np.asarray(im)


def make_thumbnails(outputs, root) -> dict[str, str]:
    """Write a preview of each image in ``outputs``; ``{output: preview}`` for those made.

    An image that cannot be read (a format the decoder refuses, too many pixels) gets no
    preview: the page then links the file itself. Previews are ours, so they are replaced.
    """
    made = {}
    for out in outputs:
        out = Path(out)
        if out.suffix.lower() not in IMAGE_SUFFIXES or not out.is_file():
            continue
        try:
            pixels = preview_pixels(read_image(out))
            target = thumbnail_path(out, root)
            target.parent.mkdir(parents=True, exist_ok=True)
            write_bytes_atomic(target, encode_eight_bit(pixels, "JPEG"), force=True)
        except (BumpkitError, OSError, ValueError):
            continue
        made[str(out)] = str(target)
    return made
