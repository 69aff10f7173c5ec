"""`bumpkit normals` and `bumpkit height`: outputs, options, and every bad-input case.

Each bad input must give exit status 1, exactly one stderr line starting
"bumpkit: error:" that names the file, no traceback, and no output file.
"""

import struct
import subprocess
import sys
import zlib

import imagecodecs
import numpy as np
import pytest

from bumpkit.maps import normalmap
from bumpkit.cli import main
from bumpkit.io.images import read_image, write_image
from bumpkit.maps.normalmap import decode_normals, height_to_normal_map


def field(shape=(40, 48), seed=0):
    from scipy import ndimage

    h = ndimage.gaussian_filter(np.random.default_rng(seed).standard_normal(shape), 3, mode="wrap")
    return (h - h.min()) / np.ptp(h)


@pytest.fixture
def height16(tmp_path):
    path = tmp_path / "height.png"
    write_image(path, np.round(field() * 65535).astype(np.uint16))
    return path


def run(capsys, *argv):
    status = main(list(map(str, argv)))
    captured = capsys.readouterr()
    return status, captured.err


def files(folder):
    return sorted(p.name for p in folder.iterdir())


# --------------------------------------------------------------------------- outputs

def test_default_output_name_and_content(tmp_path, height16, capsys):
    status, err = run(capsys, "normals", height16, "--height-range", 20)
    assert status == 0
    out = tmp_path / "height_normal.png"
    assert files(tmp_path) == ["height.png", "height_normal.png"]
    got = read_image(out)
    assert got.dtype == np.uint8 and got.shape == (40, 48, 3)
    assert np.array_equal(got, height_to_normal_map(read_image(height16), height_range=20.0))
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{height16} -> {out}: 48x40 16-bit gray -> 8-bit RGB")


def test_every_option_reaches_the_library(tmp_path, capsys):
    rgba = np.round(np.stack([field(seed=s) for s in range(4)], -1) * 255).astype(np.uint8)
    src = write_image(tmp_path / "paint.png", rgba)
    status, _ = run(capsys, "normals", src, "-o", tmp_path / "n.png", "--kernel", "scharr", "--height-range", 3,
                    "--texture-size", 24, "--strength", 2, "--edge", "reflect", "--convention", "directx",
                    "--channel", "b", "--invert", "--blur", 0.8, "--bits", 16, "--alpha", "height")
    assert status == 0
    expect = height_to_normal_map(rgba[..., 2], bits=16, alpha=True, kernel="scharr", height_range=3.0,
                                  texture_size=24.0, strength=2.0, edge="reflect", convention="directx",
                                  invert=True, blur=0.8)
    assert np.array_equal(read_image(tmp_path / "n.png"), expect)


def test_luma_and_texel_size(tmp_path, capsys):
    rgb = np.round(np.stack([field(seed=s) for s in range(3)], -1) * 65535).astype(np.uint16)
    src = write_image(tmp_path / "rgb.png", rgb)
    assert run(capsys, "normals", src, "--texel-size", 0.5)[0] == 0
    luma = rgb.astype(np.float64) @ np.array([0.299, 0.587, 0.114]) / 65535
    assert np.abs(read_image(tmp_path / "rgb_normal.png").astype(int)
                  - height_to_normal_map(luma, texel_size=0.5)).max() <= 1


def test_float_exr_output_and_input(tmp_path, capsys):
    src = write_image(tmp_path / "h.exr", field().astype(np.float32))
    assert run(capsys, "normals", src, "--bits", 32, "--height-range", 10)[0] == 0
    out = read_image(tmp_path / "h_normal.exr")
    assert out.dtype == np.float32 and out.shape == (40, 48, 3)
    n = normalmap.height_to_normal(field().astype(np.float32), height_range=10.0)
    assert np.abs(decode_normals(out) - n).max() < 1e-6


def test_tiff_output_by_name(tmp_path, height16, capsys):
    assert run(capsys, "normals", height16, "--bits", 16, "-o", tmp_path / "n.tif")[0] == 0
    assert np.array_equal(read_image(tmp_path / "n.tif"), height_to_normal_map(read_image(height16), bits=16))


def test_float_tiff_height(tmp_path, capsys):
    h = (field() * 0.25 - 0.1).astype(np.float32)  # world units, any range
    src = write_image(tmp_path / "h.tif", h)
    assert run(capsys, "normals", src, "--bits", 16)[0] == 0
    assert np.array_equal(read_image(tmp_path / "h_normal.png"), height_to_normal_map(h, bits=16))


def test_several_inputs_into_a_directory_one_line_each(tmp_path, capsys):
    outdir = tmp_path / "out"
    outdir.mkdir()
    srcs = [write_image(tmp_path / f"h{i}.png", np.round(field(seed=i) * 255).astype(np.uint8)) for i in range(3)]
    status, err = run(capsys, "normals", *srcs, "-o", outdir)
    assert status == 0
    assert files(outdir) == ["h0_normal.png", "h1_normal.png", "h2_normal.png"]
    assert len(err.strip().splitlines()) == 3


def test_several_inputs_with_one_bad_keep_going_and_fail(tmp_path, capsys):
    good = write_image(tmp_path / "good.png", np.zeros((4, 4), np.uint8))
    status, err = run(capsys, "normals", tmp_path / "missing.png", good)
    assert status == 1
    assert (tmp_path / "good_normal.png").exists() and not (tmp_path / "missing_normal.png").exists()
    errors = [line for line in err.splitlines() if line.startswith("bumpkit: error:")]
    assert len(errors) == 1 and "missing.png: no such file" in errors[0]


def test_constant_and_one_pixel_images(tmp_path, capsys):
    for shape in [(1, 1), (9, 5)]:
        src = write_image(tmp_path / f"c{shape[0]}.png", np.full(shape, 200, np.uint16))
        assert run(capsys, "normals", src, "--height-range", 100, "--kernel", "spectral")[0] == 0
        out = read_image(tmp_path / f"c{shape[0]}_normal.png")
        assert out.shape == shape + (3,) and np.all(out == [128, 128, 255])


def test_prefilter_calls_the_filters(tmp_path, capsys):
    from bumpkit.maps.filters import apply_filters

    h = field()
    src = write_image(tmp_path / "h.png", np.round(h * 65535).astype(np.uint16))
    assert run(capsys, "normals", src, "--prefilter", "blur,dilate", "--height-range", 20)[0] == 0
    h01 = read_image(src).astype(np.float32) / 65535
    expect = height_to_normal_map(apply_filters(h01, ["blur", "dilate"], edge="wrap"), height_range=20.0)
    assert np.array_equal(read_image(tmp_path / "h_normal.png"), expect)
    assert run(capsys, "normals", src, "--prefilter", "erode", "--edge", "reflect", "-o", tmp_path / "r.png")[0] == 0
    expect = height_to_normal_map(apply_filters(h01, ["erode"], edge="reflect"), edge="reflect")
    assert np.array_equal(read_image(tmp_path / "r.png"), expect)
    with pytest.raises(SystemExit):
        main(["normals", str(src), "--prefilter", "sharpen"])
    assert "choose from blur, dilate, erode" in capsys.readouterr().err


def test_spectral_on_8bit_prints_a_warning(tmp_path, capsys):
    src = write_image(tmp_path / "h8.png", np.round(field() * 255).astype(np.uint8))
    status, err = run(capsys, "normals", src, "--kernel", "spectral")
    assert status == 0 and f"bumpkit: warning: {src}: 8-bit height with the spectral kernel" in err


def test_height_command_round_trip(tmp_path, height16, capsys):
    assert run(capsys, "normals", height16, "--height-range", 15, "--bits", 16)[0] == 0
    status, err = run(capsys, "height", tmp_path / "height_normal.png")
    assert status == 0
    back = read_image(tmp_path / "height_height.png")  # height_normal.png -> height_height.png
    assert back.dtype == np.uint16 and back.min() == 0 and back.max() == 65535
    truth = read_image(height16).astype(np.float64)
    assert np.corrcoef(back.ravel(), truth.ravel())[0, 1] > 0.9999
    span = float(err.split("--height-range ")[1].split(")")[0])
    assert span == pytest.approx(15.0 * np.ptp(truth) / 65535, rel=2e-3)
    # 32-bit: texel units
    assert run(capsys, "height", tmp_path / "height_normal.png", "--bits", 32, "-o", tmp_path / "h.exr")[0] == 0
    assert np.ptp(read_image(tmp_path / "h.exr")) == pytest.approx(span, rel=1e-4)


def _help_entries(capsys, command):
    """{option: its help text} from `bumpkit COMMAND --help`."""
    import re

    with pytest.raises(SystemExit):
        main([command, "--help"])
    out = capsys.readouterr().out
    options = out.split("options:")[1]
    entries = {}
    for block in re.split(r"\n(?=  -)", options):
        block = " ".join(block.split())
        names = re.findall(r"(?:^|, )(--?[\w-]+)", block)
        if names:
            entries[names[-1]] = block
    return entries


def test_help_lists_every_option_with_its_default(capsys):
    entries = _help_entries(capsys, "normals")
    assert set(entries) == {"--help", "--output", "--kernel", "--height-range", "--texel-size", "--texture-size",
                            "--strength", "--edge", "--convention", "--channel", "--invert", "--blur",
                            "--prefilter", "--bits", "--alpha", "--max-pixels", "--force", "--verbose",
                            "--normalize", "--strict"}
    for option, text in entries.items():
        assert option == "--help" or "default" in text, text
    assert "(default: central)" in entries["--kernel"] and "(default: 1.0)" in entries["--height-range"]
    assert "(default: wrap)" in entries["--edge"] and "(default: opengl)" in entries["--convention"]
    assert "(default: 8)" in entries["--bits"] and f"(default: {16384 * 16384})" in entries["--max-pixels"]
    entries = _help_entries(capsys, "height")
    assert set(entries) == {"--help", "--output", "--convention", "--method", "--kernel", "--bits",
                            "--max-pixels", "--force", "--verbose"}
    for option, text in entries.items():
        assert option == "--help" or "default" in text, text
    assert "(default: fft)" in entries["--method"] and "(default: 16)" in entries["--bits"]


# --------------------------------------------------------------------------- bad input

def huge_png(path, width=100_000, height=100_000):
    ihdr = struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0)
    idat = zlib.compress(b"\0" * 64)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + b"IHDR" + ihdr
                     + struct.pack(">I", zlib.crc32(b"IHDR" + ihdr)) + struct.pack(">I", len(idat))
                     + b"IDAT" + idat + struct.pack(">I", zlib.crc32(b"IDAT" + idat)))
    return path


def make_bad(kind, tmp_path):
    """(argv, the name the error must mention) for each bad-input case."""
    good = np.round(field() * 65535).astype(np.uint16)
    if kind == "missing":
        return ["normals", tmp_path / "nope.png"], "nope.png: no such file"
    if kind == "directory":
        (tmp_path / "adir").mkdir()
        return ["normals", tmp_path / "adir"], "adir: is a directory"
    if kind == "non-image":
        (tmp_path / "readme.png").write_text("hello")
        return ["normals", tmp_path / "readme.png"], "readme.png: not an image"
    if kind == "zero-byte":
        (tmp_path / "empty.png").write_bytes(b"")
        return ["normals", tmp_path / "empty.png"], "empty.png: empty file"
    if kind == "truncated":
        data = imagecodecs.png_encode(good)
        (tmp_path / "cut.png").write_bytes(data[: len(data) // 2])
        return ["normals", tmp_path / "cut.png"], "cut.png: truncated or corrupt PNG"
    if kind == "nan-exr":
        a = field().astype(np.float32)
        a[5, 5] = np.nan
        import OpenEXR
        OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage},
                     {"Y": a}).write(str(tmp_path / "nan.exr"))
        return ["normals", tmp_path / "nan.exr"], "nan.exr: float image contains 1 NaN or Inf"
    if kind == "inf-tiff":
        a = field().astype(np.float32)
        a[0, 0] = np.inf
        (tmp_path / "inf.tif").write_bytes(imagecodecs.tiff_encode(a))
        return ["normals", tmp_path / "inf.tif"], "inf.tif: float image contains 1 NaN or Inf"
    if kind == "over-limit":
        huge_png(tmp_path / "huge.png")
        return ["normals", tmp_path / "huge.png"], "huge.png: image is 100000x100000"
    if kind == "over-lowered-limit":
        write_image(tmp_path / "h.png", good)
        return ["normals", tmp_path / "h.png", "--max-pixels", 1000], "h.png: image is 48x40 = 1920 pixels"
    if kind == "output-is-input":
        write_image(tmp_path / "h.png", good)
        return (["normals", tmp_path / "h.png", "-o", tmp_path / "h.png", "-f"],
                "h.png: output would overwrite the input")
    if kind == "output-exists":
        write_image(tmp_path / "h.png", good)
        (tmp_path / "h_normal.png").write_bytes(b"precious")
        return ["normals", tmp_path / "h.png"], "h_normal.png: output exists; use --force"
    if kind == "missing-output-dir":
        write_image(tmp_path / "h.png", good)
        return ["normals", tmp_path / "h.png", "-o", tmp_path / "nodir" / "n.png"], "does not exist"
    if kind == "missing-output-dir-slash":
        write_image(tmp_path / "h.png", good)
        return ["normals", tmp_path / "h.png", "-o", f"{tmp_path / 'nodir'}/"], "nodir: output directory does not exist"
    if kind == "several-inputs-one-file":
        write_image(tmp_path / "h.png", good)
        write_image(tmp_path / "g.png", good)
        return (["normals", tmp_path / "h.png", tmp_path / "g.png", "-o", tmp_path / "n.png"],
                "n.png: with several inputs")
    if kind == "two-inputs-one-output":
        (tmp_path / "a").mkdir()
        (tmp_path / "out").mkdir()
        write_image(tmp_path / "h.png", good)
        write_image(tmp_path / "a" / "h.png", good)
        return (["normals", tmp_path / "h.png", tmp_path / "a" / "h.png", "-o", tmp_path / "out"],
                "h_normal.png: two inputs")
    if kind == "wrong-output-suffix":
        write_image(tmp_path / "h.png", good)
        return ["normals", tmp_path / "h.png", "-o", tmp_path / "n.exr"], "n.exr: this output is written as .png"
    if kind == "missing-channel":
        write_image(tmp_path / "rgb.png", np.zeros((4, 4, 3), np.uint8))
        return ["normals", tmp_path / "rgb.png", "--channel", "a"], "rgb.png: channel='a'"
    if kind == "spectral-clamp":
        write_image(tmp_path / "h.png", good)
        return (["normals", tmp_path / "h.png", "--kernel", "spectral", "--edge", "clamp"],
                "h.png: kernel='spectral' needs")
    if kind == "height-of-gray":
        write_image(tmp_path / "g.png", good)
        return ["height", tmp_path / "g.png"], "g.png: a normal map needs 3 or 4 channels"
    if kind == "height-missing":
        return ["height", tmp_path / "nope.png"], "nope.png: no such file"
    if kind == "height-truncated":
        data = imagecodecs.png_encode(np.zeros((32, 32, 3), np.uint8) + 128)
        (tmp_path / "n.png").write_bytes(data[:40])
        return ["height", tmp_path / "n.png"], "n.png: truncated or corrupt PNG"
    raise AssertionError(kind)


BAD = ["missing", "directory", "non-image", "zero-byte", "truncated", "nan-exr", "inf-tiff", "over-limit",
       "over-lowered-limit", "output-is-input", "output-exists", "missing-output-dir", "missing-output-dir-slash",
       "several-inputs-one-file", "two-inputs-one-output", "wrong-output-suffix", "missing-channel", "spectral-clamp",
       "height-of-gray",
       "height-missing", "height-truncated"]


@pytest.mark.parametrize("kind", BAD)
def test_bad_input_gives_one_line_error_and_no_output(kind, tmp_path, capsys):
    argv, needle = make_bad(kind, tmp_path)
    before = {str(p.relative_to(tmp_path)): p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    status, err = run(capsys, *argv)
    assert status == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("bumpkit: error:") and needle in lines[0]
    assert "Traceback" not in err
    after = {str(p.relative_to(tmp_path)): p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert after == before  # nothing written, nothing modified (inputs and existing outputs)


@pytest.mark.parametrize("argv", [["--texture-size", "1e-300"], ["--strength", "1e30"],
                                  ["--height-range", "-1e200", "--texel-size", "1e-200"]])
def test_overflowing_slope_scale_is_refused(argv, height16, tmp_path, capsys):
    # these once wrote NaN-encoded or zero normals (float32 overflow) with a 180-degree tilt
    status, err = run(capsys, "normals", height16, "-o", tmp_path / "n.png", *argv)
    assert status == 1 and not (tmp_path / "n.png").exists()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"bumpkit: error: {height16}: slope scale"), err
    assert run(capsys, "normals", height16, "-o", tmp_path / "n.png", "--strength", "1e15")[0] == 0


def test_existing_output_is_replaced_with_force(tmp_path, capsys):
    argv, _ = make_bad("output-exists", tmp_path)
    assert run(capsys, *argv, "--force")[0] == 0
    assert read_image(tmp_path / "h_normal.png").shape == (40, 48, 3)


def test_lowered_limit_can_be_raised_again(tmp_path, capsys):
    argv, _ = make_bad("over-lowered-limit", tmp_path)
    assert run(capsys, *argv[:-2], "--max-pixels", 1920)[0] == 0


@pytest.mark.parametrize("kind", ["truncated", "over-limit"])
def test_console_entry_point_reports_without_traceback(kind, tmp_path):
    argv, needle = make_bad(kind, tmp_path)
    proc = subprocess.run([sys.executable, "-m", "bumpkit", *map(str, argv)], capture_output=True, text=True)
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert lines == [line for line in lines if line.startswith("bumpkit: error:")]
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert not [name for name in files(tmp_path) if "_normal" in name or name.startswith(".")]


@pytest.mark.parametrize("argv", [["--height-range", "nan"], ["--texel-size", "0"],
                                  ["--texel-size", "1", "--texture-size", "2"],
                                  ["--blur", "-1"], ["--bits", "12"], ["--kernel", "sobel5"],
                                  ["--strength", "nan"], ["--max-pixels", "inf"], ["--max-pixels", "0"]])
def test_bad_option_values_are_usage_errors(argv, height16, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["normals", str(height16), *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    # the same "bumpkit: error:" line as every other error, naming the option
    assert err.startswith("bumpkit: error: argument --") and argv[0] in err, err
