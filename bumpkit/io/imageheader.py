"""Image headers read before any pixel is decoded: PNG, EXR, TIFF (and JPEG's scan count).

Each parser takes the file's bytes and returns an :class:`ImageHeader` with the
size the decoder will actually use, or raises :class:`InputError`. They are the
gate of the pixel limit, so they are strict where a lenient reading could
disagree with the decoder:

- PNG: IHDR must be the first chunk and the only one (libpng uses the first);
  every chunk length is bounded by the file.
- EXR: every part's header is read (the decoder decodes all parts, so all count);
  an attribute that appears twice in one header is refused (OpenEXR keeps the
  last, a first-match reader the first); attribute sizes must be >= 0 and inside
  the file.
- TIFF: the first image file directory only (libtiff decodes the first page); a
  tag that appears twice is refused (libtiff keeps the first); every offset is
  bounded by the file before anything is read there.

- JPEG (decoded by Pillow, which reads its own header): the number of scans, since a
  progressive decoder redoes its coefficient pass for each one (2,000 scans of a 4096²
  image took 31 s instead of 0.26 s); :func:`jpeg_scan_count` walks the markers.

Every loop advances by at least one byte per step or stops, and nothing is
allocated from a size read in a header.
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass

from ..errors import InputError
from .png import PNG_SIGNATURE
EXR_MAGIC = b"\x76\x2f\x31\x01"
TIFF_MAGICS = (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+")

#: Header structures larger than this are refused (real headers are a few KiB).
MAX_HEADER_BYTES = 1 << 24
#: At most this many tags in a TIFF directory (real files have a few dozen).
MAX_TIFF_TAGS = 4096
#: At most this many parts in an EXR file.
MAX_EXR_PARTS = 1024
#: At most this many scans in a JPEG (libjpeg's progressive scripts use 6 to 12; each scan
#: costs a pass over the whole image).
MAX_JPEG_SCANS = 100

JPEG_SOI = b"\xff\xd8"
#: the end of a scan's entropy-coded data: 0xFF followed by neither 0x00 (a stuffed byte),
#: an RSTn marker (0xD0-0xD7, inside the scan) nor 0xFF (fill)
_JPEG_SCAN_END = re.compile(rb"\xff[\x01-\xcf\xd8-\xfe]")


@dataclass(frozen=True)
class ImageHeader:
    """What a header says about the pixels its decoder will produce.

    ``width`` and ``height`` are those of the image returned (part 0 of an EXR);
    ``pixels`` counts every pixel the decoder decodes (all EXR parts);
    ``decoded_bytes`` bounds the memory of the decoded samples.
    """

    format: str
    width: int
    height: int
    channels: int
    sample_bytes: int
    pixels: int
    decoded_bytes: int


def sniff(data: bytes) -> str | None:
    """The format of ``data`` by its magic bytes: "png", "exr", "tiff", "hdr" (Radiance) or None."""
    if data.startswith(RADIANCE_MAGICS):
        return "hdr"
    if data.startswith(PNG_SIGNATURE):
        return "png"
    if data.startswith(EXR_MAGIC):
        return "exr"
    if data[:4] in TIFF_MAGICS:
        return "tiff"
    return None


def read_header(data: bytes, name: str) -> ImageHeader | None:
    """The header of PNG, EXR or TIFF ``data`` (None for other formats)."""
    kind = sniff(data)
    if kind == "png":
        return png_header(data, name)
    if kind == "exr":
        return exr_header(data, name)
    if kind == "tiff":
        return tiff_header(data, name)
    if kind == "hdr":
        return radiance_header(data, name)
    return None


# --------------------------------------------------------------------------- Radiance RGBE

#: the signatures of a Radiance ``.hdr`` file (Greg Ward, "Real Pixels", Graphics Gems II, 1991)
RADIANCE_MAGICS = (b"#?RADIANCE", b"#?RGBE")
#: a Radiance header longer than this is not one (real ones are a few hundred bytes)
MAX_RADIANCE_HEADER_BYTES = 65536
_RESOLUTION = re.compile(rb"^-Y (\d{1,9}) \+X (\d{1,9})$")


def radiance_header(data: bytes, name: str) -> ImageHeader:
    """``NAME=value`` lines, a blank line, then the resolution line ``-Y H +X W`` (rows top to
    bottom, the only orientation accepted); 32-bit RGBE pixels, decoded as float32 RGB."""
    end = data.find(b"\n\n", 0, MAX_RADIANCE_HEADER_BYTES)
    if end < 0:
        raise InputError(f"{name}: Radiance header without an end within {MAX_RADIANCE_HEADER_BYTES} bytes")
    for line in data[:end].split(b"\n")[1:]:
        if line.startswith(b"FORMAT=") and line.strip() != b"FORMAT=32-bit_rle_rgbe":
            raise InputError(f"{name}: Radiance pixel format {line[7:].decode('latin-1')!r}: "
                             "only 32-bit_rle_rgbe is read")
    eol = data.find(b"\n", end + 2, end + 64)
    resolution = data[end + 2:eol] if eol > 0 else b""
    match = _RESOLUTION.match(resolution.strip())
    if match is None:
        raise InputError(f"{name}: Radiance resolution line {resolution[:40]!r}: expected '-Y H +X W'")
    height, width = int(match.group(1)), int(match.group(2))
    _size_ok(name, width, height)
    return ImageHeader("hdr", width, height, 3, 4, width * height, 12 * width * height)


def _size_ok(name: str, width: int, height: int) -> None:
    if width <= 0 or height <= 0:
        raise InputError(f"{name}: invalid image size {width}x{height} in the header")


# --------------------------------------------------------------------------- PNG

_PNG_CHANNELS = {0: 1, 2: 3, 3: 3, 4: 2, 6: 4}
_PNG_DEPTHS = {0: (1, 2, 4, 8, 16), 2: (8, 16), 3: (1, 2, 4, 8), 4: (8, 16), 6: (8, 16)}


def png_header(data: bytes, name: str) -> ImageHeader:
    """Parse the chunk list of PNG ``data`` up to the first IDAT."""
    bad = f"{name}: truncated or corrupt PNG"
    if len(data) < 33 or data[12:16] != b"IHDR" or data[8:12] != b"\0\0\0\r":
        raise InputError(f"{bad} (no IHDR header)")
    width, height, depth, colour = struct.unpack(">IIBB", data[16:26])
    if width > 0x7FFFFFFF or height > 0x7FFFFFFF:
        raise InputError(f"{bad} (image size {width}x{height} is out of range)")
    _size_ok(name, width, height)
    if depth not in _PNG_DEPTHS.get(colour, ()):
        raise InputError(f"{bad} (bit depth {depth} with colour type {colour})")
    channels = _PNG_CHANNELS[colour]
    pos = 33
    while pos + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        if length > 0x7FFFFFFF:
            raise InputError(f"{bad} (chunk length {length} is out of range)")
        if kind == b"IHDR":
            raise InputError(f"{bad} (a second IHDR chunk)")
        if kind == b"tRNS" and colour in (0, 2, 3):
            channels += 1  # the decoder expands the transparency to an alpha channel
        if kind in (b"IDAT", b"IEND"):
            break
        pos += 12 + length  # >= 12: always advances
    pixels = width * height
    sample = 2 if depth == 16 else 1
    return ImageHeader("png", width, height, channels, sample, pixels, pixels * channels * sample)


# --------------------------------------------------------------------------- EXR

_EXR_VERSION_FLAGS = 0x200 | 0x400 | 0x800 | 0x1000  # tiled, long names, deep, multipart


def _cstring(data: bytes, pos: int, limit: int, what: str, bad: str) -> tuple[bytes, int]:
    end = data.find(b"\0", pos, min(len(data), pos + limit + 1))
    if end < 0:
        raise InputError(f"{bad} ({what} not terminated)")
    return data[pos:end], end + 1


def _exr_attributes(data: bytes, pos: int, bad: str, longnames: bool) -> tuple[dict, int]:
    """One header's attributes {name: (type, value bytes)} and the position after it."""
    limit = 255 if longnames else 31
    attrs: dict[bytes, tuple[bytes, bytes]] = {}
    while True:
        if pos >= len(data):
            raise InputError(f"{bad} (header not terminated)")
        name, pos = _cstring(data, pos, limit, "attribute name", bad)
        if not name:
            return attrs, pos
        kind, pos = _cstring(data, pos, limit, "attribute type", bad)
        if pos + 4 > len(data):
            raise InputError(f"{bad} (attribute {name.decode('latin-1')} truncated)")
        (size,) = struct.unpack("<i", data[pos:pos + 4])
        pos += 4
        if size < 0 or pos + size > len(data) or size > MAX_HEADER_BYTES:
            raise InputError(f"{bad} (attribute {name.decode('latin-1')} has size {size})")
        if name in attrs:
            raise InputError(f"{bad} (attribute {name.decode('latin-1')} appears twice)")
        attrs[name] = (kind, data[pos:pos + size])
        pos += size  # the name's terminator alone moved pos forward


def _exr_channels(value: bytes, bad: str) -> int:
    """Bytes per pixel of all channels of a chlist value (HALF counted as 4: float32 out)."""
    pos, per_pixel = 0, 0
    while pos < len(value):
        cname, pos = _cstring(value, pos, 255, "channel name", bad)
        if not cname:
            return per_pixel
        if pos + 16 > len(value):
            raise InputError(f"{bad} (channel list truncated)")
        ptype, _linear, xs, ys = struct.unpack("<iB3xii", value[pos:pos + 16])
        if ptype not in (0, 1, 2) or xs < 1 or ys < 1:
            raise InputError(f"{bad} (channel {cname.decode('latin-1')}: type {ptype}, "
                             f"sampling {xs}x{ys})")
        per_pixel += 4
        pos += 16
    raise InputError(f"{bad} (channel list not terminated)")


def exr_header(data: bytes, name: str) -> ImageHeader:
    """Parse every part header of EXR ``data``."""
    bad = f"{name}: truncated or corrupt EXR header"
    if len(data) < 8:
        raise InputError(f"{bad} (file too short)")
    (version,) = struct.unpack("<I", data[4:8])
    if version & 0xFF != 2 or version & ~0xFF & ~_EXR_VERSION_FLAGS:
        raise InputError(f"{bad} (unsupported version field {version:#x})")
    if version & 0x800:
        raise InputError(f"{name}: deep EXR images are not supported")
    multipart = bool(version & 0x1000)
    pos, parts = 8, []
    while True:
        attrs, pos = _exr_attributes(data, pos, bad, bool(version & 0x400))
        if not attrs and multipart and parts:
            break  # the empty header that ends a multipart list
        if b"dataWindow" not in attrs:
            raise InputError(f"{bad} (no dataWindow)")
        kind, value = attrs[b"dataWindow"]
        if kind != b"box2i" or len(value) != 16:
            raise InputError(f"{bad} (dataWindow is not a box2i)")
        if b"channels" not in attrs or attrs[b"channels"][0] != b"chlist":
            raise InputError(f"{bad} (no channel list)")
        if multipart and attrs.get(b"type", (b"", b""))[1].startswith(b"deep"):
            raise InputError(f"{name}: deep EXR images are not supported")
        x0, y0, x1, y1 = struct.unpack("<4i", value)
        width, height = x1 - x0 + 1, y1 - y0 + 1
        _size_ok(name, width, height)
        parts.append((width, height, _exr_channels(attrs[b"channels"][1], bad)))
        if not multipart:
            break
        if len(parts) > MAX_EXR_PARTS:
            raise InputError(f"{bad} (more than {MAX_EXR_PARTS} parts)")
    width, height, per_pixel = parts[0]
    pixels = sum(w * h for w, h, _ in parts)
    decoded = sum(w * h * c for w, h, c in parts)
    return ImageHeader("exr", width, height, max(per_pixel // 4, 1), 4, pixels, decoded)


# --------------------------------------------------------------------------- TIFF

_TIFF_TYPES = {1: 1, 2: 1, 3: 2, 4: 4, 5: 8, 6: 1, 7: 1, 8: 2, 9: 4, 10: 8, 11: 4, 12: 8,
               13: 4, 16: 8, 17: 8, 18: 8}
_TIFF_INT = {1: "B", 3: "H", 4: "I", 16: "Q", 6: "b", 8: "h", 9: "i", 17: "q"}


def tiff_header(data: bytes, name: str) -> ImageHeader:
    """Parse the first image file directory of TIFF or BigTIFF ``data``."""
    bad = f"{name}: truncated or corrupt TIFF header"
    e = "<" if data[:2] == b"II" else ">"
    big = data[2:4] in (b"+\x00", b"\x00+")
    try:
        if big:
            bytesize, _zero, ifd = struct.unpack(e + "HHQ", data[4:16])
            if bytesize != 8:
                raise InputError(f"{bad} (BigTIFF offset size {bytesize})")
            (count,) = struct.unpack(e + "Q", data[ifd:ifd + 8]) if ifd + 8 <= len(data) else (None,)
            entry, first, fmt, inline = 20, ifd + 8, e + "HHQ8s", 8
        else:
            (ifd,) = struct.unpack(e + "I", data[4:8])
            (count,) = struct.unpack(e + "H", data[ifd:ifd + 2]) if ifd + 2 <= len(data) else (None,)
            entry, first, fmt, inline = 12, ifd + 2, e + "HHI4s", 4
    except struct.error:
        raise InputError(f"{bad} (file too short)") from None
    if count is None or ifd < 8:
        raise InputError(f"{bad} (first directory offset {ifd} is outside the file)")
    if count == 0 or count > MAX_TIFF_TAGS:
        raise InputError(f"{bad} (directory of {count} tags)")
    if first + count * entry > len(data):
        raise InputError(f"{bad} (directory of {count} tags runs past the end of the file)")

    tags: dict[int, tuple[int, int, bytes]] = {}
    for i in range(count):
        tag, typ, n, raw = struct.unpack(fmt, data[first + i * entry:first + (i + 1) * entry])
        if tag in tags:
            raise InputError(f"{bad} (tag {tag} appears twice)")
        tags[tag] = (typ, n, raw)

    def values(tag: int, default=None) -> list[int]:
        if tag not in tags:
            if default is None:
                raise InputError(f"{bad} (no tag {tag})")
            return default
        typ, n, raw = tags[tag]
        code = _TIFF_INT.get(typ)
        if code is None or n < 1 or n > 1 << 16:
            raise InputError(f"{bad} (tag {tag}: type {typ}, count {n})")
        size = _TIFF_TYPES[typ] * n
        if size <= inline:
            blob = raw[:size]
        else:
            (offset,) = struct.unpack(e + ("Q" if big else "I"), raw)
            if offset + size > len(data):
                raise InputError(f"{bad} (tag {tag} points outside the file)")
            blob = data[offset:offset + size]
        return list(struct.unpack(e + code * n, blob))

    (width,), (height,) = values(256)[:1], values(257)[:1]
    if len(values(256)) != 1 or len(values(257)) != 1:
        raise InputError(f"{bad} (image size tags hold more than one value)")
    _size_ok(name, width, height)
    (spp,) = values(277, [1])[:1]
    bits = values(258, [1])
    if not 1 <= spp <= 64:
        raise InputError(f"{bad} ({spp} samples per pixel)")
    depth = max(bits)
    if not 1 <= depth <= 64:
        raise InputError(f"{bad} ({depth} bits per sample)")
    sample = max(1, (depth + 7) // 8)
    channels = max(spp, 3 if 262 in tags and values(262)[0] in (2, 3, 5, 6) else spp)
    pixels = width * height
    return ImageHeader("tiff", width, height, channels, sample, pixels, pixels * channels * sample)


def jpeg_scan_count(data: bytes, name: str, limit: int = MAX_JPEG_SCANS) -> int:
    """The number of scans (SOS markers) in a JPEG, walking its marker segments; raises
    :class:`InputError` past ``limit``. A damaged stream ends the walk: the decoder reports it."""
    if not data.startswith(JPEG_SOI):
        return 0
    pos, scans, n = 2, 0, len(data)
    while pos + 4 <= n:
        if data[pos] != 0xFF:
            break
        marker = data[pos + 1]
        if marker == 0xFF:  # fill byte before a marker
            pos += 1
            continue
        if marker == 0xD9:  # EOI
            break
        if marker == 0x01 or 0xD0 <= marker <= 0xD7:  # TEM, RSTn: no length
            pos += 2
            continue
        length = struct.unpack_from(">H", data, pos + 2)[0]
        if length < 2:
            break
        pos += 2 + length
        if marker == 0xDA:
            scans += 1
            if scans > limit:
                raise InputError(f"{name}: JPEG has more than {limit} scans (progressive JPEGs use about "
                                 "10); refused, each scan costs a pass over the whole image")
            end = _JPEG_SCAN_END.search(data, pos)
            if end is None:
                break
            pos = end.start()
    return scans
