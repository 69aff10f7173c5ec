"""The KTX2 container as bumpkit writes and reads it (KTX File Format Specification 2.0).

Writing: Basis Universal payloads (UASTC LDR 4x4 or ETC1S/BasisLZ, what ``KHR_texture_basisu``
carries) through the ``alktx2`` encoder, with the mip chain given level by level (bumpkit builds
it: :mod:`bumpkit.maps.mips`); two-channel BC5 (``VK_FORMAT_BC5_UNORM_BLOCK``) through
``quicktex`` in a container written here. Chosen by measurement (``tools/bench_pack_textures.py``;
commit of this module): ``alktx2`` is the only package on PyPI with a Basis Universal encoder and
wheels (``pyktx`` ships no wheel and needs libktx, which Debian does not package); ``quicktex``'s
BC5 measured 0.21 deg mean error on a smooth normal map against ``etcpak``'s 0.57 deg, and
``etcpak`` changes its input and crashes in ``decompress_bc5``.

The data format descriptor (DFD) fix: ``KHR_texture_basisu`` requires transfer LINEAR and colour
primaries UNSPECIFIED for non-colour data (normal, metallicRoughness, occlusion) and sRGB transfer
for colour (baseColor, emissive); the encoder writes BT.709 primaries whatever the data, so
:func:`set_colour_space` rewrites those two bytes of the descriptor (the DFD has no checksum).

Reading: :func:`parse_ktx2` is an independent, bounded parse of the header, the level index and
the basic DFD block: every offset and length is checked against the file before it is used, and
textures bumpkit does not write (arrays, cube maps, 3D, more levels than the size allows) are
refused with one line. :func:`decode_ktx2` parses first, then transcodes a Basis level to RGBA8
with the transcoder ``alktx2`` ships (Basis Universal's ``ktx2_transcoder``; no maintained Python
binding of the transcoder alone exists on PyPI) or decodes BC5 with ``quicktex``.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

KTX2_MAGIC = b"\xabKTX 20\xbb\r\n\x1a\n"
HEADER_BYTES = 80
LEVEL_ENTRY_BYTES = 24
#: vkFormat values bumpkit writes: 0 (VK_FORMAT_UNDEFINED: a Basis Universal payload) and BC5
VK_FORMAT_UNDEFINED = 0
VK_FORMAT_BC5_UNORM_BLOCK = 141
#: supercompression schemes (KTX2 spec, section 3.12)
SUPERCOMPRESSION = {0: "none", 1: "BasisLZ", 2: "Zstandard", 3: "ZLIB"}
#: DFD colour models (Khronos Data Format Specification, khr_df.h)
MODEL_BC5, MODEL_ETC1S, MODEL_UASTC = 132, 163, 166
PRIMARIES_UNSPECIFIED, PRIMARIES_BT709 = 0, 1
TRANSFER_LINEAR, TRANSFER_SRGB = 1, 2
#: UASTC level (basisu's -uastc_level 0..4) to the encoder's unified effort 0..10, which basisu
#: maps back as round(4 * effort / 10); measured: efforts 0 and 1 give the same bytes, 2 and 3 too
UASTC_EFFORT = {0: 0, 1: 3, 2: 5, 3: 8, 4: 10}
#: Zstandard level of UASTC payloads (KTX2 supercompression scheme 2)
UASTC_ZSTD_LEVEL = 9
#: largest side bumpkit reads or writes in a KTX2 file (as images.DEFAULT_MAX_PIXELS)
MAX_SIDE = 16384


@dataclass(frozen=True)
class Level:
    """One entry of the level index: where the level's bytes lie and how long they are."""

    offset: int
    length: int
    uncompressed_length: int


@dataclass(frozen=True)
class Ktx2Info:
    """What :func:`parse_ktx2` read.

    Attributes
    ----------
    vk_format : 0 (Basis Universal) or a VkFormat
    width, height : level-0 size in texels
    levels : the level index, base level first
    supercompression : 0 none, 1 BasisLZ, 2 Zstandard
    colour_model, primaries, transfer, flags : the basic DFD block's fields
    block : texel block dimensions (w, h)
    bytes_plane0 : bytes of one block in plane 0 (0 for supercompressed Basis payloads)
    samples : (bit offset, bit length, channel id) per DFD sample
    """

    vk_format: int
    width: int
    height: int
    levels: tuple
    supercompression: int
    colour_model: int
    primaries: int
    transfer: int
    flags: int
    block: tuple
    bytes_plane0: int
    samples: tuple
    dfd_offset: int

    @property
    def codec(self) -> str:
        """"uastc", "etc1s", "bc5" or "unknown"."""
        return {MODEL_UASTC: "uastc", MODEL_ETC1S: "etc1s", MODEL_BC5: "bc5"}.get(self.colour_model, "unknown")

    @property
    def has_alpha(self) -> bool:
        """Whether a Basis payload carries alpha (UASTC: channel RGBA = 3; ETC1S: a second slice)."""
        if self.colour_model == MODEL_UASTC:
            return any(s[2] == 3 for s in self.samples)
        if self.colour_model == MODEL_ETC1S:
            return len(self.samples) > 1
        return False


def parse_ktx2(data: bytes, name: str = "KTX2 file") -> Ktx2Info:
    """The header, level index and basic DFD block of a KTX2 file, every size checked first.

    Raises
    ------
    InputError
        Not KTX2; truncated; an offset or length outside the file; a texture that is not one 2D
        image with a mip chain (array, cube map, 3D); a DFD that is not one basic block.
    """
    data = memoryview(data).cast("B")
    n = len(data)
    if n < HEADER_BYTES or bytes(data[:12]) != KTX2_MAGIC:
        raise InputError(f"{name}: not a KTX2 file (no KTX2 identifier in the first 12 bytes)")
    (vk_format, type_size, width, height, depth, layers, faces, level_count,
     scheme) = struct.unpack_from("<9I", data, 12)
    dfd_off, dfd_len, kvd_off, kvd_len = struct.unpack_from("<4I", data, 48)
    sgd_off, sgd_len = struct.unpack_from("<2Q", data, 64)
    if not (1 <= width <= MAX_SIDE and 1 <= height <= MAX_SIDE):
        raise InputError(f"{name}: KTX2 size {width}x{height}: sides must be in [1, {MAX_SIDE}]")
    if depth > 1 or layers > 1 or faces != 1:
        raise InputError(f"{name}: KTX2 with depth {depth}, {layers} layers, {faces} faces: only one 2D "
                         "image with its mip levels is read")
    most = max(width, height).bit_length()
    if level_count > most:
        raise InputError(f"{name}: KTX2 of {width}x{height} with {level_count} levels: at most {most}")
    if scheme not in SUPERCOMPRESSION or scheme == 3:
        raise InputError(f"{name}: KTX2 supercompression scheme {scheme} is not read")
    del type_size
    count = max(level_count, 1)
    index_end = HEADER_BYTES + LEVEL_ENTRY_BYTES * count
    if index_end > n:
        raise InputError(f"{name}: truncated KTX2 (level index ends at {index_end}, file is {n} bytes)")

    def inside(what, off, length, lo=index_end):
        if length and (off < lo or off + length > n):
            raise InputError(f"{name}: KTX2 {what} at {off}+{length} lies outside the file's {n} bytes")

    levels = []
    for k in range(count):
        off, length, raw = struct.unpack_from("<3Q", data, HEADER_BYTES + LEVEL_ENTRY_BYTES * k)
        if not length:
            raise InputError(f"{name}: KTX2 level {k} is empty")
        inside(f"level {k}", off, length)
        levels.append(Level(int(off), int(length), int(raw)))
    inside("key/value data", kvd_off, kvd_len)
    inside("supercompression data", sgd_off, sgd_len)
    if dfd_len < 4 + 24:
        raise InputError(f"{name}: KTX2 data format descriptor of {dfd_len} bytes: too short")
    inside("data format descriptor", dfd_off, dfd_len)
    (total,) = struct.unpack_from("<I", data, dfd_off)
    if total != dfd_len:
        raise InputError(f"{name}: KTX2 DFD says {total} bytes, the index {dfd_len}")
    b = dfd_off + 4
    word0, word1 = struct.unpack_from("<2I", data, b)
    vendor, kind, block_size = word0 & 0x1FFFF, word0 >> 17, word1 >> 16
    if vendor != 0 or kind != 0 or not 24 <= block_size <= dfd_len - 4 or (block_size - 24) % 16:
        raise InputError(f"{name}: KTX2 DFD is not one Khronos basic block (vendor {vendor}, type {kind}, "
                         f"{block_size} bytes)")
    model, primaries, transfer, flags = data[b + 8], data[b + 9], data[b + 10], data[b + 11]
    block = (data[b + 12] + 1, data[b + 13] + 1)
    bytes_plane0 = data[b + 16]
    samples = []
    for s in range(b + 24, b + block_size, 16):
        word, = struct.unpack_from("<I", data, s)
        samples.append((word & 0xFFFF, ((word >> 16) & 0xFF) + 1, (word >> 24) & 0x0F))
    return Ktx2Info(int(vk_format), int(width), int(height), tuple(levels), int(scheme), int(model),
                    int(primaries), int(transfer), int(flags), block, int(bytes_plane0), tuple(samples),
                    int(dfd_off))


def set_colour_space(data: bytes, *, srgb: bool) -> bytes:
    """``data`` with its DFD saying sRGB transfer and BT.709 primaries (colour) or linear transfer and
    unspecified primaries (non-colour data), as ``KHR_texture_basisu`` requires."""
    info = parse_ktx2(data)
    out = bytearray(data)
    at = info.dfd_offset + 4 + 8
    out[at + 1] = PRIMARIES_BT709 if srgb else PRIMARIES_UNSPECIFIED
    out[at + 2] = TRANSFER_SRGB if srgb else TRANSFER_LINEAR
    return bytes(out)


def _check_levels(levels, channels: int) -> list[np.ndarray]:
    out = []
    for k, level in enumerate(levels):
        a = np.ascontiguousarray(level)
        if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] != channels or not a.size:
            raise InputError(f"KTX2 level {k}: expected (h, w, {channels}) uint8, got {a.shape} {a.dtype}")
        if k and (a.shape[0] != max(1, out[-1].shape[0] // 2) or a.shape[1] != max(1, out[-1].shape[1] // 2)):
            raise InputError(f"KTX2 level {k} of {a.shape[1]}x{a.shape[0]}: each level halves the previous")
        out.append(a)
    if not out:
        raise InputError("KTX2: no levels to encode")
    h, w = out[0].shape[:2]
    if h % 4 or w % 4 or max(h, w) > MAX_SIDE:
        raise InputError(f"KTX2 level 0 of {w}x{h}: sides must be multiples of 4, at most {MAX_SIDE}")
    return out


#: ETC1S encoder effort (basisu's compression level; its default). On DamagedHelmet's 1024^2 maps effort 3
#: took 2.0-2.4x as long for 0.1-0.2 dB more PSNR (base colour 1.73 s 29.7 dB against 3.42 s 29.9 dB).
ETC1S_EFFORT = 1


def encode_basis(levels, *, codec: str, srgb: bool, uastc_level: int = 2, uastc_rdo: float | None = None,
                 etc1s_quality: int = 128, threads: int = 0) -> bytes:
    """A KTX2 file with a Basis Universal payload from ``levels`` (RGBA8, level 0 first).

    ``codec`` "uastc" (Zstandard-supercompressed; RDO only when ``uastc_rdo`` is a lambda) or
    "etc1s" (BasisLZ, ``etc1s_quality`` 1..255 as basisu's -q); ``srgb`` picks the colour space
    written to the DFD (:func:`set_colour_space`).
    """
    import alktx2

    levels = _check_levels(levels, 4)
    raw = [(a.tobytes(), a.shape[1], a.shape[0]) for a in levels]
    common = dict(srgb=srgb, linear=not srgb, threads=threads, check_for_alpha=True)
    try:
        if codec == "uastc":
            data = alktx2.encode_raw_mips_to_ktx2(
                raw, True, codec="uastc", quality=100, effort=UASTC_EFFORT[int(uastc_level)],
                uastc_rdo_lambda=float(uastc_rdo or 0.0), zstd_supercompression_level=UASTC_ZSTD_LEVEL, **common)
        elif codec == "etc1s":
            # the unified quality 1..100 maps to basisu's ETC1S quality level as round(2.55 * q)
            data = alktx2.encode_raw_mips_to_ktx2(raw, True, codec="etc1s", quality=max(1, round(etc1s_quality / 2.55)),
                                                  effort=ETC1S_EFFORT, **common)
        else:
            raise InputError(f"KTX2 codec {codec!r}: choose uastc or etc1s")
    except RuntimeError as exc:
        raise InputError(f"KTX2 {codec} encoder: {exc}") from None
    return set_colour_space(data, srgb=srgb)


def _bc5_dfd() -> bytes:
    """A basic DFD block for BC5 (khr_df.h; two 64-bit samples, red then green), linear."""
    samples = struct.pack("<IIII", 0 | (63 << 16), 0, 0, 0xFFFFFFFF) + struct.pack(
        "<IIII", 64 | (63 << 16) | (1 << 24), 0, 0, 0xFFFFFFFF)
    block_size = 24 + len(samples)
    block = struct.pack("<II4B4B8B", 0, 2 | (block_size << 16), MODEL_BC5, PRIMARIES_UNSPECIFIED,
                        TRANSFER_LINEAR, 0, 3, 3, 0, 0, 16, 0, 0, 0, 0, 0, 0, 0) + samples
    return struct.pack("<I", 4 + len(block)) + block


def encode_bc5(levels) -> bytes:
    """A KTX2 file of ``VK_FORMAT_BC5_UNORM_BLOCK`` from ``levels`` ((h, w, 2) uint8: x and y, level 0
    first), encoded with quicktex; level data stored smallest first, 16-byte aligned (KTX2 3.9)."""
    import quicktex
    from quicktex.s3tc.bc5 import BC5Encoder

    levels = _check_levels(levels, 2)
    payloads = []
    encoder = BC5Encoder(0, 1)
    for a in levels:
        h, w = a.shape[:2]
        rgba = np.zeros((h, w, 4), np.uint8)
        rgba[..., :2] = a
        rgba[..., 3] = 255
        payloads.append(bytes(encoder.encode(quicktex.RawTexture.frombytes(rgba.tobytes(), w, h)).tobytes()))
    dfd = _bc5_dfd()
    count = len(levels)
    dfd_off = HEADER_BYTES + LEVEL_ENTRY_BYTES * count
    pos = dfd_off + len(dfd)
    offsets = [0] * count
    body = bytearray()
    for k in reversed(range(count)):  # smallest level first in the file
        pad = -(pos + len(body)) % 16
        body += b"\0" * pad
        offsets[k] = pos + len(body)
        body += payloads[k]
    h, w = levels[0].shape[:2]
    header = KTX2_MAGIC + struct.pack("<9I", VK_FORMAT_BC5_UNORM_BLOCK, 1, w, h, 0, 0, 1, count, 0)
    header += struct.pack("<4I2Q", dfd_off, len(dfd), 0, 0, 0, 0)
    index = b"".join(struct.pack("<3Q", offsets[k], len(payloads[k]), len(payloads[k])) for k in range(count))
    return header + index + dfd + bytes(body)


def _parse_tga(data: bytes, width: int, height: int, name: str) -> np.ndarray:
    """RGBA8 from the uncompressed 32-bit TGA the transcoder's wrapper writes (BGRA, rows bottom-up
    unless bit 5 of the descriptor says top-down)."""
    if len(data) < 18 or data[2] != 2 or data[16] != 32:
        raise InputError(f"{name}: KTX2 transcoder returned an unexpected image")
    w, h = struct.unpack_from("<HH", data, 12)
    start = 18 + data[0]
    # a level smaller than a block comes back as the whole block (4 x 4): cropped here
    if not (width <= w <= width + 3 and height <= h <= height + 3) or len(data) < start + w * h * 4:
        raise InputError(f"{name}: KTX2 transcoder returned {w}x{h}, expected {width}x{height}")
    bgra = np.frombuffer(data, np.uint8, w * h * 4, start).reshape(h, w, 4)
    rgba = bgra[..., [2, 1, 0, 3]] if data[17] & 0x20 else bgra[::-1, :, [2, 1, 0, 3]]
    return np.ascontiguousarray(rgba[:height, :width])


def level_size(info: Ktx2Info, level: int) -> tuple[int, int]:
    """(width, height) of mip ``level``."""
    return max(1, info.width >> level), max(1, info.height >> level)


def decode_ktx2(data: bytes, name: str = "KTX2 file", *, level: int = 0,
                max_pixels: int | None = None) -> np.ndarray:
    """Mip ``level`` of a KTX2 file as uint8 (h, w, 4) RGBA (Basis: transcoded; (h, w, 3) where the
    payload has no alpha) or (h, w, 2) (BC5: x, y).

    Raises
    ------
    InputError
        What :func:`parse_ktx2` refuses; a level that does not exist; more pixels than
        ``max_pixels``; a payload the transcoder rejects.
    """
    info = parse_ktx2(data, name)
    if not 0 <= level < len(info.levels):
        raise InputError(f"{name}: KTX2 level {level}: the file has {len(info.levels)}")
    w, h = level_size(info, level)
    if max_pixels is not None and w * h > max_pixels:
        raise InputError(f"{name}: image is {w}x{h} = {w * h} pixels, over the limit of {max_pixels}")
    if info.vk_format == VK_FORMAT_BC5_UNORM_BLOCK:
        from quicktex.s3tc.bc5 import BC5Decoder, BC5Texture

        entry = info.levels[level]
        need = (-(-w // 4)) * (-(-h // 4)) * 16
        if info.supercompression or entry.length != need or entry.uncompressed_length != need:
            raise InputError(f"{name}: BC5 level {level} holds {entry.length} bytes, expected {need}")
        tex = BC5Texture.from_bytes(bytes(data[entry.offset:entry.offset + entry.length]), w, h)
        rgba = np.frombuffer(BC5Decoder(0, 1).decode(tex).tobytes(), np.uint8).reshape(h, w, 4)
        return np.ascontiguousarray(rgba[..., :2])
    if info.vk_format != VK_FORMAT_UNDEFINED or info.codec not in ("uastc", "etc1s"):
        raise InputError(f"{name}: KTX2 of vkFormat {info.vk_format}, colour model {info.colour_model}: "
                         "only Basis Universal (UASTC, ETC1S) and BC5 are read")
    import alktx2

    try:
        tga, _ = alktx2.decode_ktx2_to_bytes(bytes(data), format="tga", level=level)
    except RuntimeError as exc:
        raise InputError(f"{name}: KTX2 transcoder: {exc}") from None
    rgba = _parse_tga(tga, w, h, name)
    return rgba if info.has_alpha else np.ascontiguousarray(rgba[..., :3])
