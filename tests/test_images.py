"""bumpkit.io.images: exact round trips at every bit depth, and one clear error per bad file."""

import struct
import zlib

import imagecodecs
import numpy as np
import pytest
from PIL import Image

from bumpkit.errors import InputError, OutputError
from bumpkit.io.images import DEFAULT_MAX_PIXELS, read_image, write_image

RNG = np.random.default_rng(7)


def _random(shape, dtype):
    if np.dtype(dtype).kind == "f":
        return RNG.standard_normal(shape).astype(dtype)
    return RNG.integers(0, np.iinfo(dtype).max + 1, shape).astype(dtype)


@pytest.mark.parametrize("channels", [1, 2, 3, 4])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_png_round_trip_is_bit_exact(tmp_path, channels, dtype):
    shape = (13, 17) if channels == 1 else (13, 17, channels)
    a = _random(shape, dtype)
    path = write_image(tmp_path / "x.png", a)
    b = read_image(path)
    assert b.dtype == dtype and b.shape == a.shape
    assert np.array_equal(a, b)


@pytest.mark.parametrize("suffix,channels", [(".exr", c) for c in (1, 2, 3, 4)]
                         + [(".tif", c) for c in (1, 3, 4)])  # two-channel TIFF is refused (below)
def test_float_round_trip_is_bit_exact(tmp_path, channels, suffix):
    shape = (9, 11) if channels == 1 else (9, 11, channels)
    a = _random(shape, np.float32)
    b = read_image(write_image(tmp_path / f"x{suffix}", a))
    assert b.dtype == np.float32 and b.shape == a.shape
    assert np.array_equal(a, b)


def test_16bit_rgb_png_written_elsewhere_reads_exactly(tmp_path):
    # Pillow would read this file as 8-bit; the values above 255 prove it was not.
    a = _random((8, 8, 3), np.uint16) | np.uint16(0x0101)
    (tmp_path / "rgb16.png").write_bytes(imagecodecs.png_encode(a))
    b = read_image(tmp_path / "rgb16.png")
    assert b.dtype == np.uint16 and np.array_equal(a, b) and b.max() > 255


def test_pillow_formats_and_palette(tmp_path):
    gray16 = _random((6, 5), np.uint16)
    Image.fromarray(gray16).save(tmp_path / "g16.png")
    assert np.array_equal(read_image(tmp_path / "g16.png"), gray16)
    rgb = _random((6, 5, 3), np.uint8)
    Image.fromarray(rgb).save(tmp_path / "x.bmp")
    assert np.array_equal(read_image(tmp_path / "x.bmp"), rgb)
    pal = Image.fromarray(rgb).convert("P")
    pal.save(tmp_path / "p.png")
    got = read_image(tmp_path / "p.png")
    assert got.shape == (6, 5, 3) and np.array_equal(got, np.asarray(pal.convert("RGB")))


# --------------------------------------------------------------------------- bad input

def _png_bytes(shape=(32, 32), dtype=np.uint16):
    return imagecodecs.png_encode(_random(shape, dtype))


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="nope.png: no such file"):
        read_image(tmp_path / "nope.png")


def test_directory(tmp_path):
    with pytest.raises(InputError, match="is a directory"):
        read_image(tmp_path)


def test_zero_byte_file(tmp_path):
    (tmp_path / "empty.png").write_bytes(b"")
    with pytest.raises(InputError, match=r"empty.png: empty file \(0 bytes\)"):
        read_image(tmp_path / "empty.png")


@pytest.mark.parametrize("keep", [0.5, 0.98, 20 / 1000])
def test_truncated_png(tmp_path, keep):
    data = _png_bytes()
    (tmp_path / "cut.png").write_bytes(data[: max(12, int(len(data) * keep))])
    with pytest.raises(InputError, match="cut.png: truncated or corrupt PNG"):
        read_image(tmp_path / "cut.png")


def test_non_image(tmp_path):
    (tmp_path / "notes.png").write_text("this is not an image\n")
    with pytest.raises(InputError, match="notes.png: not an image"):
        read_image(tmp_path / "notes.png")


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("suffix", [".exr", ".tif"])
def test_float_with_nan_or_inf(tmp_path, bad, suffix):
    a = _random((8, 8), np.float32)
    a[3, 4] = bad
    path = tmp_path / f"bad{suffix}"
    if suffix == ".exr":
        import OpenEXR
        OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                     {"Y": a}).write(str(path))
    else:
        path.write_bytes(imagecodecs.tiff_encode(a))
    with pytest.raises(InputError, match=f"bad{suffix}: float image contains 1 NaN or Inf"):
        read_image(path)


def _huge_png_header(width, height):
    ihdr = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    chunk = struct.pack(">I", len(ihdr)) + b"IHDR" + ihdr + struct.pack(">I", zlib.crc32(b"IHDR" + ihdr))
    # A few bytes of IDAT: decoding this would fail or need 20 GB, so the limit must come first.
    idat = zlib.compress(b"\0" * 64)
    return (b"\x89PNG\r\n\x1a\n" + chunk + struct.pack(">I", len(idat)) + b"IDAT" + idat
            + struct.pack(">I", zlib.crc32(b"IDAT" + idat)))


def test_pixel_limit_is_checked_from_the_header(tmp_path):
    path = tmp_path / "huge.png"
    path.write_bytes(_huge_png_header(100_000, 100_000))
    with pytest.raises(InputError, match=r"huge.png: image is 100000x100000 = 10000000000 pixels, over the limit"):
        read_image(path)


def test_pixel_limit_can_be_raised_and_lowered(tmp_path):
    path = tmp_path / "small.png"
    path.write_bytes(_png_bytes((40, 50)))
    with pytest.raises(InputError, match="over the limit of 1999"):
        read_image(path, max_pixels=1999)
    assert read_image(path, max_pixels=2000).shape == (40, 50)
    assert DEFAULT_MAX_PIXELS >= 16384 * 16384


@pytest.mark.parametrize("suffix,writer", [
    (".exr", lambda a, p: __import__("OpenEXR").File(
        {"compression": __import__("OpenEXR").ZIP_COMPRESSION, "type": __import__("OpenEXR").scanlineimage},
        {"Y": a}).write(str(p))),
    (".tif", lambda a, p: p.write_bytes(imagecodecs.tiff_encode(a))),
])
def test_pixel_limit_for_exr_and_tiff(tmp_path, suffix, writer):
    path = tmp_path / f"img{suffix}"
    writer(_random((30, 40), np.float32), path)
    with pytest.raises(InputError, match=r"img.*: image is 40x30 = 1200 pixels"):
        read_image(path, max_pixels=1000)


@pytest.mark.parametrize("suffix", [".exr", ".tif"])
def test_truncated_float_images(tmp_path, suffix):
    good = write_image(tmp_path / f"good{suffix}", _random((64, 64, 3), np.float32))
    cut = tmp_path / f"cut{suffix}"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(InputError, match=f"cut{suffix}: truncated or corrupt"):
        read_image(cut)


# --------------------------------------------------------------------------- writing

def test_write_refuses_nan_and_leaves_nothing(tmp_path):
    a = np.zeros((4, 4, 3), np.float32)
    a[1, 1, 1] = np.nan
    with pytest.raises(OutputError, match="NaN or Inf"):
        write_image(tmp_path / "n.exr", a)
    assert list(tmp_path.iterdir()) == []


def test_write_never_overwrites_without_force(tmp_path):
    a = _random((4, 4), np.uint8)
    path = write_image(tmp_path / "a.png", a)
    before = path.read_bytes()
    with pytest.raises(OutputError, match="exists; pass force=True to overwrite"):
        write_image(path, a[::-1].copy())
    assert path.read_bytes() == before
    write_image(path, a[::-1].copy(), force=True)
    assert np.array_equal(read_image(path), a[::-1])


def test_write_rejects_wrong_suffix_and_dtype(tmp_path):
    with pytest.raises(OutputError, match="float images are written as .exr or .tif"):
        write_image(tmp_path / "f.png", np.zeros((2, 2), np.float32))
    with pytest.raises(OutputError, match="written as .png, .tif, .jpg or .webp"):
        write_image(tmp_path / "i.exr", np.zeros((2, 2), np.uint8))
    with pytest.raises(OutputError, match="written as .png or .tif"):
        write_image(tmp_path / "i.exr", np.zeros((2, 2), np.uint16))
    with pytest.raises(OutputError, match="unsupported sample type"):
        write_image(tmp_path / "i.png", np.zeros((2, 2), np.int32))
    with pytest.raises(OutputError, match="two-channel TIFF"):
        write_image(tmp_path / "i.tif", np.zeros((2, 2, 2), np.uint8))
    assert list(tmp_path.iterdir()) == []


def test_write_into_missing_directory(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        write_image(tmp_path / "no" / "x.png", np.zeros((2, 2), np.uint8))


# --------------------------------------------------------------------------- the fast PNG encoder

@pytest.mark.parametrize("shape,dtype", [((1, 1), np.uint8), ((3, 5, 3), np.uint16), ((70, 33, 4), np.uint8),
                                         ((5, 7, 2), np.uint16), ((2, 9), np.uint16), ((1, 3, 3), np.uint8),
                                         ((300, 41, 3), np.uint16)])
def test_fast_png_encoder_decodes_exactly_with_libpng_and_pillow(shape, dtype):
    import io

    from bumpkit.io.png import write_png

    a = _random(shape, dtype)
    # smooth rows too, so that Paeth predicts something
    a[len(a) // 2:] = np.sort(a[len(a) // 2:], axis=1)
    buf = io.BytesIO()
    write_png(buf, a)
    assert np.array_equal(imagecodecs.png_decode(buf.getvalue()).reshape(a.shape), a)
    if a.ndim == 2 or dtype == np.uint8:  # Pillow reads 16-bit RGB wrongly (see images.py)
        assert np.array_equal(np.asarray(Image.open(io.BytesIO(buf.getvalue()))).reshape(a.shape), a)


def test_large_images_take_the_fast_path_and_round_trip(tmp_path):
    from bumpkit.io.images import FAST_PNG_MIN_BYTES

    y, x = np.mgrid[0:512, 0:700]
    a = np.stack([(x * 37 + y) % 65536, (y * 91) % 65536, (x ^ y) % 65536], -1).astype(np.uint16)
    assert a.nbytes >= FAST_PNG_MIN_BYTES
    path = write_image(tmp_path / "big.png", a)
    assert np.array_equal(read_image(path), a)
    assert path.stat().st_size < a.nbytes / 4  # and it did compress this smooth pattern
