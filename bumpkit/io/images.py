"""Reading and writing the images bumpkit works on: PNG, TIFF, EXR (and KTX2, read).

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

import contextlib
import contextvars
import io
import os
import stat
import sys
import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError, OutputError
from .imageheader import EXR_MAGIC, ImageHeader, jpeg_scan_count, read_header
from .ktx2 import KTX2_MAGIC, decode_ktx2
from .outputs import atomic_output
from .mapmeta import KEY, png_texts, png_with_text, png_without_texts, read_record
from .pillowlimit import over_pillow_limit, pillow_pixel_limit
from .png import PNG_SIGNATURE, write_png

#: Default pixel limit: 16384 x 16384. A 16-bit RGBA image that size is 2 GiB decoded.
DEFAULT_MAX_PIXELS = 16384 * 16384

_PIXEL_LIMIT: contextvars.ContextVar[int] = contextvars.ContextVar("pixel_limit", default=DEFAULT_MAX_PIXELS)


def current_pixel_limit() -> int:
    """The pixel limit that decoding uses when no ``max_pixels`` is passed."""
    return _PIXEL_LIMIT.get()


@contextlib.contextmanager
def pixel_limit(max_pixels: int):
    """Within the block, every image decoded without an explicit ``max_pixels`` (the
    textures a mesh or glTF material references, a normal map to embed) uses this limit."""
    token = _PIXEL_LIMIT.set(int(max_pixels))
    try:
        yield
    finally:
        _PIXEL_LIMIT.reset(token)

#: PNG encoder settings, chosen by measurement (``tools/bench_normals.py`` prints the
#: comparison, section [2b], against libpng's default, zlib 1, Huffman-only and
#: libdeflate 6): compression level 1. Images of FAST_PNG_MIN_BYTES or more go through
#: :mod:`bumpkit.io.png` (Paeth filter + libdeflate level 1). Smaller images use libpng
#: at zlib level 1 with the single "average" row filter, which needs no compiled kernel.
PNG_LEVEL = 1
PNG_FILTER_AVG = 64  # PNG_FILTER_AVG in libpng's png.h
FAST_PNG_MIN_BYTES = 1 << 20
#: libpng refuses wider images unless its user limit is raised (png_set_user_limits).
LIBPNG_MAX_WIDTH = 1_000_000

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

def read_image(path: str | os.PathLike, *, max_pixels: int | None = None) -> np.ndarray:
    """Read an image file into an array, exactly as stored.

    Parameters
    ----------
    path
        PNG (8/16-bit gray, gray+alpha, RGB, RGBA; palette is expanded to RGB(A)),
        TIFF (8/16-bit or float32), EXR (half/float, returned as float32), or any
        8-bit format Pillow reads.
    max_pixels
        Refuse images with more than this many pixels (all parts of a multipart
        EXR together); checked from the header before any pixel is decoded.
        Default: :func:`current_pixel_limit` (:data:`DEFAULT_MAX_PIXELS` unless a
        :func:`pixel_limit` block sets another).

    Returns
    -------
    numpy.ndarray
        ``(H, W)`` or ``(H, W, C)``, ``C`` in 2..4; dtype ``uint8``, ``uint16``
        or ``float32``.

    Raises
    ------
    InputError
        The path is missing, a directory or not a regular file, empty, truncated,
        not an image, over the pixel limit, or a float image holding NaN or Inf.
        The message names the file.
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise InputError(f"{p}: no such file") from None
    except OSError as exc:
        raise InputError(f"{p}: cannot read: {exc.strerror or exc}") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{p}: is a directory, not an image")
    if not stat.S_ISREG(st.st_mode):  # a FIFO or device would block or never end
        raise InputError(f"{p}: not a regular file")
    try:
        with open(p, "rb") as fh:
            data = fh.read()
    except OSError as exc:
        raise InputError(f"{p}: cannot read: {exc.strerror or exc}") from None
    return decode_image(data, str(p), max_pixels=max_pixels)


def decode_image(data: bytes, name: str, *, max_pixels: int | None = None) -> np.ndarray:
    """Decode an encoded image held in memory (e.g. one embedded in a GLB).

    The one decoding path of bumpkit: :func:`read_image` and every embedded or
    referenced texture go through it, with the same header checks, pixel limit and
    results as :func:`read_image` (see there). ``name`` names the image in errors.
    """
    if not data:
        raise InputError(f"{name}: empty file (0 bytes), not an image")
    if max_pixels is None:
        max_pixels = current_pixel_limit()
    if bytes(data[:12]) == KTX2_MAGIC:  # KHR_texture_basisu: level 0, transcoded (bumpkit.io.ktx2)
        return decode_ktx2(data, name, max_pixels=max_pixels)
    header = read_header(data, name)
    if header is not None:
        size = (f"{header.width}x{header.height}" if header.pixels == header.width * header.height
                else f"{header.width}x{header.height} in the first of several parts")
        counted = header.pixels
        if header.format == "exr":
            # the decoder returns every channel: each pixel counts once per four channels
            # (decoded_bytes holds 4 bytes a channel), so 2,000 channels cannot pass as 4
            counted = max(counted, -(-header.decoded_bytes // 16))
            if counted > header.pixels:
                size = f"{size} with {header.decoded_bytes // (4 * header.pixels)} channels (a pixel per 4)"
        check_pixels(name, counted, max_pixels, size)
    with quiet_decoders():
        if header is None:
            image = _decode_pillow(data, name, max_pixels)
        elif header.format == "png":
            if max(header.width, header.height) > LIBPNG_MAX_WIDTH:
                raise InputError(f"{name}: PNG of {header.width}x{header.height} pixels: libpng "
                                 f"reads at most {LIBPNG_MAX_WIDTH} pixels per side")
            image = _decode_codec(png_without_texts(data), name, "PNG")
        elif header.format == "exr":
            image = _decode_exr(data, name, header)
        elif header.format == "hdr":
            image = _decode_radiance(data, name)
        else:
            image = _decode_codec(data, name, "TIFF")

    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] > 4) or image.size == 0:
        raise InputError(f"{name}: unsupported image layout {image.shape}")
    if header is not None and image.shape[:2] != (header.height, header.width):
        raise InputError(f"{name}: decoded size {image.shape[1]}x{image.shape[0]} differs from "
                         f"the header's {header.width}x{header.height}")
    if image.dtype.kind == "f":
        image = image.astype(np.float32, copy=False)
        finite = np.isfinite(image)
        if not finite.all():
            bad = int(finite.size - np.count_nonzero(finite))
            raise InputError(f"{name}: float image contains {bad} NaN or Inf value(s)")
        del finite
    elif image.dtype not in (np.uint8, np.uint16):
        raise InputError(f"{name}: unsupported sample type {image.dtype}")
    return image


def check_pixels(name: str, pixels: int, max_pixels: int, size: str = "") -> None:
    """Raise :class:`InputError` when ``pixels`` is over ``max_pixels``."""
    if pixels > max_pixels:
        shown = f"{size} = {pixels}" if size else f"{pixels}"
        raise InputError(
            f"{name}: image is {shown} pixels, over the limit of {max_pixels}",
            option="max_pixels", value=pixels, advice="if this is intended")


@contextlib.contextmanager
def quiet_decoders():
    """Decoder chatter never reaches the console: a problem is an error with one message,
    or nothing. Held back: Python warnings (numpy's RuntimeWarnings, Pillow's), and what
    the codecs print through Python (imagecodecs' "PNG warning: ...", the OpenEXR
    binding's "Warning: Exception raised ..."). Text that C code writes to file
    descriptor 2 itself is the caller's to hold (the CLI does)."""
    with warnings.catch_warnings(), np.errstate(all="ignore"), \
            contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        warnings.simplefilter("ignore")
        yield


def _decode_radiance(data: bytes, name: str) -> np.ndarray:
    """Radiance RGBE pixels (header already checked) -> (H, W, 3) float32, one InputError line a failure."""
    import imagecodecs

    try:
        return np.asarray(imagecodecs.rgbe_decode(data), np.float32)
    except Exception as exc:  # imagecodecs.RgbeError and friends: a corrupt file
        raise InputError(f"{name}: corrupt Radiance HDR pixels ({_one_line(exc)[:80]})") from None


def _decode_codec(data: bytes, name: str, kind: str) -> np.ndarray:
    """PNG or TIFF through imagecodecs (libpng / libtiff), every failure one InputError line."""
    import imagecodecs

    decode = {"PNG": imagecodecs.png_decode, "TIFF": imagecodecs.tiff_decode}[kind]
    nones = sys.getrefcount(None)
    try:
        return decode(data)
    except MemoryError:
        problem = f"not enough memory to decode this {kind}"
    except Exception as exc:  # PngError/TiffError, or a UnicodeDecodeError of the library's message
        problem = f"truncated or corrupt {kind} ({_one_line(exc)})"
    # the exception and its traceback are gone here: what None lost is the decoder's doing
    _restore_none_references(nones)
    raise InputError(f"{name}: {problem}") from None


def _restore_none_references(before: int) -> None:
    """Give back the references to ``None`` a failed decode dropped.

    imagecodecs 2026.3.6's png_decode drops one reference to ``None`` on each failure (a
    missing Py_INCREF on its error path); on Python 3.11, where ``None`` is not immortal,
    about 9,700 failures in one process free it and the interpreter aborts. The count is
    compared around the call and only ever raised (another thread's drops during the call
    would make this give back too many, which only keeps ``None`` alive); a fixed
    imagecodecs, or Python 3.12's immortal ``None``, leaves it unchanged.
    """
    lost = before - sys.getrefcount(None)
    if lost > 0 and sys.version_info < (3, 12):
        import ctypes

        for _ in range(lost):
            ctypes.pythonapi.Py_IncRef(ctypes.py_object(None))


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text[:200]


def _decode_exr(data: bytes, name: str, header: ImageHeader) -> np.ndarray:
    import OpenEXR

    try:
        # the decoder's own reading of the header must agree with the one the limit used
        parts = OpenEXR.File(io.BytesIO(data), header_only=True).parts
        sizes = [(int(w[1][0] - w[0][0] + 1), int(w[1][1] - w[0][1] + 1))
                 for w in (p.header["dataWindow"] for p in parts)]
        if sum(w * h for w, h in sizes) != header.pixels or sizes[0] != (header.width, header.height):
            raise InputError(f"{name}: EXR header is ambiguous (OpenEXR reads a size of "
                             f"{sizes[0][0]}x{sizes[0][1]} in {len(sizes)} part(s))")
        channels = OpenEXR.File(io.BytesIO(data)).channels()
    except InputError:
        raise
    except MemoryError:
        raise InputError(f"{name}: not enough memory to decode this EXR") from None
    except Exception as exc:  # the binding raises plain RuntimeError/Exception subclasses
        raise InputError(f"{name}: truncated or corrupt EXR ({_one_line(exc)})") from None
    # The binding groups R,G,B(,A) into one "RGB"/"RGBA" array; other layers stay separate.
    if "Y" in channels and "A" in channels:
        channels = {"YA": _Stacked(np.stack([channels["Y"].pixels, channels["A"].pixels], axis=-1))}
    for key in ("RGBA", "RGB", "YA", "Y", "R", "Z", "H"):
        if key in channels:
            pixels = channels[key].pixels
            break
    else:
        if len(channels) != 1:
            names = sorted(channels)
            shown = ", ".join(names[:8]) + (f" and {len(names) - 8} more" if len(names) > 8 else "")
            raise InputError(f"{name}: EXR has channels {shown}; expected Y, Z, R, RGB or RGBA")
        pixels = next(iter(channels.values())).pixels
    del channels
    if pixels.dtype.kind != "f":
        raise InputError(f"{name}: EXR channel type {pixels.dtype} is not float")
    return np.ascontiguousarray(pixels, dtype=np.float32)


class _Stacked:
    """Stands in for an OpenEXR channel object holding already-stacked pixels."""

    def __init__(self, pixels: np.ndarray):
        self.pixels = pixels


def _decode_pillow(data: bytes, name: str, max_pixels: int) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with pillow_pixel_limit(max_pixels), Image.open(io.BytesIO(data)) as im:  # header only
            check_pixels(name, im.width * im.height, max_pixels, f"{im.width}x{im.height}")
            if im.format == "JPEG":
                jpeg_scan_count(data, name)
            if im.mode in ("P", "PA", "CMYK", "YCbCr", "LAB", "HSV", "1"):
                im = im.convert("RGBA" if "transparency" in im.info or im.mode == "PA" else "RGB")
            elif im.mode == "LA" or im.mode in ("L", "RGB", "RGBA", "I;16", "F"):
                pass
            elif im.mode.startswith("I;16"):
                im = im.convert("I;16")
            else:
                raise InputError(f"{name}: unsupported image mode {im.mode}")
            im.load()
            arr = np.asarray(im)  # a copy of Pillow's pixels (RGB there is 4 bytes a pixel)
            im.close()  # frees them before the writable copy below
    except UnidentifiedImageError:
        raise InputError(f"{name}: not an image (unrecognised format)") from None
    except (Image.DecompressionBombError, Image.DecompressionBombWarning):
        raise over_pillow_limit(name, sys.exc_info()[1], max_pixels) from None
    except InputError:
        raise
    except MemoryError:
        raise InputError(f"{name}: not enough memory to decode this image") from None
    except Exception as exc:  # Pillow raises assorted errors on corrupt images
        raise InputError(f"{name}: truncated or corrupt image ({_one_line(exc)})") from None
    if arr.dtype == np.int32 or arr.dtype.byteorder == ">":
        return arr.astype(np.uint16)
    return arr if arr.flags.writeable else np.array(arr)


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

    if suffix in _PNG_SUFFIXES and (arr.nbytes >= FAST_PNG_MIN_BYTES or arr.shape[1] > LIBPNG_MAX_WIDTH):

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


def read_normal_map(path: str | os.PathLike) -> tuple[np.ndarray, dict | None]:
    """(image, ``bumpkit:normals`` record or None) of a normal-map file (:mod:`bumpkit.io.mapmeta`;
    a corrupt record is a warning and None)."""
    image = read_image(path)
    return image, read_record(read_image_metadata(path).get(KEY), str(path))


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
    """PNG-encode a ``uint8``/``uint16`` ``(H, W[, C])`` array with the fast settings above.

    Any shape: images wider than libpng's default limit of :data:`LIBPNG_MAX_WIDTH`
    go through :mod:`bumpkit.io.png`.
    """
    import imagecodecs

    arr = np.ascontiguousarray(array)
    if arr.ndim >= 2 and arr.shape[1] > LIBPNG_MAX_WIDTH:
        buf = io.BytesIO()
        write_png(buf, arr, level=PNG_LEVEL if level is None else int(level))
        return buf.getvalue()
    return imagecodecs.png_encode(arr, level=PNG_LEVEL if level is None else int(level),
                                  filter=PNG_FILTER_AVG, out=png_size_bound(arr.shape, arr.itemsize))


def png_size_bound(shape: tuple, itemsize: int) -> int:
    """An upper bound on the PNG file size of an image of ``shape`` and ``itemsize``.

    imagecodecs' own estimate is too small for narrow images (a 300000 x 1 RGB map has
    more filter bytes and chunk overhead than it allows for, "output stream too small").
    Bound: signature and IHDR, the filtered rows (one filter byte each) at deflate's
    worst case (stored blocks: 5 bytes per 64 KiB, plus the zlib header), 12 bytes per
    IDAT chunk of at least 8 KiB, IEND, with a margin.
    """
    height, width = int(shape[0]), int(shape[1])
    channels = int(shape[2]) if len(shape) > 2 else 1
    raw = height * (1 + width * channels * itemsize)
    return raw + raw // 1024 + 12 * (raw // 8192 + 1) + 4096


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


# --------------------------------------------------------------------------- sample scaling

def unit_samples(image: np.ndarray) -> np.ndarray:
    """An image's samples as float32 fractions: uint8/uint16 divided by 255/65535, floats as they are."""
    arr = np.asarray(image)
    if arr.dtype in (np.uint8, np.uint16):
        return arr.astype(np.float32) * np.float32(1.0 / np.iinfo(arr.dtype).max)
    return arr.astype(np.float32)


def quantise(values: np.ndarray, bits: int) -> np.ndarray:
    """[0, 1] floats -> uint8/uint16 (round half up, clipped), or float32 for 32 bits."""
    if bits == 32:
        return np.asarray(values, np.float32)
    maxval = (1 << bits) - 1
    v = np.asarray(values)
    out = np.empty(v.shape, np.uint8 if bits == 8 else np.uint16)
    flat, dest = v.reshape(-1), out.reshape(-1)
    for start in range(0, flat.size, 1 << 20):  # float64 as always, but no full-size temporaries
        q = flat[start:start + (1 << 20)].astype(np.float64) * maxval + 0.5
        dest[start:start + (1 << 20)] = np.clip(np.floor(q, out=q), 0, maxval, out=q)
    return out
