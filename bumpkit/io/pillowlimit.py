"""Pillow's decompression-bomb cap turned into bumpkit's pixel limit, while Pillow opens images.

Pillow is the decoder of last resort in :func:`bumpkit.io.images.decode_image` (formats
imagecodecs does not take) and the one trimesh uses for textures; both open images under
:func:`pillow_pixel_limit`.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import warnings

from ..errors import InputError


@contextlib.contextmanager
def pillow_pixel_limit(max_pixels: int):
    """Make Pillow enforce ``max_pixels`` (instead of its own cap) while it opens images.

    Pillow warns (``DecompressionBombWarning``) above ``Image.MAX_IMAGE_PIXELS`` and
    refuses above twice that; here both are one limit, ``max_pixels``, turned into an
    exception, so nothing is printed and ``max_pixels`` can raise Pillow's cap too.
    Yields a list that collects the refusals (:class:`InputError`), for callers
    that run a third-party loader (trimesh) which catches Pillow's exceptions itself
    and goes on without the texture. Pillow's cap and ``Image.open`` are globals:
    both are restored on exit.
    """
    from PIL import Image

    refused: list[str] = []
    old_cap, real_open = Image.MAX_IMAGE_PIXELS, Image.open

    def open_checked(fp, *args, **kwargs):
        try:
            return real_open(fp, *args, **kwargs)
        except (Image.DecompressionBombError, Image.DecompressionBombWarning):
            name = fp if isinstance(fp, (str, os.PathLike)) else getattr(fp, "name", "image")
            refused.append(over_pillow_limit(name, sys.exc_info()[1], max_pixels))
            raise

    Image.MAX_IMAGE_PIXELS = max(1, int(max_pixels))
    Image.open = open_checked
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            yield refused
    finally:
        Image.MAX_IMAGE_PIXELS, Image.open = old_cap, real_open


def over_pillow_limit(name, exc: BaseException, max_pixels: int) -> InputError:
    """The pixel-limit error for an image Pillow refused (its message has the pixel count)."""
    found = re.search(r"\((\d+) pixels\)", str(exc))
    pixels = int(found.group(1)) if found else max_pixels + 1
    return InputError(f"{name}: image is {pixels} pixels, over the limit of {max_pixels}",
                      option="max_pixels", value=pixels, advice="if this is intended")
