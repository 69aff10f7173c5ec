"""Averaged projection and the automatic cage: a hard-edged cube low over a rounded cube high
leaves no texel unbaked with the defaults (and does with rays along its split normals), the
baked normals are the rounded cube's exact ones where the rays land, and the cage follows
the averaged normals."""

import dataclasses
import json

import numpy as np
import pytest

from bumpkit.bake.highpoly import BakeOptions, bake_maps
from bumpkit.bake.projection import averaged_directions, cage_positions
from bumpkit.errors import InputError

from bake_fixtures import _cube_faces, hard_low_cube, rounded_cube

SIZE = 128
RADIUS = 0.18
CELL = 0.24  # the cross layout's cell (bake_fixtures.hard_low_cube)


@pytest.fixture(scope="module")
def cubes():
    return hard_low_cube(), rounded_cube(RADIUS)


def texel_points(size):
    """Per texel centre inside a face cell of the cross layout (away from its border): the texel's
    (row, col) and the low cube's surface point there."""
    rows, cols, points = [], [], []
    y, x = np.mgrid[0:size, 0:size]
    u, v = (x + 0.5) / size, 1.0 - (y + 0.5) / size  # row 0 = top, UVs v-up
    for (na, ns), (ua, us), (va, vs), (c, r) in _cube_faces():
        a = (u - 0.02) / CELL - c
        b = (v - 0.14) / CELL - r
        inside = (a > 0.03) & (a < 0.97) & (b > 0.03) & (b < 0.97)
        p = np.zeros((int(inside.sum()), 3))
        p[:, na] = ns
        p[:, ua] = us * (2 * a[inside] - 1)
        p[:, va] = vs * (2 * b[inside] - 1)
        rows.append(y[inside])
        cols.append(x[inside])
        points.append(p)
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(points)


def rounded_hit_normals(points, radius):
    """The rounded cube's exact normal where a ray from each low point along its averaged direction
    lands: on a unit cube whose four corners cast along their diagonals, the interpolated direction
    at P is P itself (radial); the hit is found by bisection on the rounded box's signed distance."""
    inner = 1.0 - radius

    def sdf(q):
        return np.linalg.norm(np.maximum(np.abs(q) - inner, 0.0), axis=1) - radius

    d = points / np.linalg.norm(points, axis=1, keepdims=True)
    lo, hi = np.zeros(len(points)), np.full(len(points), 1.0)  # t: distance inwards
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        outside = sdf(points - mid[:, None] * d) > 0
        lo = np.where(outside, mid, lo)
        hi = np.where(outside, hi, mid)
    h = points - hi[:, None] * d
    n = h - np.clip(h, -inner, inner)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def angles(a, b):
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip((a * b).sum(-1), -1, 1)))


def test_hard_edged_low_misses_nothing_with_the_defaults(cubes):
    low, high = cubes
    opts = BakeOptions(maps=("normal", "object-normal"), size=SIZE, samples=1)
    averaged = bake_maps(low, high, opts)
    split = bake_maps(low, high, dataclasses.replace(opts, projection="mesh-normals"))
    assert averaged.missed_texels == 0 and averaged.missed_rays == 0 and averaged.covered.sum() > 5000
    # the old rays along the split normals fall short of the rounded edges
    assert split.missed_texels > 20
    # where the averaged rays land, the baked normal is the rounded cube's exact one
    rows, cols, points = texel_points(SIZE)
    err = angles(averaged.object_normal[rows, cols].astype(np.float64), rounded_hit_normals(points, RADIUS))
    assert np.percentile(err, 99) < 2.0 and err.mean() < 0.5, (err.mean(), np.percentile(err, 99))
    # the flat middle of every face bakes flat in the hard low's own (split-normal) frame
    mid = np.sort(np.abs(points), axis=1)[:, 1] < 0.5  # both in-face coordinates within 0.5
    assert mid.sum() > 500
    assert np.percentile(angles(averaged.normal[rows[mid], cols[mid]].astype(np.float64),
                                np.array([0.0, 0.0, 1.0])), 99) < 0.5


def test_averaged_directions_of_a_hard_corner():
    # three faces' vertices at one corner, each face split once more (a UV seam): each distinct
    # normal counts once
    p = np.array([[1, 1, 1]] * 5 + [[0, 0, 1]], np.float32)
    n = np.array([[1, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1], [0, 0, 1]], np.float32)
    d = averaged_directions(p, n)
    assert np.allclose(d[:5], 1 / np.sqrt(3), atol=1e-6)
    assert d[5].tobytes() == n[5].tobytes()  # alone at its position: kept bit for bit
    sheet = averaged_directions(np.zeros((2, 3), np.float32), np.array([[0, 0, 1], [0, 0, -1]], np.float32))
    assert np.array_equal(sheet, [[0, 0, 1], [0, 0, -1]])  # cancelling normals keep their own


def test_automatic_cage_follows_the_averaged_normals(cubes):
    low, high = cubes
    opts = BakeOptions(maps=("normal", "object-normal"), size=SIZE, samples=1, cage_offset=0.1)
    caged = bake_maps(low, high, opts)
    assert caged.missed_texels == 0
    cage = caged.cage[0]
    # every corner moved 0.1 along its diagonal: the cage is the cube scaled by 1 + 0.1 / sqrt(3)
    assert np.allclose(cage.positions, low.positions * (1 + 0.1 / np.sqrt(3)), atol=1e-6)
    assert np.array_equal(cage.triangles, low.triangles)
    # rays from the cage towards LOW travel the same radial lines: the same normals
    plain = bake_maps(low, high, dataclasses.replace(opts, cage_offset=None))
    err = angles(caged.object_normal[caged.baked].astype(np.float64),
                 plain.object_normal[caged.baked].astype(np.float64))
    assert np.percentile(err, 99) < 0.05
    # the written cage, given back as a cage mesh, bakes the same bytes
    again = bake_maps(low, high, dataclasses.replace(opts, cage_offset=None), cage=cage)
    assert again.normal.tobytes() == caged.normal.tobytes()
    # a share of the diagonal (2 sqrt(3)) is the same cage
    share = bake_maps(low, high, dataclasses.replace(opts, cage_offset=None, cage_share=0.1 / (2 * np.sqrt(3))))
    assert np.allclose(share.cage[0].positions, cage.positions, atol=1e-6)


def test_bad_cage_offsets(cubes):
    low, high = cubes
    opts = BakeOptions(size=16, samples=1)
    with pytest.raises(InputError, match="bounding-box diagonal"):
        bake_maps(low, high, dataclasses.replace(opts, cage_offset=1e6))
    for bad in (dict(cage_offset=-1.0), dict(cage_offset=float("inf")), dict(cage_share=2.0),
                dict(cage_offset=0.1, cage_share=0.1), dict(projection="sideways")):
        with pytest.raises(InputError):
            bake_maps(low, high, dataclasses.replace(opts, **bad))
    with pytest.raises(InputError, match="give one"):
        bake_maps(low, high, dataclasses.replace(opts, cage_offset=0.1), cage=low)
    with pytest.raises(InputError, match="finite distance"):
        cage_positions(low.positions, low.normals, float("nan"))


def test_cli_writes_the_cage_and_takes_it_back(cubes, tmp_path, capsys):
    from bumpkit.cli import main
    from bumpkit.io.gltf_write import write_glb
    from bumpkit.io.meshio import load_mesh

    low, high = cubes
    write_glb(tmp_path / "low.glb", [low])
    write_glb(tmp_path / "high.glb", [high])
    common = ["bake", tmp_path / "low.glb", "--high", tmp_path / "high.glb", "--size", 64, "--samples", 1]
    assert main([str(a) for a in common + ["--cage-offset", "2%", "--write-cage", tmp_path / "cage.glb",
                                            "-o", tmp_path / "a"]]) == 0
    err = capsys.readouterr().err
    assert "cage" in err and "0 texels missed" in err
    cage = load_mesh(tmp_path / "cage.glb").primitives[0]
    # 2% of the diagonal 2 sqrt(3) along each corner's diagonal
    grown = 1 + 0.02 * 2 * np.sqrt(3) / np.sqrt(3)
    assert np.allclose(np.sort(np.abs(cage.positions).ravel()), grown, atol=1e-5)
    report = json.loads((tmp_path / "a" / "bake.json").read_text())
    assert report["cage_share"] == 0.02 and report["projection"] == "averaged"
    assert main([str(a) for a in common + ["--cage", tmp_path / "cage.glb", "-o", tmp_path / "b"]]) == 0
    capsys.readouterr()
    assert (tmp_path / "a" / "normal.png").read_bytes() == (tmp_path / "b" / "normal.png").read_bytes()
    # --write-cage without an automatic cage, and an absurd offset: one line each, nothing written
    with pytest.raises(SystemExit) as exit_info:
        main([str(a) for a in common + ["--write-cage", tmp_path / "c.glb", "-o", tmp_path / "c"]])
    assert exit_info.value.code == 2 and "--cage-offset" in capsys.readouterr().err
    rc = main([str(a) for a in common + ["--cage-offset", 1e4, "--write-cage", tmp_path / "d.glb",
                                          "-o", tmp_path / "d"]])
    err = capsys.readouterr().err
    assert rc != 0 and err.startswith("bumpkit: error:") and "diagonal" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "d").exists() and not (tmp_path / "d.glb").exists()


def test_render_check_passes_on_the_hard_edged_bake(cubes, tmp_path, capsys):
    """verify --high renders the baked GLB (its split normals with the map) against the rounded
    high-poly: the averaged-projection bake passes."""
    from bumpkit.cli import main
    from bumpkit.io.gltf_write import write_glb

    low, high = cubes
    write_glb(tmp_path / "low.glb", [low])
    write_glb(tmp_path / "high.glb", [high])
    glb = tmp_path / "baked.glb"
    assert main([str(a) for a in ["bake", tmp_path / "low.glb", "--high", tmp_path / "high.glb", "--size", 256,
                                  "--samples", 1, "-o", tmp_path / "maps", "--glb", glb]]) == 0
    assert "0 texels missed" in capsys.readouterr().err
    rc = main(["verify", str(glb), "--high", str(tmp_path / "high.glb"), "--views", "2", "--size", "160"])
    err = capsys.readouterr().err
    assert rc == 0 and "PASS" in err, err
