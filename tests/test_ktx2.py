"""bumpkit.io.ktx2: the bounded parse refuses hostile files with one line; the BC5 container's blocks
decode the same with an independent decoder (texture2ddecoder); the DFD fix."""

import struct

import numpy as np
import pytest

from bumpkit.errors import InputError
from bumpkit.io.ktx2 import KTX2_MAGIC, decode_ktx2, encode_basis, encode_bc5, parse_ktx2


def _levels(size=16, channels=4):
    rng = np.random.default_rng(1)
    return [np.ascontiguousarray(rng.integers(0, 255, (max(1, size >> k), max(1, size >> k), channels),
                                              dtype=np.uint8)) for k in range(size.bit_length())]


def test_bc5_blocks_match_an_independent_decoder():
    texture2ddecoder = pytest.importorskip("texture2ddecoder")
    levels = _levels(channels=2)
    data = encode_bc5(levels)
    info = parse_ktx2(data)
    assert (info.vk_format, info.codec, info.transfer, info.primaries) == (141, "bc5", 1, 0)
    assert [lv.offset % 16 for lv in info.levels] == [0] * len(levels)
    assert info.levels[0].offset > info.levels[-1].offset  # smallest level first in the file
    for k, lv in enumerate(info.levels):
        s = max(1, 16 >> k)
        ref = np.frombuffer(texture2ddecoder.decode_bc5(data[lv.offset:lv.offset + lv.length], s, s),
                            np.uint8).reshape(s, s, 4)[..., [2, 1]]
        assert np.array_equal(decode_ktx2(data, level=k), ref)


def test_linear_uastc_says_linear_and_unspecified_primaries():
    info = parse_ktx2(encode_basis(_levels(), codec="uastc", srgb=False, uastc_level=0))
    assert (info.codec, info.transfer, info.primaries, info.supercompression) == ("uastc", 1, 0, 2)
    assert len(info.levels) == 5 and (info.width, info.height) == (16, 16)


def _patched(data, offset, fmt, value):
    out = bytearray(data)
    struct.pack_into(fmt, out, offset, value)
    return bytes(out)


@pytest.mark.parametrize("offset, fmt, value, words", [
    (20, "<I", 100000, "sides"),  # width
    (40, "<I", 20, "levels"),  # levelCount beyond what 16 x 16 allows
    (36, "<I", 6, "faces"),  # cube map
    (80, "<Q", 1 << 40, "outside"),  # level 0 offset
    (88, "<Q", 1 << 40, "outside"),  # level 0 length
    (48, "<I", 1 << 30, "outside"),  # DFD offset
    (44, "<I", 7, "scheme"),
])
def test_hostile_headers_are_one_line_errors(offset, fmt, value, words):
    data = encode_bc5(_levels(channels=2))
    with pytest.raises(InputError, match=words):
        decode_ktx2(_patched(data, offset, fmt, value))


def test_truncated_and_foreign_files():
    data = encode_bc5(_levels(channels=2))
    for cut in (0, 11, 79, 100, len(data) - 1):
        with pytest.raises(InputError):
            decode_ktx2(data[:cut])
    with pytest.raises(InputError, match="not a KTX2"):
        parse_ktx2(b"\x89PNG\r\n\x1a\n" + bytes(100))
    assert KTX2_MAGIC == data[:12]


def test_encoder_input_checks():
    with pytest.raises(InputError, match="multiples of 4"):
        encode_basis([np.zeros((6, 8, 4), np.uint8)], codec="uastc", srgb=False)
    with pytest.raises(InputError, match="halves"):
        encode_bc5([np.zeros((8, 8, 2), np.uint8), np.zeros((8, 8, 2), np.uint8)])
