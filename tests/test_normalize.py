"""Strength normalisation: a chosen percentile of the slopes maps to a chosen tilt.

Ground truth: h = A sin(2 pi x / L) sampled at integer x. The central kernel's derivative
of it is exactly A sin(2 pi / L) cos(2 pi x / L), and the p-th percentile of |cos| over a
full period is cos(pi / 2 (1 - p / 100)) (|cos| of a uniform phase has the CDF
1 - 2 arccos(c) / pi), so the strength that tilts that slope by D degrees is known in
closed form.
"""

import re

import numpy as np
import pytest

from bumpkit.cli import main
from bumpkit.errors import InputError
from bumpkit.io.images import read_image, write_image
from bumpkit.maps.normalmap import decode_normals, height_to_normal, normalizing_strength

L, A = 2048, 0.3


def sine_height(rows=8):
    x = np.arange(L, dtype=np.float64)
    return np.tile(A * np.sin(2 * np.pi * x / L), (rows, 1)).astype(np.float64)


def analytic_strength(p, tilt_deg, slope_scale=1.0):
    c_p = np.cos(np.pi / 2 * (1 - p / 100))
    return np.tan(np.radians(tilt_deg)) / (slope_scale * A * np.sin(2 * np.pi / L) * c_p)


@pytest.mark.parametrize("p, tilt", [(50, 10), (95, 30), (99, 25), (80, 60)])
def test_strength_matches_the_analytic_one(p, tilt):
    k = normalizing_strength(sine_height(), percentile=p, tilt_deg=tilt)
    np.testing.assert_allclose(k, analytic_strength(p, tilt), rtol=2e-3)
    # and it does what it says: the p-th percentile of the map's tilts is `tilt` degrees
    n = height_to_normal(sine_height(), strength=k)
    tilts = np.degrees(np.arccos(np.clip(n[..., 2].astype(np.float64), -1, 1)))
    assert abs(np.percentile(tilts, p) - tilt) < 0.01


def test_strength_compensates_the_physical_scale():
    # the same map whatever the units: strength x height_range / texel_size is what is fixed
    h = sine_height()
    k1 = normalizing_strength(h, percentile=95, tilt_deg=30)
    k2 = normalizing_strength(h, percentile=95, tilt_deg=30, height_range=0.02, texture_size=3.0)
    np.testing.assert_allclose(k2 * 0.02 / (3.0 / L), k1, rtol=1e-9)
    np.testing.assert_allclose(height_to_normal(h, strength=k1),
                               height_to_normal(h, strength=k2, height_range=0.02, texture_size=3.0),
                               atol=1e-6)


def test_integer_heights_use_their_unit_range():
    h16 = np.round((sine_height() / A * 0.5 + 0.5) * 65535).astype(np.uint16)
    k16 = normalizing_strength(h16, percentile=95, tilt_deg=30)
    # h16 / 65535 = 0.5 + 0.5 sin: amplitude 0.5 instead of A
    np.testing.assert_allclose(k16, analytic_strength(95, 30) * A / 0.5, rtol=5e-3)


@pytest.mark.parametrize("kwargs", [dict(percentile=0), dict(percentile=101), dict(tilt_deg=0),
                                    dict(tilt_deg=90)])
def test_out_of_range_requests_are_refused(kwargs):
    with pytest.raises(InputError):
        normalizing_strength(sine_height(), **kwargs)


def test_flat_height_cannot_be_normalised():
    h = np.zeros((16, 16), np.float32)
    h[3, 3] = 1.0  # one bump: flat at the 50th percentile
    with pytest.raises(InputError, match="flat at the 50th percentile"):
        normalizing_strength(h, percentile=50)
    assert normalizing_strength(h, percentile=100) > 0


@pytest.mark.parametrize("kwargs", [dict(strength=0.0), dict(height_range=0.0)])
def test_zero_strength_or_range_is_refused(kwargs):
    with pytest.raises(InputError, match="flat map"):
        height_to_normal(sine_height(), **kwargs)


def test_cli_prints_the_strength_and_the_map_honours_it(tmp_path, capsys):
    h16 = np.round((sine_height(16) / A * 0.5 + 0.5) * 65535).astype(np.uint16)
    write_image(tmp_path / "h.png", h16)
    out = tmp_path / "n.png"
    assert main(["normals", str(tmp_path / "h.png"), "-o", str(out), "--bits", "16",
                 "--normalize", "95,30"]) == 0
    line = capsys.readouterr().err
    k = float(re.search(r"strength ([0-9.e+-]+) \(95th-percentile slope tilts 30 deg\)", line).group(1))
    np.testing.assert_allclose(k, analytic_strength(95, 30) * A / 0.5, rtol=5e-3)
    tilts = np.degrees(np.arccos(np.clip(decode_normals(read_image(out))[..., 2], -1, 1)))
    assert abs(np.percentile(tilts, 95) - 30) < 0.3  # 16-bit heights and normals
    # the bare flag is the documented default, 99th percentile -> 25 degrees
    assert main(["normals", str(tmp_path / "h.png"), "-o", str(tmp_path / "d.png"), "--normalize"]) == 0
    assert "(99th-percentile slope tilts 25 deg)" in capsys.readouterr().err


def test_cli_flat_input_is_an_input_error_naming_the_file(tmp_path, capsys):
    write_image(tmp_path / "flat.png", np.full((8, 8), 100, np.uint8))
    assert main(["normals", str(tmp_path / "flat.png"), "--normalize"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"bumpkit: error: {tmp_path / 'flat.png'}: the height is flat"), err
    assert not (tmp_path / "flat_normal.png").exists()


@pytest.mark.parametrize("argv, option", [
    (["--strength", "0"], "--strength"),
    (["--height-range", "0"], "--height-range"),
    (["--normalize", "--strength", "2"], "--strength"),
    (["--normalize", "95"], "--normalize"),
    (["--normalize", "95,90"], "--normalize"),
])
def test_cli_usage_errors(argv, option, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["normals", "h.png", *argv])
    assert exc.value.code == 2
    assert capsys.readouterr().err.startswith(f"bumpkit: error: argument {option}: ")


def test_cli_records_the_chosen_strength_for_verify(tmp_path, capsys):
    """The PNG's bumpkit:normals record holds the strength --normalize chose, not the flag's absence."""
    from bumpkit.io.images import read_image_metadata
    from bumpkit.io.mapmeta import KEY, decode_record

    h16 = np.round((sine_height(16) / A * 0.5 + 0.5) * 65535).astype(np.uint16)
    write_image(tmp_path / "h.png", h16)
    out = tmp_path / "n.png"
    assert main(["normals", str(tmp_path / "h.png"), "-o", str(out), "--normalize", "95,30"]) == 0
    record = decode_record(read_image_metadata(out)[KEY])
    np.testing.assert_allclose(record["strength"], analytic_strength(95, 30) * A / 0.5, rtol=5e-3)
    assert main(["normals", str(tmp_path / "h.png"), "-o", str(tmp_path / "d.png")]) == 0
    assert decode_record(read_image_metadata(tmp_path / "d.png")[KEY])["strength"] == 1.0
