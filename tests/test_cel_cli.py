"""bumpkit render with the course flags: cel levels, outlines, procedural, post, and bad flags."""

import subprocess
import sys

import numpy as np
import pytest

from bumpkit.io.images import read_image
from bumpkit.mesh.meshgen import uv_sphere


@pytest.fixture(scope="module")
def sphere_obj(tmp_path_factory):
    pos, nrm, uv, tri = uv_sphere(24, 48)
    lines = [f"v {x} {y} {z}" for x, y, z in pos] + [f"vt {u} {v}" for u, v in uv]
    lines += [f"vn {x} {y} {z}" for x, y, z in nrm]
    lines += [f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}" for a, b, c in tri + 1]
    path = tmp_path_factory.mktemp("mesh") / "sphere.obj"
    path.write_text("\n".join(lines) + "\n")
    return path


def render(sphere_obj, out, *flags):
    res = subprocess.run([sys.executable, "-m", "bumpkit", "render", str(sphere_obj), "--size", "96",
                          "--msaa", "0", "--view", "front", "-o", str(out), *flags],
                         capture_output=True, text=True)
    return res


def test_cel_bands_in_the_png(sphere_obj, tmp_path):
    from bumpkit.maps.colour import linear_to_srgb

    from bumpkit.io.images import write_image

    out = tmp_path / "cel.png"
    white = tmp_path / "white.png"  # an explicit base map, so the base colour is exactly the factor
    write_image(white, np.full((2, 2, 3), 255, np.uint8))
    res = render(sphere_obj, out, "--shading", "cel", "--bands", "3", "--ambient", "0.1",
                 "--light", "1,0.5,0.6", "--base", str(white), "--base-color", "0.8,0.8,0.8")
    assert res.returncode == 0, res.stderr
    img = read_image(out)
    rgb = img[img[..., 3] == 255][:, :3].astype(int)
    base = 0.8
    levels = np.rint(linear_to_srgb(base * (0.1 + np.array([0.0, 0.5, 1.0]))) * 255).astype(int)
    d = np.abs(rgb[:, :1] - levels[None]).min(axis=1)
    assert d.max() <= 1
    assert len(np.unique(rgb[:, 0])) == 3


def test_outline_procedural_and_post(sphere_obj, tmp_path):
    res = render(sphere_obj, tmp_path / "a.png", "--shading", "cel", "--outline", "culling",
                 "--outline-width", "3", "--procedural", "star")
    assert res.returncode == 0, res.stderr
    a = read_image(tmp_path / "a.png")
    assert ((a[..., 3] == 255) & (a[..., :3].max(axis=2) == 0)).sum() > 100   # a black ring
    res = render(sphere_obj, tmp_path / "b.png", "--procedural", "beachball", "--post", "gray")
    assert res.returncode == 0, res.stderr
    b = read_image(tmp_path / "b.png")
    on = b[..., 3] > 0
    assert (np.abs(b[on][:, 0].astype(int) - b[on][:, 2]) <= 1).all()         # gray: R = G = B
    res = render(sphere_obj, tmp_path / "c.png", "--outline", "sobel", "--outline-threshold", "0.3")
    assert res.returncode == 0, res.stderr
    res = render(sphere_obj, tmp_path / "d.png", "--shading", "cel", "--procedural", "checker",
                 "--procedural-center", "--ramp", "classic")
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize("flags, message", [
    (["--bands", "3"], "--shading cel"),
    (["--post", "median"], "unknown filter op 'median'"),
    (["--shading", "cel", "--ramp", "missing_ramp.png"], "missing_ramp.png"),
    (["--shading", "cel", "--ramp", "classic", "--bands", "4"], "--ramp bands"),
    (["--procedural-center"], "--procedural PATTERN"),
])
def test_bad_course_flags(sphere_obj, tmp_path, flags, message):
    out = tmp_path / "x.png"
    res = render(sphere_obj, out, *flags)
    assert res.returncode != 0
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bumpkit: error:") and message in lines[0], res.stderr
    assert not out.exists()


@pytest.mark.parametrize("flags", [["--outline", "wobbly"], ["--outline-width", "-1"], ["--bands", "0"],
                                   ["--procedural", "plaid"]])
def test_bad_flag_values_are_usage_errors(sphere_obj, tmp_path, flags):
    out = tmp_path / "x.png"
    res = render(sphere_obj, out, *flags)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    assert res.stderr.startswith("bumpkit: error: argument --")
    assert not out.exists()


def test_outline_width_is_refused_before_the_mesh_is_read(fixtures_dir, tmp_path, capsys):
    # Spot has no normals: reading it prints a notice, which used to come before this error
    from bumpkit.cli import main

    out = tmp_path / "x.png"
    status = main(["render", str(fixtures_dir / "meshes/spot_triangulated.obj"), "--size", "32", "-o", str(out),
                   "--outline", "culling", "--outline-width", "1e9"])
    err = capsys.readouterr().err
    assert status == 1 and err.count("\n") == 1, err
    assert err.startswith("bumpkit: error: outline width 1000000000.0: must be in (0, 64] pixels")
    assert not out.exists()
