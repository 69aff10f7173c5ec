"""Hostile images: no hangs, no bombs, the pixel limit on what the decoder really uses.

Every file is built here, byte by byte where the point is a malformed header; big
images are described by their headers only (a bomb is refused from the header, so
the pixels need not exist).
"""

import base64
import io
import json
import re
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

from bumpkit.errors import InputError
from bumpkit.io.imageheader import exr_header, png_header, tiff_header
from bumpkit.io.images import decode_image, pixel_limit, read_image, write_image

TIMEOUT = 60


# --------------------------------------------------------------------------- builders

def png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def png_ihdr(w, h, depth=8, colour=2) -> bytes:
    return png_chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, colour, 0, 0, 0))


def bomb_png(w, h) -> bytes:
    """A PNG header announcing w x h RGB8 with a few bytes of data: a bomb is refused
    from its header, so the rest need not exist."""
    return (b"\x89PNG\r\n\x1a\n" + png_ihdr(w, h) + png_chunk(b"IDAT", zlib.compress(b"\0" * 64))
            + png_chunk(b"IEND", b""))


def exr_attr(name: bytes, kind: bytes, value: bytes) -> bytes:
    return name + b"\0" + kind + b"\0" + struct.pack("<i", len(value)) + value


def box2i(x0, y0, x1, y1) -> bytes:
    return struct.pack("<4i", x0, y0, x1, y1)


def write_exr(path, arr):
    write_image(path, arr)
    return path.read_bytes()


def tiff_ifd(entries, *, endian="<", extra=b"") -> bytes:
    """A little-endian TIFF: header, then one IFD of (tag, type, count, value) entries."""
    head = b"II*\x00" + struct.pack(endian + "I", 8)
    ifd = struct.pack(endian + "H", len(entries))
    for tag, typ, count, value in entries:
        raw = struct.pack(endian + ("H" if typ == 3 else "I"), value)
        ifd += struct.pack(endian + "HHI", tag, typ, count) + raw.ljust(4, b"\0")
    return head + ifd + struct.pack(endian + "I", 0) + extra


def run_python(code: str, *args, timeout=TIMEOUT):
    return subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)


# VmHWM, not ru_maxrss: Linux carries the parent's (pytest's) RSS high-water mark into
# the rusage of an exec'd child, VmHWM is the child's own address space's peak
_READ_AND_MEASURE = """
import sys
from bumpkit.errors import InputError
from bumpkit.io.images import read_image
try:
    read_image(sys.argv[1])
    print("accepted")
except InputError as exc:
    print("refused:", exc)
hwm = [line for line in open("/proc/self/status") if line.startswith("VmHWM:")][0]
print(int(hwm.split()[1]) // 1024, "MiB")
"""


def read_in_child(path):
    """(verdict line, peak RSS in MiB) of read_image(path) in a fresh process."""
    proc = run_python(_READ_AND_MEASURE, path)
    assert proc.returncode == 0, proc.stderr
    verdict, rss = proc.stdout.strip().splitlines()
    return verdict, int(rss.split()[0])


def bumpkit(*args, timeout=TIMEOUT):
    return subprocess.run([sys.executable, "-m", "bumpkit", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)


_PROGRESS = re.compile(r"^bumpkit: \w+ .*\(\w+\): \d+/\d+")  # a progress report, not an error


def assert_one_line_error(proc, *needles):
    lines = [line for line in proc.stderr.strip().splitlines() if not _PROGRESS.match(line)]
    assert proc.returncode == 1, proc.stderr
    assert len(lines) == 1 and lines[0].startswith("bumpkit: error: "), proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


# --------------------------------------------------------------------------- EXR

def test_exr_attribute_of_negative_size_fails_instead_of_looping(tmp_path):
    """32 bytes whose attribute size is -8 sent the old parser back to the start forever."""
    data = b"\x76\x2f\x31\x01" + struct.pack("<I", 2) + b"a\0b\0" + struct.pack("<i", -8)
    data = data.ljust(32, b"\0")
    path = tmp_path / "neg.exr"
    path.write_bytes(data)
    with pytest.raises(InputError, match="size -8"):
        exr_header(data, "neg.exr")
    verdict, _ = read_in_child(path)  # under a timeout: a hang fails the test
    assert verdict.startswith("refused:") and "size -8" in verdict


def test_exr_with_a_small_data_window_before_the_real_one_is_refused(tmp_path):
    """OpenEXR uses the last dataWindow, a first-match checker the first: refuse both."""
    real = write_exr(tmp_path / "real.exr", np.ones((64, 80, 3), np.float32))
    decoy = exr_attr(b"dataWindow", b"box2i", box2i(0, 0, 0, 0))
    hostile = real[:8] + decoy + real[8:]
    with pytest.raises(InputError, match="dataWindow appears twice"):
        decode_image(hostile, "decoy.exr", max_pixels=100)
    with pytest.raises(InputError, match="dataWindow appears twice"):
        decode_image(hostile, "decoy.exr")


def test_multipart_exr_counts_every_part_against_the_limit(tmp_path):
    import OpenEXR

    disp = (np.array([0, 0], np.int32), np.array([199, 99], np.int32))
    parts = [OpenEXR.Part({"type": OpenEXR.scanlineimage, "displayWindow": disp},
                          {"Z": np.zeros(shape, np.float32)}, name)
             for name, shape in (("small", (2, 3)), ("big", (100, 200)))]
    path = tmp_path / "multi.exr"
    OpenEXR.File(parts).write(str(path))
    header = exr_header(path.read_bytes(), "multi.exr")
    assert (header.width, header.height, header.pixels) == (3, 2, 6 + 20000)
    with pytest.raises(InputError, match="20006 pixels, over the limit of 1000"):
        read_image(path, max_pixels=1000)  # part 0 alone (6 px) is far under it
    assert read_image(path, max_pixels=20006).shape == (2, 3)


def test_exr_ambiguities_the_header_parser_does_not_see_are_refused(tmp_path, monkeypatch):
    """The decoder's own reading of the header must agree with the one the limit used."""
    from bumpkit.io import images, imageheader

    data = write_exr(tmp_path / "a.exr", np.ones((4, 5), np.float32))
    lying = imageheader.ImageHeader("exr", 1, 1, 1, 4, 1, 4)
    monkeypatch.setattr(images, "read_header", lambda d, n: lying)
    with pytest.raises(InputError, match="ambiguous"):
        decode_image(data, "a.exr")


# --------------------------------------------------------------------------- TIFF

def test_tiff_with_two_image_width_tags_is_refused():
    """libtiff keeps the first ImageWidth, the old checker the last (5.3 GB from 875 KB)."""
    data = tiff_ifd([(256, 4, 1, 100000), (256, 4, 1, 4), (257, 4, 1, 4), (258, 3, 1, 8),
                     (277, 3, 1, 1)])
    with pytest.raises(InputError, match="tag 256 appears twice"):
        tiff_header(data, "two.tif")
    with pytest.raises(InputError, match="tag 256 appears twice"):
        decode_image(data, "two.tif")


def test_tiff_directory_offset_outside_the_file_is_refused_without_allocating(tmp_path):
    """A 16-byte TIFF whose IFD offset is 0xFFFFFF00 made the checker allocate 4.2 GB."""
    path = tmp_path / "far.tif"
    path.write_bytes(b"II*\x00" + struct.pack("<I", 0xFFFFFF00) + b"\0" * 8)
    verdict, rss = read_in_child(path)
    assert verdict.startswith("refused:") and "outside the file" in verdict
    assert rss < 200, f"peak RSS {rss} MiB"


@pytest.mark.parametrize("entries, match", [
    ([(257, 4, 1, 4)], "no tag 256"),
    ([(256, 4, 1, 0), (257, 4, 1, 4)], "invalid image size"),
    ([(256, 4, 3, 4), (257, 4, 1, 4)], "more than one value"),
    ([(256, 4, 1, 4), (257, 4, 1, 4), (258, 3, 3, 0xFFF0)], "tag 258 points outside the file"),
])
def test_tiff_header_variants_are_refused(entries, match):
    with pytest.raises(InputError, match=match):
        tiff_header(tiff_ifd(entries), "t.tif")


def test_tiff_size_is_the_one_libtiff_decodes():
    import imagecodecs

    arr = np.arange(6 * 10, dtype=np.uint8).reshape(6, 10)
    data = imagecodecs.tiff_encode(arr)
    header = tiff_header(data, "t.tif")
    assert (header.width, header.height) == (10, 6)
    with pytest.raises(InputError, match="60 pixels, over the limit of 59"):
        decode_image(data, "t.tif", max_pixels=59)
    assert (decode_image(data, "t.tif", max_pixels=60) == arr).all()


# --------------------------------------------------------------------------- PNG

def test_png_with_a_second_ihdr_is_one_input_error(tmp_path):
    """libpng's message for it used to escape as a UnicodeDecodeError (exit 70)."""
    raw = b"".join(b"\0" + bytes(12) for _ in range(4))
    data = (b"\x89PNG\r\n\x1a\n" + png_ihdr(4, 4) + png_ihdr(40000, 40000)
            + png_chunk(b"IDAT", zlib.compress(raw)) + png_chunk(b"IEND", b""))
    with pytest.raises(InputError, match="second IHDR"):
        png_header(data, "two.png")
    path = tmp_path / "two.png"
    path.write_bytes(data)
    out = tmp_path / "out.png"
    proc = bumpkit("filter", path, "--op", "blur", "-o", out)
    assert_one_line_error(proc, "two.png", "second IHDR")
    assert not out.exists()


def test_png_bomb_is_refused_from_its_header_in_little_memory(tmp_path):
    path = tmp_path / "bomb.png"
    path.write_bytes(bomb_png(20000, 20000))
    verdict, rss = read_in_child(path)
    assert "400000000 pixels, over the limit of 268435456" in verdict
    assert rss < 200, f"peak RSS {rss} MiB"


def test_png_libpng_warnings_do_not_reach_stderr(tmp_path):
    """An ancillary chunk with a bad CRC makes libpng print 'PNG warning' itself."""
    raw = b"".join(b"\0" + bytes(12) for _ in range(4))
    bad = struct.pack(">I", 3) + b"tEXt" + b"a\0b" + b"\0\0\0\1"
    path = tmp_path / "warn.png"
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + png_ihdr(4, 4) + bad
                     + png_chunk(b"IDAT", zlib.compress(raw)) + png_chunk(b"IEND", b""))
    proc = bumpkit("filter", path, "--op", "blur", "-o", tmp_path / "out.png")
    assert proc.returncode == 0, proc.stderr
    assert "PNG warning" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "wrote" in proc.stderr


def test_corrupt_exr_is_one_line_without_openexr_text(tmp_path):
    data = write_exr(tmp_path / "a.exr", np.random.default_rng(0).random((64, 64, 3), dtype=np.float32))
    path = tmp_path / "cut.exr"
    path.write_bytes(data[: len(data) // 2])
    proc = bumpkit("filter", path, "--op", "blur", "-o", tmp_path / "out.exr")
    assert_one_line_error(proc, "cut.exr", "corrupt EXR")


# --------------------------------------------------------------------------- Pillow formats

def _bmp_header(w, h) -> bytes:
    """A 24-bit BMP header for w x h with no pixel data after it."""
    row = (w * 3 + 3) & ~3
    return (b"BM" + struct.pack("<IHHI", 54 + row * h, 0, 0, 54)
            + struct.pack("<IiiHHIIiiII", 40, w, h, 1, 24, 0, row * h, 2835, 2835, 0, 0))


def test_max_pixels_raises_pillows_own_cap(tmp_path, monkeypatch):
    from PIL import Image

    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", 50)  # stands in for Pillow's 89.5 Mpx
    path = tmp_path / "a.bmp"
    Image.fromarray(np.full((20, 30, 3), 7, np.uint8)).save(path)
    with _no_warnings():
        assert read_image(path, max_pixels=600).shape == (20, 30, 3)
    with pytest.raises(InputError, match="over the limit of 599"):
        read_image(path, max_pixels=599)
    assert Image.MAX_IMAGE_PIXELS == 50  # Pillow's global is restored


class _no_warnings:
    def __enter__(self):
        import warnings
        self._cm = warnings.catch_warnings(record=True)
        self.caught = self._cm.__enter__()
        warnings.simplefilter("always")

    def __exit__(self, *exc):
        self._cm.__exit__(*exc)
        assert not self.caught, [str(w.message) for w in self.caught]


def test_pillow_decompression_bomb_warning_does_not_leak(tmp_path):
    """Between Pillow's cap (89.5 Mpx) and bumpkit's limit, Pillow warns on stderr."""
    path = tmp_path / "wide.bmp"
    path.write_bytes(_bmp_header(10000, 9000))  # 90 Mpx, no pixel data
    proc = bumpkit("filter", path, "--op", "blur", "-o", tmp_path / "out.png")
    assert_one_line_error(proc, "wide.bmp")
    assert "DecompressionBomb" not in proc.stderr and "decompression bomb" not in proc.stderr
    proc = bumpkit("filter", path, "--op", "blur", "-o", tmp_path / "out.png", "--max-pixels", "1e6")
    assert_one_line_error(proc, "wide.bmp", "over the limit of 1000000")


# --------------------------------------------------------------------------- every command, every texture

@pytest.fixture
def bomb(tmp_path):
    path = tmp_path / "bomb.png"
    path.write_bytes(bomb_png(16385, 16384))  # one column over the default limit
    return path


@pytest.fixture
def small_png(tmp_path):
    path = tmp_path / "small.png"
    write_image(path, np.full((16, 16, 3), 128, np.uint8))
    return path


def _quad_obj(tmp_path, texture=None):
    obj = tmp_path / "quad.obj"
    lines = ["v 0 0 0", "v 1 0 0", "v 1 1 0", "v 0 1 0", "vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1",
             "vn 0 0 1", "f 1/1/1 2/2/1 3/3/1", "f 1/1/1 3/3/1 4/4/1"]
    if texture is not None:
        (tmp_path / "quad.mtl").write_text(f"newmtl m\nKd 1 1 1\nmap_Kd {texture.name}\n")
        lines = ["mtllib quad.mtl", "usemtl m"] + lines
    obj.write_text("\n".join(lines) + "\n")
    return obj


def _textured_gltf(tmp_path, image_bytes):
    """A one-triangle glTF whose base colour texture is ``image_bytes`` (a data: URI)."""
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    uv = np.array([[0, 1], [1, 1], [0, 0]], np.float32)
    blob = pos.tobytes() + uv.tobytes()
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0}],
        "images": [{"uri": "data:image/png;base64," + base64.b64encode(image_bytes).decode()}],
        "buffers": [{"byteLength": len(blob),
                     "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36},
                        {"buffer": 0, "byteOffset": 36, "byteLength": 24}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                       "min": [0, 0, 0], "max": [1, 1, 0]},
                      {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"}],
    }
    path = tmp_path / "tri.gltf"
    path.write_text(json.dumps(doc))
    return path


def test_render_texture_flags_obey_the_pixel_limit(tmp_path, bomb, small_png):
    mesh = _quad_obj(tmp_path)
    out = tmp_path / "r.png"
    for flag in ("--base", "--normal-map", "--emissive"):
        proc = bumpkit("render", mesh, "-o", out, "--size", "16", flag, bomb)
        assert_one_line_error(proc, "bomb.png", "over the limit of 268435456")
    proc = bumpkit("render", mesh, "-o", out, "--size", "16", "--base", small_png, "--max-pixels", "255")
    assert_one_line_error(proc, "small.png", "256 pixels, over the limit of 255")
    assert not out.exists()
    proc = bumpkit("render", mesh, "-o", out, "--size", "16", "--base", small_png, "--max-pixels", "256")
    assert proc.returncode == 0, proc.stderr


def test_render_gltf_embedded_texture_obeys_the_pixel_limit(tmp_path, small_png):
    out = tmp_path / "r.png"
    proc = bumpkit("render", _textured_gltf(tmp_path, bomb_png(16385, 16384)), "-o", out, "--size", "16")
    assert_one_line_error(proc, "over the limit of 268435456")
    proc = bumpkit("render", _textured_gltf(tmp_path, small_png.read_bytes()), "-o", out, "--size", "16",
                   "--max-pixels", "100")
    assert_one_line_error(proc, "256 pixels, over the limit of 100")
    assert not out.exists()


def test_obj_material_texture_obeys_the_pixel_limit(tmp_path, bomb, small_png):
    out = tmp_path / "r.png"
    proc = bumpkit("render", _quad_obj(tmp_path, bomb), "-o", out, "--size", "16")
    assert_one_line_error(proc, "over the limit of 268435456")
    proc = bumpkit("render", _quad_obj(tmp_path, small_png), "-o", out, "--size", "16", "--max-pixels", "100")
    assert_one_line_error(proc, "over the limit of 100;")
    assert not out.exists()


def test_tangents_normal_map_obeys_the_pixel_limit(tmp_path, bomb, small_png):
    mesh = _quad_obj(tmp_path)
    out = tmp_path / "t.glb"
    proc = bumpkit("tangents", mesh, "-o", out, "--normal-map", bomb)
    assert_one_line_error(proc, "bomb.png", "over the limit of 268435456")
    proc = bumpkit("tangents", mesh, "-o", out, "--normal-map", small_png, "--max-pixels", "100")
    assert_one_line_error(proc, "small.png", "over the limit of 100")
    assert not out.exists()


def test_verify_maps_obey_the_pixel_limit(tmp_path, bomb, small_png):
    mesh = _quad_obj(tmp_path)
    proc = bumpkit("verify", mesh, "--height", bomb, "--size", "16", "--views", "1")
    assert_one_line_error(proc, "bomb.png", "over the limit of 268435456")
    proc = bumpkit("verify", mesh, "--height", small_png, "--normal-map", bomb, "--size", "16", "--views", "1")
    assert_one_line_error(proc, "bomb.png", "over the limit of 268435456")
    proc = bumpkit("verify", mesh, "--height", small_png, "--size", "16", "--views", "1", "--max-pixels", "100")
    assert_one_line_error(proc, "small.png", "over the limit of 100")


@pytest.mark.parametrize("command", ["filter", "normals", "height"])
def test_image_commands_obey_the_pixel_limit(tmp_path, bomb, command):
    args = {"filter": ["--op", "blur", "-o", tmp_path / "o.png"], "normals": [], "height": []}[command]
    proc = bumpkit(command, bomb, *args)
    assert_one_line_error(proc, "bomb.png", "over the limit of 268435456")


def test_write_glb_normal_map_obeys_the_current_limit(small_png):
    from bumpkit.io.gltf_write import normal_map_bytes

    assert normal_map_bytes(small_png)[1] == "image/png"
    with pixel_limit(255), pytest.raises(InputError, match="over the limit of 255"):
        normal_map_bytes(small_png)
    with pytest.raises(InputError, match="over the limit"):
        normal_map_bytes(bomb_png(16385, 16384))


# --------------------------------------------------------------------------- the fuzz run

@pytest.mark.slow
def test_fuzz_image_header_parsers_with_a_fixed_seed():
    """A few seconds of mutations of tests/corpus/images; a hang fails through the timeout."""
    tool = Path(__file__).resolve().parent.parent / "tools" / "fuzz_image_headers.py"
    proc = subprocess.run([sys.executable, str(tool), "--seed", "0", "--rounds", "2000"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "0 findings" in proc.stdout


# --------------------------------------------------------------------------- values, encoders, reports

@pytest.mark.parametrize("peak", [1e19, 1e20, 1e30, 3e38, -3.4e38])
@pytest.mark.parametrize("kernel", ["central", "central4", "sobel", "spectral"])
def test_huge_finite_heights_give_the_exact_unit_normals(peak, kernel):
    """Heights >= 1e20 squared past FLT_MAX in the kernels: zero or NaN normals. The
    reference is the float64 numpy gradient, normalised in float64."""
    from bumpkit.maps.normalmap import (encode_normals, height_gradient, height_to_normal,
                                        height_to_normal_map, normals_from_gradient)

    rng = np.random.default_rng(3)
    h = (rng.random((9, 10)) * peak).astype(np.float32)
    h[3:5, 3:6] = np.float32(peak)
    for edge in ("wrap", "reflect"):
        n = height_to_normal(h, kernel=kernel, edge=edge)
        assert np.isfinite(n).all()
        assert np.abs(np.linalg.norm(n.astype(np.float64), axis=-1) - 1).max() < 1e-5
        ref = normals_from_gradient(*height_gradient(h.astype(np.float64), kernel=kernel, edge=edge))
        assert np.abs(n - ref).max() < 1e-4
        enc = height_to_normal_map(h, kernel=kernel, edge=edge, bits=16)
        assert np.abs(enc.astype(np.int64) - encode_normals(ref, 16)).max() <= 1


def test_huge_float_heights_through_the_cli_write_no_nan(tmp_path):
    h = np.zeros((16, 16), np.float32)
    h[6:10, 6:10] = 1e20
    src = tmp_path / "h.exr"
    write_image(src, h)
    proc = bumpkit("normals", src, "--bits", "32", "-o", tmp_path / "n.exr")
    assert proc.returncode == 0, proc.stderr
    n = read_image(tmp_path / "n.exr") * 2 - 1
    assert np.isfinite(n).all()
    assert np.abs(np.linalg.norm(n, axis=-1) - 1).max() < 1e-5
    assert np.abs(n[5, 8, 1]) > 0.99  # the wall above the plateau is vertical: the normal horizontal


@pytest.mark.parametrize("blur", ["1e308", "1e6", "257"])
def test_blur_beyond_the_bound_is_one_line_error(tmp_path, blur):
    src = tmp_path / "h.png"
    write_image(src, np.zeros((8, 8), np.uint8))
    proc = bumpkit("normals", src, "--blur", blur, "-o", tmp_path / "n.png", timeout=30)
    assert_one_line_error(proc, "h.png", "at most 256 texels")
    assert not (tmp_path / "n.png").exists()


@pytest.mark.parametrize("shape", [(1, 3000, 3), (3000, 1, 3), (1, 300000, 3), (300000, 1, 1),
                                   (1, 1, 4), (2, 1, 2), (1, 1_200_000, 1)])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_png_writer_takes_any_shape(tmp_path, shape, dtype):
    """A 1 x N or N x 1 image overflowed libpng's output-size estimate (exit 70)."""
    rng = np.random.default_rng(0)
    a = rng.integers(0, np.iinfo(dtype).max + 1, shape, dtype=dtype).squeeze(axis=2) \
        if shape[2] == 1 else rng.integers(0, np.iinfo(dtype).max + 1, shape, dtype=dtype)
    out = tmp_path / "a.png"
    write_image(out, a)
    if max(shape[:2]) > 1_000_000:
        from PIL import Image

        Image.MAX_IMAGE_PIXELS = None
        with Image.open(out) as im:  # libpng refuses over 1e6 per side; Pillow decodes it
            assert im.size == (shape[1], shape[0])
        Image.MAX_IMAGE_PIXELS = 89478485
        return
    assert (read_image(out) == a).all()


def test_filter_on_a_one_row_png(tmp_path):
    src = tmp_path / "row.png"
    write_image(src, np.random.default_rng(0).integers(0, 256, (1, 200000, 3), dtype=np.uint8))
    proc = bumpkit("filter", src, "--op", "blur,sobel", "-o", tmp_path / "out.png")
    assert proc.returncode == 0, proc.stderr
    assert read_image(tmp_path / "out.png").shape == (1, 200000, 3)


def test_verify_on_a_one_pixel_render_writes_valid_json(tmp_path, fixtures_dir):
    """No pixel to compare: undefined statistics are null, never a NaN token."""
    out = tmp_path / "rep"
    proc = bumpkit("verify", fixtures_dir / "meshes" / "spot_triangulated.obj", "--height",
                   fixtures_dir / "textures" / "SheetMetal002" / "SheetMetal002_1K-PNG_Displacement.png",
                   "--size", "1x1", "--views", "2", "-o", out, timeout=120)
    assert proc.returncode == 3, proc.stderr  # nothing judged: a FAIL (exit 3), not a crash
    summary = [line for line in proc.stderr.splitlines() if line.startswith("bumpkit: verify FAIL")]
    assert len(summary) == 1 and "mean n/a deg" in summary[0], proc.stderr

    def no_constants(token):
        raise AssertionError(f"report.json holds {token}")

    report = json.loads((out / "report.json").read_text(), parse_constant=no_constants)
    assert report["overall"]["pixels"] == 0 and report["overall"]["mean_deg"] is None
    assert all(v["mean_deg"] is None and v["judged"] is False for v in report["views"])


def test_json_safe_replaces_every_non_finite_float():
    from bumpkit.io.jsontext import json_safe

    value = {"a": float("nan"), "b": [1.0, float("inf"), {"c": -float("inf")}], "d": (2, "x")}
    assert json_safe(value) == {"a": None, "b": [1.0, None, {"c": None}], "d": [2, "x"]}
    json.dumps(json_safe(value), allow_nan=False)


def test_numpy_runtime_warnings_do_not_reach_stderr(tmp_path):
    """A warning raised inside a command is at most one line, numpy's float ones none."""
    code = ("import sys, warnings, numpy as np\n"
            "from bumpkit import cli\n"
            "from bumpkit.cli import filter as f\n"
            "real = f.run_filter\n"
            "def noisy(args):\n"
            "    np.float32(1e38) * np.float32(1e38)\n"
            "    np.array([0.0]) / 0.0\n"
            "    warnings.warn('something odd\\nover two lines')\n"
            "    return real(args)\n"
            "f.run_filter = noisy\n"
            "sys.exit(cli.main(sys.argv[1:]))\n")
    src = tmp_path / "a.png"
    write_image(src, np.zeros((4, 4), np.uint8))
    proc = run_python(code, "filter", src, "--op", "blur", "-o", tmp_path / "b.png")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines[0] == "bumpkit: warning: something odd over two lines", proc.stderr
    assert len(lines) == 2 and lines[1].startswith("wrote"), proc.stderr


def _progressive_jpeg(size: int = 64) -> bytes:
    from PIL import Image

    rng = np.random.default_rng(3)
    buf = io.BytesIO()
    Image.fromarray(rng.integers(0, 255, (size, size, 3), dtype=np.uint8)).save(buf, "JPEG", progressive=True)
    return buf.getvalue()


def _many_scans(jpeg: bytes, scans: int) -> bytes:
    """``jpeg`` with its last scan repeated until it has ``scans`` scans (libjpeg decodes it,
    with a warning about the repeated refinement)."""
    last = jpeg.rindex(b"\xff\xda")
    body, scan = jpeg[:last], jpeg[last:-2]
    assert jpeg.endswith(b"\xff\xd9")
    from bumpkit.io.imageheader import jpeg_scan_count

    have = jpeg_scan_count(jpeg, "x")
    return body + scan * (scans - have + 1) + b"\xff\xd9"


def test_a_progressive_jpeg_with_too_many_scans_is_refused_before_decoding():
    from bumpkit.io.imageheader import MAX_JPEG_SCANS, jpeg_scan_count

    plain = _progressive_jpeg()
    scans = jpeg_scan_count(plain, "plain.jpg")
    assert 6 <= scans <= 12  # libjpeg's progressive script
    assert decode_image(plain, "plain.jpg").shape == (64, 64, 3)
    at_limit = _many_scans(plain, MAX_JPEG_SCANS)
    assert jpeg_scan_count(at_limit, "x") == MAX_JPEG_SCANS
    assert decode_image(at_limit, "limit.jpg").shape == (64, 64, 3)
    bomb = _many_scans(plain, 2000)
    with pytest.raises(InputError, match=rf"^bomb.jpg: JPEG has more than {MAX_JPEG_SCANS} scans"):
        decode_image(bomb, "bomb.jpg")


def _ztxt_bomb(chunks: int, inflated: int) -> bytes:
    """A 4x4 PNG with ``chunks`` zTXt chunks, each inflating to ``inflated`` bytes."""
    from bumpkit.io.images import encode_png

    png = encode_png(np.zeros((4, 4, 3), np.uint8))
    ztxt = png_chunk(b"zTXt", b"Comment\0\0" + zlib.compress(b"A" * inflated, 9))
    return png[:33] + ztxt * chunks + png[33:]


def test_png_text_chunks_never_reach_libpng(monkeypatch):
    # libpng inflates every zTXt/iTXt chunk it meets (37 ms and up to 8 MiB each here; 200 of
    # them peaked at 1.59 GB): the decoder is given the file without its text chunks, and the
    # one record bumpkit reads is a stored tEXt it reads itself
    from bumpkit.io import images
    from bumpkit.io.mapmeta import png_texts, png_with_text, record_metadata

    record = {"convention": "opengl", "width": 4, "height": 4}
    bomb = png_with_text(_ztxt_bomb(20, 8 << 20), record_metadata(record))
    given = []
    real = images._decode_codec
    monkeypatch.setattr(images, "_decode_codec", lambda data, name, kind: given.append(data) or real(data, name, kind))
    image = decode_image(bomb, "bomb.png")
    assert image.shape == (4, 4, 3) and (image == 0).all()
    (seen,) = given
    assert all(kind not in seen for kind in (b"zTXt", b"tEXt", b"iTXt")) and seen.endswith(b"IEND\xaeB`\x82")
    assert len(seen) < 200 and png_texts(bomb)["bumpkit:normals"]
    plain = images.encode_png(np.zeros((4, 4, 3), np.uint8))
    given.clear()
    decode_image(plain, "plain.png")
    assert len(given) == 1 and given[0] is plain  # a file without text chunks is passed as it is, not copied


def test_verify_decodes_a_glbs_normal_texture_through_the_one_decoder(tmp_path):
    # verify read the embedded normal texture with imagecodecs.imread: no header check, no limit
    from hostile_gltf import base_gltf, glb

    from bumpkit.io.meshio import load_mesh
    from bumpkit.verify.sources import mesh_normal_texture

    gltf, blob = base_gltf()
    bomb = bomb_png(20000, 20000)
    gltf["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(bomb)})
    blob += bomb + b"\0" * (-len(bomb) % 4)
    gltf["buffers"][0]["byteLength"] = len(blob)
    gltf["images"].append({"bufferView": len(gltf["bufferViews"]) - 1, "mimeType": "image/png"})
    gltf["textures"].append({"source": 1})
    gltf["materials"][0]["normalTexture"] = {"index": 1}
    (tmp_path / "m.glb").write_bytes(glb(gltf, blob))
    with pixel_limit(1_000_000):
        mesh = load_mesh(tmp_path / "m.glb")
        with pytest.raises(InputError, match="20000x20000 = 400000000 pixels, over the limit of 1000000"):
            mesh_normal_texture(mesh)


DECODERS = {("imagecodecs", "imread"), ("Image", "open"), ("OpenEXR", "File"), ("cv2", "imread"),
            ("imageio", "imread"), ("iio", "imread")}


def test_no_image_is_decoded_outside_the_one_decoder():
    # every decode call of the package is in bumpkit/io/images.py (decode_image and its helpers)
    import ast

    import bumpkit

    package = Path(bumpkit.__file__).parent
    found = []
    for path in sorted(package.rglob("*.py")):
        if path == package / "io" / "images.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
                owner = node.func.value.id if isinstance(node.func.value, ast.Name) else ""
                name = node.func.attr
                if (owner, name) in DECODERS or (owner == "imagecodecs" and name.endswith("_decode")):
                    found.append(f"{path.relative_to(package)}:{node.lineno}: {owner}.{name}")
    assert not found, found


def test_exr_channels_count_into_the_pixel_limit_and_the_message_is_short(tmp_path):
    import OpenEXR

    channels = {f"c{k:03d}": np.zeros((16, 16), np.float32) for k in range(40)}
    path = tmp_path / "many.exr"
    OpenEXR.File({"type": OpenEXR.scanlineimage}, channels).write(str(path))
    # 40 channels of 256 pixels decode like ten 4-channel images: 2560 counted
    with pytest.raises(InputError, match=r"16x16 with 40 channels \(a pixel per 4\) = 2560 pixels, "
                                         "over the limit of 2559"):
        read_image(path, max_pixels=2559)
    with pytest.raises(InputError) as caught:
        read_image(path, max_pixels=2560)
    message = str(caught.value)
    assert "EXR has channels c000, c001" in message and "and 32 more" in message and "c039" not in message


def _bad_adler_png() -> bytes:
    """A small PNG whose zlib stream fails its Adler-32 check (chunk CRCs right)."""
    from bumpkit.io.images import encode_png

    png = bytearray(encode_png(np.arange(64 * 3, dtype=np.uint8).reshape(8, 8, 3)))
    i = png.index(b"IDAT")
    length = struct.unpack(">I", png[i - 4:i])[0]
    png[i + 4 + length - 1] ^= 0xFF
    png[i + 4 + length:i + 8 + length] = struct.pack(">I", zlib.crc32(bytes(png[i:i + 4 + length])))
    return bytes(png)


BAD_PNG_LOOP = r"""
import sys
from bumpkit.errors import InputError
from bumpkit.io.images import decode_image
data = bytes.fromhex(sys.argv[1])
before = sys.getrefcount(None)
for _ in range(20000):
    try:
        decode_image(data, "bad.png")
    except InputError as exc:
        assert "incorrect data check" in str(exc), exc
    else:
        raise AssertionError("decoded")
print(before - sys.getrefcount(None))
"""


def test_twenty_thousand_failed_png_decodes_in_one_process():
    # imagecodecs 2026.3.6 dropped a reference to None per failed png_decode: ~9,700 of them
    # freed None and aborted the interpreter (exit 134)
    proc = subprocess.run([sys.executable, "-c", BAD_PNG_LOOP, _bad_adler_png().hex()], capture_output=True,
                          text=True, timeout=TIMEOUT * 2, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert abs(int(proc.stdout.strip())) < 100  # references to None neither lost nor piled up
