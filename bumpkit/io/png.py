"""A fast PNG encoder for large 8/16-bit images (normal maps are 50-400 MB raw).

libpng filters and deflates row by row with zlib; on big maps that is most of the
wall time of ``bumpkit normals``. Here the rows are Paeth-filtered by a parallel
C kernel (``bumpkit/csrc/png.c``) and the whole filtered image is compressed in one call to
libdeflate (through imagecodecs), which at level 1 is faster than zlib level 1 and
gives smaller files (``tools/bench_normals.py`` measures both; the README has the
figures). The output is an ordinary PNG that any reader decodes bit-exactly.

Every row uses the Paeth filter: libpng's adaptive heuristic picks Paeth for
nearly every row of a normal map, and a fixed filter keeps the kernel branch-free,
so that it vectorises.

Memory: the filtered copy (raw size + one byte per row) and a compressed-output
buffer of the same bound, written to the file without a further copy.
"""

from __future__ import annotations

import struct
import sys
import zlib
from typing import BinaryIO

import numpy as np

from .. import _native
from .mapmeta import png_with_text, text_chunk

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_COLOUR_TYPE = {1: 0, 2: 4, 3: 2, 4: 6}  # channels -> gray, gray+alpha, RGB, RGBA
_IDAT_MAX = 1 << 30  # PNG chunks hold at most 2^31 - 1 bytes


def paeth_filter(rows, swap, bpp, out):
    """Paeth-filter the byte rows ``rows`` ((H, n) uint8) into ``out`` (H, 1 + n) and
    return ``out``. ``swap`` turns little-endian 16-bit samples into PNG's big-endian
    order (n must then be even); ``bpp`` is the number of bytes per pixel.

    Each output row is the filter type byte 4 and the filtered bytes. Row 0 has no
    row above: Paeth then reduces to Sub, as the PNG spec defines. Bytes left of the
    row start count as zero. Blocks of rows run in parallel (C, GIL released).
    """
    # the C checks the types, the shapes and swap's even row length
    _native.paeth_filter(np.ascontiguousarray(rows), out, bpp=int(bpp), swap=bool(swap))
    return out


def _chunk_header(kind: bytes, length: int) -> bytes:
    return struct.pack(">I", length) + kind


def write_png(fh: BinaryIO, array: np.ndarray, *, level: int = 1, texts: dict[str, str] | None = None) -> int:
    """Write ``array`` ((H, W) or (H, W, C), uint8/uint16, C in 1..4) as a PNG to ``fh``.

    ``level``: libdeflate level (1 fastest .. 12); ``texts``: keyword -> text, written as
    tEXt chunks after IHDR. Returns the number of bytes written.
    """
    import imagecodecs

    arr = np.asarray(array)
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.dtype.kind != "u" or arr.itemsize > 2 or arr.ndim != 3 or not 1 <= arr.shape[2] <= 4:
        raise ValueError(f"write_png: need (H, W) or (H, W, 1..4) uint8/uint16, not {arr.dtype} "
                         f"{np.shape(array)}")
    arr = arr.astype(arr.dtype.newbyteorder("="), copy=False)  # the samples in native order
    H, W, C = arr.shape
    wide = arr.dtype == np.uint16
    depth = 16 if wide else 8
    bpp = C * depth // 8
    rows = np.ascontiguousarray(arr).reshape(H, W * C).view(np.uint8)
    filtered = np.empty((H, 1 + W * bpp), np.uint8)
    paeth_filter(rows, bool(wide and sys.byteorder == "little"), bpp, filtered)
    n = filtered.size
    out = np.empty(n + (n >> 8) + 4096, np.uint8)  # above libdeflate's zlib bound
    try:
        data = imagecodecs.deflate_encode(filtered, level=level, out=out)
    except imagecodecs.DeflateError:  # not expected; libpng is the safe fallback
        del filtered, out
        data = imagecodecs.png_encode(np.ascontiguousarray(array), level=min(max(level, 0), 9))
        return fh.write(png_with_text(data, texts) if texts else data)
    del filtered

    written = fh.write(PNG_SIGNATURE)
    ihdr = b"IHDR" + struct.pack(">IIBBBBB", W, H, depth, _COLOUR_TYPE[C], 0, 0, 0)
    written += fh.write(struct.pack(">I", 13) + ihdr + struct.pack(">I", zlib.crc32(ihdr)))
    for keyword, text in (texts or {}).items():
        written += fh.write(text_chunk(keyword, text))
    view = memoryview(data)
    for start in range(0, len(view), _IDAT_MAX):
        part = view[start:start + _IDAT_MAX]
        written += fh.write(_chunk_header(b"IDAT", len(part)))
        written += fh.write(part)
        written += fh.write(struct.pack(">I", zlib.crc32(part, zlib.crc32(b"IDAT"))))
    written += fh.write(_chunk_header(b"IEND", 0) + struct.pack(">I", zlib.crc32(b"IEND")))
    return written
