"""Render check of high-poly bakes (bumpkit.verify.bake_check): the low-poly shaded with its baked map
matches the high-poly's render, and the check fails for the three classic mistakes: a wrong
green convention, a flipped handedness w, and a map baked in another tangent basis."""

import json

import pytest

from bumpkit.bake.highpoly import BakeOptions, bake_maps
from bumpkit.cli import main
from bumpkit.io.obj import write_obj
from bumpkit.maps.normalmap import encode_normals
from bumpkit.mesh.model import MeshArrays
from bumpkit.verify.bake_check import MEAN_DEG, P95_DEG, verify_bake

from bake_fixtures import cross_cube, hard_cube, mirrored_sphere, noisy_spot_pair, spot_pair, subdivide_displace
from render_helpers_course import gl_context

SIZE = (192, 192)


def arrays(prim, tangents=None):
    return MeshArrays(prim.positions, prim.triangles, normals=prim.normals, uvs=prim.uvs,
                      tangents=prim.tangents if tangents is None else tangents)


def check(low_prim, image, high, **kw):
    ctx = gl_context()
    kw.setdefault("size", SIZE)
    result = verify_bake(arrays(low_prim, kw.pop("tangents", None)), image, MeshArrays(
        high.positions, high.triangles, normals=high.normals), n_views=4, ctx=ctx, **kw)
    assert ctx.error == "GL_NO_ERROR"
    assert all(v.judged for v in result.views)
    return result


@pytest.fixture(scope="module")
def cube():
    """A smoothed 12-triangle cube baked from its hard-edged copy: large tilts everywhere."""
    low, high = cross_cube(), hard_cube()
    synced = bake_maps(low, high, BakeOptions(maps=("normal",), size=384, samples=1))
    lengyel = bake_maps(low, high, BakeOptions(maps=("normal",), size=384, samples=1, tangents="lengyel"))
    return synced.low[0], encode_normals(synced.normal, 16), encode_normals(lengyel.normal, 16), high


def test_synced_cube_bake_shades_like_the_high_poly(cube):
    low, image, _, high = cube
    r = check(low, image, high)
    assert r.passed, r.report()
    assert all(v.mean <= MEAN_DEG and v.p95 <= P95_DEG for v in r.views)


def test_wrong_green_convention_fails(cube):
    low, image, _, high = cube
    r = check(low, image, high, convention="directx")
    assert not r.passed and r.pooled["mean_deg"] > 10


def test_flipped_handedness_fails(cube):
    low, image, _, high = cube
    flipped = low.tangents.copy()
    flipped[:, 3] *= -1
    r = check(low, image, high, tangents=flipped)
    assert not r.passed and r.pooled["mean_deg"] > 10


def test_lengyel_bake_shaded_with_mikktspace_fails(cube):
    """The unsynced workflow: baked in one tangent basis, shaded in another."""
    low, _, lengyel_image, high = cube
    r = check(low, lengyel_image, high)
    assert not r.passed, r.report()
    assert max(v.mean for v in r.views) > 1.5 * MEAN_DEG


def test_mirrored_sphere_bake_passes_and_a_flipped_w_fails():
    low = mirrored_sphere(24, 48)
    high = subdivide_displace(low, 4, amplitude=0.02)
    r = bake_maps(low, high, BakeOptions(maps=("normal",), size=384, samples=1))
    lp, image = r.low[0], encode_normals(r.normal, 16)
    assert (lp.tangents[:, 3] < 0).any() and (lp.tangents[:, 3] > 0).any()
    good = check(lp, image, high)
    assert good.passed, good.report()
    flipped = lp.tangents.copy()
    flipped[:, 3] *= -1
    assert not check(lp, image, high, tangents=flipped).passed


def test_real_mesh_baked_from_its_displaced_copy_passes():
    low, high = spot_pair()
    r = bake_maps(low, high, BakeOptions(maps=("normal",), size=512, samples=1))
    assert r.missed_texels == 0
    good = check(r.low[0], encode_normals(r.normal, 8), high)
    assert good.passed, good.report()
    assert not check(r.low[0], encode_normals(r.normal, 8), high, convention="directx").passed


@pytest.mark.parametrize("map_size, bits", [(256, 8), (512, 16)])
def test_bake_of_fine_noise_passes_at_every_map_size_and_a_wrong_green_fails(map_size, bits):
    """Issue 17: a correct bake of a noise-displaced high-poly failed (mean 1.3-1.8 deg, p95 4-5
    deg) because the check compared the high-poly where the view ray meets it (parallax) at
    every pixel (sub-texel detail). Read along the low-poly's normal rays and low-passed to one
    texel, the correct bake passes and the wrong green still fails by several degrees."""
    low, high = noisy_spot_pair()
    r = bake_maps(low, high, BakeOptions(maps=("normal",), size=map_size, samples=4))
    image = encode_normals(r.normal, bits)
    good = check(r.low[0], image, high, size=(256, 256))
    assert good.passed, good.report()
    assert max(v.mean for v in good.views) < 0.9 * MEAN_DEG
    bad = check(r.low[0], image, high, size=(256, 256), convention="directx")
    assert not bad.passed and min(v.mean for v in bad.views) > 2 * MEAN_DEG
    assert all(1.0 <= v.sigma_px < 4 for v in good.views)  # one texel, never below a pixel


def _run(argv, capsys):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def test_verify_cli_passes_the_bake_and_fails_a_wrong_convention(tmp_path, capsys):
    low_prim = mirrored_sphere()
    write_obj(tmp_path / "low.obj", [low_prim])
    write_obj(tmp_path / "high.obj", [subdivide_displace(low_prim, 6, amplitude=0.02)])
    low, high = tmp_path / "low.obj", tmp_path / "high.obj"
    out = tmp_path / "maps"
    glb = tmp_path / "low.glb"
    assert _run(["bake", low, "--high", high, "--size", 256, "--samples", 1, "--bits", 16, "-o", out,
                 "--glb", glb], capsys)[0] == 0
    rc, _, err = _run(["verify", glb, "--normal-map", out / "normal.png", "--high", high, "--views", 3,
                       "--size", 160, "-o", tmp_path / "report"], capsys)
    assert rc == 0, err
    assert "verify bake PASS" in err
    report = json.loads((tmp_path / "report" / "report.json").read_text())
    assert report["passed"] and report["overall"]["mean_deg"] <= 1.0
    rc, _, err = _run(["verify", glb, "--normal-map", out / "normal.png", "--high", high, "--views", 3,
                       "--size", 160, "--normal-convention", "directx"], capsys)
    assert rc == 3 and "FAIL" in err  # a verification that ran and failed



def test_verify_high_reads_the_glb_map_and_record_writes_a_sheet_and_says_usage_errors(tmp_path, capsys):
    """Issue 17: `verify baked.glb --high HIGH` takes the GLB's normal texture; a DirectX bake
    verifies with no flag (its record names the convention), a disagreeing flag warns; the bake
    mode writes a contact sheet; flag conflicts are usage errors (exit 2)."""
    from bumpkit.io.images import read_image

    low_prim = mirrored_sphere()
    write_obj(tmp_path / "low.obj", [low_prim])
    write_obj(tmp_path / "high.obj", [subdivide_displace(low_prim, 6, amplitude=0.02)])
    low, high, out, glb = tmp_path / "low.obj", tmp_path / "high.obj", tmp_path / "maps", tmp_path / "low.glb"
    assert _run(["bake", low, "--high", high, "--size", 256, "--samples", 1, "--bits", 16, "-o", out,
                 "--glb", glb], capsys)[0] == 0
    rc, _, err = _run(["verify", glb, "--high", high, "--views", 2, "--size", 160, "-o", tmp_path / "r"], capsys)
    assert rc == 0, err
    assert read_image(tmp_path / "r" / "contact_sheet.png").shape[0] > 256
    dx = tmp_path / "dx"
    assert _run(["bake", low, "--high", high, "--size", 256, "--samples", 1, "--bits", 16, "-o", dx,
                 "--convention", "directx"], capsys)[0] == 0
    rc, _, err = _run(["verify", glb, "--normal-map", dx / "normal.png", "--high", high, "--views", 2, "--size", 160],
                      capsys)
    assert rc == 0 and "PASS" in err, err
    rc, _, err = _run(["verify", glb, "--normal-map", dx / "normal.png", "--high", high, "--views", 2, "--size", 160,
                       "--normal-convention", "opengl"], capsys)
    assert rc == 3 and "records the directx convention" in err
    for extra in (["--height", tmp_path / "h.png"], ["--height-range", 0.5]):
        with pytest.raises(SystemExit) as exc:
            main([str(a) for a in ["verify", glb, "--high", high, *extra]])
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert err.startswith("bumpkit: error: ") and "normal_map=" not in err
    rc, _, err = _run(["verify", low, "--high", high], capsys)
    assert rc == 1 and "no normal texture" in err and "normal_map=" not in err and "--no-unwrap" not in err


def test_height_range_zero_is_a_usage_error_not_one(tmp_path, fixtures_dir, capsys):
    from bumpkit.errors import InputError
    from bumpkit.maps.normalmap_options import NormalMapOptions
    from bumpkit.verify.run import run_verification

    with pytest.raises(SystemExit) as exc:
        main(["verify", str(fixtures_dir / "meshes/spot_triangulated.obj"), "--height-range", "0"])
    assert exc.value.code == 2 and "--height-range" in capsys.readouterr().err
    spot = fixtures_dir / "meshes/spot_triangulated.obj"
    height = fixtures_dir / "textures/SheetMetal002/SheetMetal002_1K-PNG_Displacement.png"
    normal = fixtures_dir / "textures/SheetMetal002/SheetMetal002_1K-PNG_NormalGL.png"
    with pytest.raises(InputError, match="height_range"):  # the library checks it: never silently 1.0
        run_verification(spot, height, normal_map=normal, n_views=1, size=(64, 64),
                         options=NormalMapOptions(height_range=0.0, texel_size=1.0))
