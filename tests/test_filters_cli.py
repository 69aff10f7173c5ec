"""bumpkit filter / bumpkit bake on the command line: outputs, defaults, and bad input."""

import subprocess
import sys

import numpy as np
import pytest

from bumpkit.bake import pattern_atlas as bake
from bumpkit.cli import main
from bumpkit.maps.filters import apply_filters
from bumpkit.io.images import read_image, write_image


@pytest.fixture
def rgb8(tmp_path):
    img = np.random.default_rng(1).integers(0, 256, (12, 10, 3), dtype=np.uint8)
    path = tmp_path / "in.png"
    write_image(path, img)
    return path, img


def test_filter_writes_what_the_library_computes(rgb8, tmp_path, capsys):
    path, img = rgb8
    out = tmp_path / "out.png"
    assert main(["filter", str(path), "--op", "blur,sobel,sepia", "--iterations", "2", "--edge", "clamp",
                 "-o", str(out)]) == 0
    np.testing.assert_array_equal(read_image(out), apply_filters(img, "blur,sobel,sepia", iterations=2,
                                                                 edge="clamp"))
    assert "wrote" in capsys.readouterr().err


def test_filter_16bit_and_float(tmp_path):
    h16 = (np.arange(64, dtype=np.uint16).reshape(8, 8) * 1000)
    write_image(tmp_path / "h.png", h16)
    assert main(["filter", str(tmp_path / "h.png"), "--op", "dilate", "-o", str(tmp_path / "d.png")]) == 0
    got = read_image(tmp_path / "d.png")
    assert got.dtype == np.uint16
    np.testing.assert_array_equal(got, apply_filters(h16, "dilate"))
    hf = np.linspace(-2, 3, 36, dtype=np.float32).reshape(6, 6)
    write_image(tmp_path / "h.exr", hf)
    assert main(["filter", str(tmp_path / "h.exr"), "--op", "laplacian", "-o", str(tmp_path / "l.exr")]) == 0
    np.testing.assert_allclose(read_image(tmp_path / "l.exr"), apply_filters(hf, "laplacian"), atol=1e-6)


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "bumpkit", *args], capture_output=True, text=True)


@pytest.mark.parametrize("make_args, message", [
    (lambda d, p: ["filter", str(p), "--op", "median", "-o", str(d / "o.png")], "unknown filter op 'median'"),
    (lambda d, p: ["filter", str(d / "missing.png"), "--op", "blur", "-o", str(d / "o.png")], "missing.png"),
    (lambda d, p: ["filter", str(d / "bad.png"), "--op", "blur", "-o", str(d / "o.png")], "bad.png"),
    (lambda d, p: ["filter", str(p), "--op", "blur", "-o", str(p)], "input"),
    (lambda d, p: ["filter", str(p), "--op", "blur", "-o", str(d / "o.exr")], "o.exr"),
    (lambda d, p: ["bake", str(d / "missing.obj"), "-o", str(d / "o.png")], "missing.obj"),
    (lambda d, p: ["bake", str(d / "nouv.obj"), "-o", str(d / "o.png")], "--glb"),
    (lambda d, p: ["bake", str(d / "nouv.obj"), "-o", str(d / "o.jpg")], ".png"),
])
def test_bad_input_one_error_line_no_output(rgb8, tmp_path, make_args, message):
    path, _ = rgb8
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 20)   # truncated PNG
    (tmp_path / "nouv.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    src = path.read_bytes()
    res = run_cli(*make_args(tmp_path, path))
    assert res.returncode != 0
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bumpkit: error:") and message in lines[0], res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before     # nothing written, no temp file left
    assert path.read_bytes() == src                                  # input untouched


def test_existing_output_needs_force(rgb8, tmp_path):
    path, img = rgb8
    out = tmp_path / "o.png"
    out.write_bytes(b"keep")
    res = run_cli("filter", str(path), "--op", "gray", "-o", str(out))
    assert res.returncode == 1 and "--force" in res.stderr and out.read_bytes() == b"keep"
    assert main(["filter", str(path), "--op", "gray", "-o", str(out), "-f"]) == 0
    np.testing.assert_array_equal(read_image(out), apply_filters(img, "gray"))


def test_bake_cli_writes_the_library_bake(tmp_path):
    from bumpkit.mesh.meshgen import uv_sphere

    pos, nrm, uv, tri = uv_sphere(8, 16)
    lines = [f"v {x} {y} {z}" for x, y, z in pos] + [f"vt {u} {v}" for u, v in uv]
    lines += [f"f {a + 1}/{a + 1} {b + 1}/{b + 1} {c + 1}/{c + 1}" for a, b, c in tri]
    obj = tmp_path / "s.obj"
    obj.write_text("\n".join(lines) + "\n")
    out = tmp_path / "s.png"
    res = run_cli("bake", str(obj), "--pattern", "beachball", "--size", "64", "-o", str(out))
    assert res.returncode == 0, res.stderr
    img = read_image(out)
    assert img.shape == (64, 64, 3)
    ref = bake.bake_pattern(pos, uv, tri, "beachball", size=64)
    assert np.abs(img.astype(int) - ref.image.astype(int)).max() <= 1


def test_bake_glb_carries_the_texture(tmp_path):
    from gltf_validator import assert_valid

    from bumpkit.mesh.meshgen import uv_sphere
    from bumpkit.io.meshio import load_mesh
    from bumpkit.render.gltfmaterial import material_for_primitive

    pos, nrm, uv, tri = uv_sphere(8, 16)
    lines = [f"v {x} {y} {z}" for x, y, z in pos] + [f"vt {u} {v}" for u, v in uv]
    lines += [f"vn {x} {y} {z}" for x, y, z in nrm]
    lines += [f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}" for a, b, c in tri + 1]
    obj = tmp_path / "s.obj"
    obj.write_text("\n".join(lines) + "\n")
    png, glb = tmp_path / "s.png", tmp_path / "s.glb"
    res = run_cli("bake", str(obj), "--pattern", "star", "--size", "64", "-o", str(png), "--glb", str(glb))
    assert res.returncode == 0, res.stderr
    assert_valid(glb)                                   # Khronos validator: 0 errors, 0 warnings
    mesh = load_mesh(glb)
    material = material_for_primitive(mesh, mesh.primitives[0], where=str(glb))
    np.testing.assert_array_equal(material.base_map[..., :3], read_image(png))
    # --glb next to a bad -o suffix or the same name fails before any work
    res = run_cli("bake", str(obj), "-o", str(tmp_path / "t.png"), "--glb", str(tmp_path / "t.obj"))
    assert res.returncode == 1 and "--glb" in res.stderr and not (tmp_path / "t.png").exists()


def test_bake_glb_unwraps_a_mesh_without_uvs(tmp_path, fixtures_dir):
    from gltf_validator import assert_valid

    from bumpkit.io.meshio import load_mesh

    png, glb = tmp_path / "cow.png", tmp_path / "cow.glb"
    res = run_cli("bake", str(fixtures_dir / "meshes" / "cow_no_uv.obj"), "--pattern", "checker",
                  "--size", "512", "-o", str(png), "--glb", str(glb))
    assert res.returncode == 0, res.stderr
    assert "unwrapped" in res.stderr
    assert_valid(glb)
    prim = load_mesh(glb).primitives[0]
    assert prim.uvs is not None and prim.uvs.min() >= 0 and prim.uvs.max() <= 1
    # the texture at each vertex's new UV is the pattern at its position, away from pattern edges
    from test_bake import stable

    from bumpkit.bake.pattern_atlas import sample_bilinear
    from bumpkit.maps.patterns import evaluate

    diagonal = np.linalg.norm(prim.positions.max(axis=0) - prim.positions.min(axis=0))
    keep = stable("checker", prim.positions, 0.02 * diagonal)
    assert keep.sum() > 300
    got = sample_bilinear(read_image(png), prim.uvs[keep]) / 255
    assert np.abs(got - evaluate("checker", prim.positions[keep])).max() <= 2 / 255
