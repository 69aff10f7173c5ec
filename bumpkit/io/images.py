"""Reading and writing the images bumpkit works on: PNG, TIFF, EXR.

Arrays come back exactly as stored: ``uint8``, ``uint16`` or ``float32``,
shape ``(H, W)`` for one channel or ``(H, W, C)`` with ``C`` in 2..4.

Why not Pillow for everything: Pillow cannot write 16-bit RGB PNG and reads one
silently as 8-bit, and imageio writes TIFF when asked for ``.exr``. PNG goes
through libpng (``imagecodecs``), TIFF through libtiff (``imagecodecs``), EXR
through the OpenEXR library's own Python binding. Other 8-bit formats (JPEG,
BMP, TGA, WebP) are read with Pillow.

Every reader checks the image size from the file header *before* decoding, so
a hostile or mistaken 100000 x 100000 header costs nothing; float images with
NaN or Inf are refused. Every writer goes through :mod:`bumpkit.io.outputs`.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np

from ..errors import InputError, OutputError
from .outputs import atomic_output
from .mapmeta import png_texts, png_with_text
from .png import PNG_SIGNATURE, write_png

#: Default pixel limit: 16384 x 16384. A 16-bit RGBA image that size is 2 GiB decoded.
DEFAULT_MAX_PIXELS = 16384 * 16384

#: PNG encoder settings, chosen by measurement (``tools/bench_normals.py`` prints the
#: comparison, section [2b], against libpng's default, zlib 1, Huffman-only and
#: libdeflate 6): compression level 1. Images of FAST_PNG_MIN_BYTES or more go through
#: :mod:`bumpkit.io.png` (Paeth filter + libdeflate level 1). Smaller images use libpng
#: at zlib level 1 with the single "average" row filter, which needs no compiled kernel.
PNG_LEVEL = 1
PNG_FILTER_AVG = 64  # PNG_FILTER_AVG in libpng's png.h
FAST_PNG_MIN_BYTES = 1 << 20

EXR_MAGIC = b"\x76\x2f\x31\x01"
_TIFF_MAGICS = (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+")

_PNG_SUFFIXES = (".png",)
_TIFF_SUFFIXES = (".tif", ".tiff")
_EXR_SUFFIXES = (".exr",)
JPEG_SUFFIXES = (".jpg", ".jpeg")
WEBP_SUFFIXES = (".webp",)
#: 8-bit only formats: JPEG (lossy, no alpha) and WebP (written lossless, alpha kept)
EIGHT_BIT_SUFFIXES = JPEG_SUFFIXES + WEBP_SUFFIXES
#: JPEG quality (libjpeg's 1..100) and chroma sampling: 95 with full-resolution chroma
#: (4:4:4), so colour edges and the x/y channels of a normal map are not halved
JPEG_QUALITY = 95


# --------------------------------------------------------------------------- reading

def read_image(path: str | os.PathLike, *, max_pixels: int = DEFAULT_MAX_PIXELS) -> np.ndarray:
    """Read an image file into an array, exactly as stored.

    Parameters
    ----------
    path
        PNG (8/16-bit gray, gray+alpha, RGB, RGBA; palette is expanded to RGB(A)),
        TIFF (8/16-bit or float32), EXR (half/float, returned as float32), or any
        8-bit format Pillow reads.
    max_pixels
        Refuse images with more than this many pixels; checked from the header
        before any pixel is decoded.

    Returns
    -------
    numpy.ndarray
        ``(H, W)`` or ``(H, W, C)``, ``C`` in 2..4; dtype ``uint8``, ``uint16``
        or ``float32``.

    Raises
    ------
    InputError
        The path is missing, a directory, empty, truncated, not an image, over the
        pixel limit, or a float image holding NaN or Inf. The message names the file.
    """
    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: no such file")
    if p.is_dir():
        raise InputError(f"{p}: is a directory, not an image")
    try:
        with open(p, "rb") as fh:
            head = fh.read(1 << 16)
    except OSError as exc:
        raise InputError(f"{p}: cannot read: {exc.strerror or exc}") from None
    if not head:
        raise InputError(f"{p}: empty file (0 bytes), not an image")

    if head.startswith(PNG_SIGNATURE):
        width, height = _png_size(p, head)
        _check_pixels(p, width, height, max_pixels)
        image = _decode_png(p)
    elif head.startswith(EXR_MAGIC):
        width, height = _exr_size(p, head)
        _check_pixels(p, width, height, max_pixels)
        image = _decode_exr(p)
    elif head[:4] in _TIFF_MAGICS:
        width, height = _tiff_size(p)
        _check_pixels(p, width, height, max_pixels)
        image = _decode_tiff(p)
    else:
        image = _decode_pillow(p, max_pixels)

    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] > 4) or image.size == 0:
        raise InputError(f"{p}: unsupported image layout {image.shape}")
    if image.dtype.kind == "f":
        image = image.astype(np.float32, copy=False)
        if not np.isfinite(image).all():
            bad = int(np.count_nonzero(~np.isfinite(image)))
            raise InputError(f"{p}: float image contains {bad} NaN or Inf value(s)")
    elif image.dtype not in (np.uint8, np.uint16):
        raise InputError(f"{p}: unsupported sample type {image.dtype}")
    return image


def _check_pixels(p: Path, width: int, height: int, max_pixels: int) -> None:
    if width <= 0 or height <= 0:
        raise InputError(f"{p}: invalid image size {width}x{height} in the header")
    if width * height > max_pixels:
        raise InputError(
            f"{p}: image is {width}x{height} = {width * height} pixels, over the limit of {max_pixels}",
            option="max_pixels", value=width * height, advice="if this is intended")


def _png_size(p: Path, head: bytes) -> tuple[int, int]:
    # The IHDR chunk must come first: length(4) "IHDR" width(4) height(4) depth colour ...
    if len(head) < 33 or head[12:16] != b"IHDR":
        raise InputError(f"{p}: truncated or corrupt PNG (no IHDR header)")
    width, height = struct.unpack(">II", head[16:24])
    return width, height


def _decode_png(p: Path) -> np.ndarray:
    import imagecodecs

    try:
        return imagecodecs.png_decode(p.read_bytes())
    except imagecodecs.PngError as exc:
        raise InputError(f"{p}: truncated or corrupt PNG ({exc})") from None
    except MemoryError:
        raise InputError(f"{p}: not enough memory to decode this PNG") from None


def _exr_size(p: Path, head: bytes) -> tuple[int, int]:
    # Header: magic(4) version(4), then attributes "name\0type\0" size(int32) value,
    # ended by an empty name. dataWindow is a box2i (xMin, yMin, xMax, yMax).
    pos = 8
    while True:
        end = head.find(b"\0", pos)
        if end < 0:
            break
        name = head[pos:end]
        if not name:
            break
        tend = head.find(b"\0", end + 1)
        if tend < 0 or tend + 5 > len(head):
            break
        (size,) = struct.unpack("<i", head[tend + 1:tend + 5])
        value = head[tend + 5:tend + 5 + size]
        if name == b"dataWindow" and len(value) == 16:
            x0, y0, x1, y1 = struct.unpack("<4i", value)
            return x1 - x0 + 1, y1 - y0 + 1
        pos = tend + 5 + size
    raise InputError(f"{p}: truncated or corrupt EXR header (no dataWindow)")


def _decode_exr(p: Path) -> np.ndarray:
    import OpenEXR

    try:
        channels = OpenEXR.File(str(p)).channels()
    except Exception as exc:  # the binding raises plain RuntimeError/Exception subclasses
        raise InputError(f"{p}: truncated or corrupt EXR ({exc})") from None
    # The binding groups R,G,B(,A) into one "RGB"/"RGBA" array; other layers stay separate.
    if "Y" in channels and "A" in channels:
        channels = {"YA": _Stacked(np.stack([channels["Y"].pixels, channels["A"].pixels], axis=-1))}
    for key in ("RGBA", "RGB", "YA", "Y", "R", "Z", "H"):
        if key in channels:
            pixels = channels[key].pixels
            break
    else:
        if len(channels) != 1:
            raise InputError(f"{p}: EXR has channels {sorted(channels)}; expected Y, Z, R, RGB or RGBA")
        pixels = next(iter(channels.values())).pixels
    if pixels.dtype.kind != "f":
        raise InputError(f"{p}: EXR channel type {pixels.dtype} is not float")
    return np.ascontiguousarray(pixels, dtype=np.float32)


class _Stacked:
    """Stands in for an OpenEXR channel object holding already-stacked pixels."""

    def __init__(self, pixels: np.ndarray):
        self.pixels = pixels


def _tiff_size(p: Path) -> tuple[int, int]:
    with open(p, "rb") as fh:
        data = fh.read(1 << 20)
    try:
        big = data[2:4] in (b"+\x00", b"\x00+")
        e = "<" if data[:2] == b"II" else ">"
        if big:
            (ifd,) = struct.unpack(e + "Q", data[8:16])
        else:
            (ifd,) = struct.unpack(e + "I", data[4:8])
        if ifd + 16 > len(data):
            with open(p, "rb") as fh:
                fh.seek(ifd)
                data = b"\0" * ifd + fh.read(1 << 16)
        if big:
            (count,) = struct.unpack(e + "Q", data[ifd:ifd + 8])
            entry, first, fmt = 20, ifd + 8, e + "HHQ8s"
        else:
            (count,) = struct.unpack(e + "H", data[ifd:ifd + 2])
            entry, first, fmt = 12, ifd + 2, e + "HHI4s"
        size = {}
        for i in range(min(count, 4096)):
            tag, typ, _n, raw = struct.unpack(fmt, data[first + i * entry:first + (i + 1) * entry])
            if tag in (256, 257):
                code = {3: "H", 4: "I", 16: "Q"}.get(typ)
                if code is None:
                    continue
                size[tag] = struct.unpack(e + code, raw[:struct.calcsize(code)])[0]
        return size[256], size[257]
    except (struct.error, KeyError, IndexError):
        raise InputError(f"{p}: truncated or corrupt TIFF header") from None


def _decode_tiff(p: Path) -> np.ndarray:
    import imagecodecs

    try:
        return imagecodecs.tiff_decode(p.read_bytes())
    except imagecodecs.TiffError as exc:
        raise InputError(f"{p}: truncated or corrupt TIFF ({exc})") from None


def _decode_pillow(p: Path, max_pixels: int) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(p) as im:  # lazy: reads only the header here
            _check_pixels(p, im.width, im.height, max_pixels)
            if im.mode in ("P", "PA", "CMYK", "YCbCr", "LAB", "HSV", "1"):
                im = im.convert("RGBA" if "transparency" in im.info or im.mode == "PA" else "RGB")
            elif im.mode == "LA" or im.mode in ("L", "RGB", "RGBA", "I;16", "F"):
                pass
            elif im.mode.startswith("I;16"):
                im = im.convert("I;16")
            else:
                raise InputError(f"{p}: unsupported image mode {im.mode}")
            im.load()
            arr = np.asarray(im)
    except UnidentifiedImageError:
        raise InputError(f"{p}: not an image (unrecognised format)") from None
    except (OSError, SyntaxError, ValueError) as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"{p}: truncated or corrupt image ({exc})") from None
    except Image.DecompressionBombError:
        raise InputError(f"{p}: image over Pillow's decompression-bomb limit") from None
    if arr.dtype == np.int32 or arr.dtype.byteorder == ">":
        arr = arr.astype(np.uint16)
    return np.array(arr)


# --------------------------------------------------------------------------- writing

def write_image(path: str | os.PathLike, array: np.ndarray, *, force: bool = False,
                inputs=(), compress_level: int | None = None, metadata: dict[str, str] | None = None) -> Path:
    """Write ``array`` to ``path``; the dtype picks the bit depth.

    Parameters
    ----------
    path
        ``.png`` for ``uint8``/``uint16``; ``.exr`` or ``.tif``/``.tiff`` for
        ``float32`` (TIFF also takes ``uint8``/``uint16``); ``.jpg``/``.jpeg``
        (quality :data:`JPEG_QUALITY`, 4:4:4; gray or RGB, no alpha) and ``.webp``
        (lossless; gray, RGB or RGBA) for ``uint8``.
    array
        ``(H, W)`` or ``(H, W, C)`` with ``C`` in 1..4.
    force
        Replace an existing file.
    inputs
        Paths the output must not be (an input is never overwritten).
    compress_level
        Deflate level for PNG (default :data:`PNG_LEVEL`, the fastest; libdeflate's
        1..12 for images of :data:`FAST_PNG_MIN_BYTES` or more, zlib's 0..9 below);
        EXR uses ZIP compression, TIFF deflate.
    metadata
        keyword -> text stored in the file: PNG tEXt chunks, EXR string header
        attributes (TIFF: not stored). Read back with :func:`read_image_metadata`.

    Returns
    -------
    pathlib.Path
        The written path. Written atomically: on any error nothing is left.

    Raises
    ------
    OutputError
        Unsupported dtype/suffix pair, NaN/Inf values, or the output may not be
        written (exists without ``force``, is an input, directory missing).
    """
    out = Path(path)
    arr = np.asarray(array)
    if arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[:, :, 0]
    if arr.ndim not in (2, 3) or (arr.ndim == 3 and arr.shape[2] > 4) or arr.size == 0:
        raise OutputError(f"{out}: cannot write an array of shape {arr.shape} as an image")
    suffix = out.suffix.lower()
    if arr.dtype.kind == "f":
        if arr.dtype != np.float32:
            arr = arr.astype(np.float32)
        if not np.isfinite(arr).all():
            raise OutputError(f"{out}: refusing to write an image containing NaN or Inf")
        if suffix not in _EXR_SUFFIXES + _TIFF_SUFFIXES:
            raise OutputError(f"{out}: float images are written as .exr or .tif, not {suffix or 'no suffix'}")
    elif suffix in EIGHT_BIT_SUFFIXES:
        _check_eight_bit(out, arr)
    elif arr.dtype in (np.uint8, np.uint16):
        if suffix not in _PNG_SUFFIXES + _TIFF_SUFFIXES:
            names = ".png, .tif, .jpg or .webp" if arr.dtype == np.uint8 else ".png or .tif"
            raise OutputError(f"{out}: {arr.dtype} images are written as {names}, not {suffix or 'no suffix'}")
    else:
        raise OutputError(f"{out}: unsupported sample type {arr.dtype} (use uint8, uint16 or float32)")

    if suffix in _PNG_SUFFIXES and arr.nbytes >= FAST_PNG_MIN_BYTES:

        with atomic_output(out, force=force, inputs=inputs) as tmp:
            with open(tmp, "wb") as fh:
                write_png(fh, arr, level=PNG_LEVEL if compress_level is None else int(compress_level),
                          texts=metadata)
        return out
    if suffix in _PNG_SUFFIXES:
        data = encode_png(arr, level=compress_level)
        if metadata:
            data = png_with_text(data, metadata)
    elif suffix in _TIFF_SUFFIXES:
        data = _encode_tiff(arr)
    elif suffix in EIGHT_BIT_SUFFIXES:
        data = encode_eight_bit(arr, "JPEG" if suffix in JPEG_SUFFIXES else "WEBP")
    else:
        data = None
    with atomic_output(out, force=force, inputs=inputs) as tmp:
        if data is None:
            _write_exr(tmp, arr, out, metadata)
        else:
            with open(tmp, "wb") as fh:
                fh.write(data)
            del data
    return out


def read_image_metadata(path: str | os.PathLike) -> dict[str, str]:
    """The text metadata :func:`write_image` stores: PNG tEXt/iTXt entries (header chunks,
    before the pixels), EXR string header attributes; ``{}`` for other formats."""
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            head = fh.read(1 << 20)
    except OSError as exc:
        raise InputError(f"{p}: cannot read: {exc.strerror or exc}") from None
    if head.startswith(PNG_SIGNATURE):
        return png_texts(head)
    if head.startswith(EXR_MAGIC):
        import OpenEXR

        try:
            # read inside the file's lifetime: the header dict empties once it is closed
            f = OpenEXR.File(str(p))
            return {k: v for k, v in f.header().items() if isinstance(v, str)}
        except (RuntimeError, TypeError):
            return {}
    return {}


def _check_eight_bit(out: Path, arr: np.ndarray) -> None:
    kind = "JPEG" if out.suffix.lower() in JPEG_SUFFIXES else "WebP"
    if arr.dtype.kind == "f" or arr.dtype != np.uint8:
        depth = "float" if arr.dtype.kind == "f" else str(arr.dtype)
        raise OutputError(f"{out}: {kind} holds 8-bit samples, this image is {depth}; "
                          "write .png (8/16-bit) or .exr/.tif (float)")
    channels = 1 if arr.ndim == 2 else arr.shape[2]
    if kind == "JPEG" and channels not in (1, 3):
        raise OutputError(f"{out}: JPEG has no alpha channel and this image has {channels} channels; "
                          "write .png or .webp to keep the alpha")
    if kind == "WebP" and channels == 2:
        raise OutputError(f"{out}: WebP holds gray, RGB or RGBA, not gray+alpha; write .png")


def encode_eight_bit(array: np.ndarray, fmt: str) -> bytes:
    """``uint8`` ``(H, W[, C])`` -> JPEG (quality :data:`JPEG_QUALITY`, 4:4:4) or lossless WebP bytes."""
    import io

    from PIL import Image

    buf = io.BytesIO()
    image = Image.fromarray(np.ascontiguousarray(array))
    if fmt == "JPEG":
        image.save(buf, "JPEG", quality=JPEG_QUALITY, subsampling=0)
    else:  # exact: keep the colour under fully transparent pixels, as PNG does
        image.save(buf, "WEBP", lossless=True, exact=True)
    return buf.getvalue()


def encode_png(array: np.ndarray, *, level: int | None = None) -> bytes:
    """PNG-encode a ``uint8``/``uint16`` ``(H, W[, C])`` array with the fast settings above."""
    import imagecodecs

    arr = np.ascontiguousarray(array)
    return imagecodecs.png_encode(arr, level=PNG_LEVEL if level is None else int(level),
                                  filter=PNG_FILTER_AVG)


def _encode_tiff(arr: np.ndarray) -> bytes:
    import imagecodecs

    arr = np.ascontiguousarray(arr)
    if arr.ndim == 3 and arr.shape[2] == 2:  # libtiff's encoder here needs 1, 3 or 4 samples
        raise OutputError("two-channel TIFF output is not supported; use PNG or EXR")
    photometric = "rgb" if arr.ndim == 3 else "minisblack"
    return imagecodecs.tiff_encode(arr, photometric=photometric, compression="deflate")


def _write_exr(tmp: Path, arr: np.ndarray, out: Path, metadata: dict[str, str] | None = None) -> None:
    import OpenEXR

    if arr.ndim == 2:
        channels = {"Y": np.ascontiguousarray(arr)}
    else:
        names = {2: "YA", 3: "RGB", 4: "RGBA"}[arr.shape[2]]
        channels = {c: np.ascontiguousarray(arr[:, :, i]) for i, c in enumerate(names)}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage, **(metadata or {})}
    try:
        OpenEXR.File(header, channels).write(str(tmp))
    except RuntimeError as exc:  # the library reports a full disk or an I/O error this way
        reason = str(exc).rsplit(". ", 1)[-1].strip(" .") or "write failed"
        raise OutputError(f"{out}: cannot write: {reason}") from None
