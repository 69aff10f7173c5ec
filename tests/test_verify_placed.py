"""Verify on a scene that places meshes many times, without flattening it.

``bumpkit.mesh.scene.scene_placements`` splits each placement into a stretch baked into a
group's mesh and a rigid rest drawn as a GL instance; verify draws every placement
instanced and computes its UV-space figures once per group, counted per placement. The
flattened scene (``scene_arrays``: every placement baked) is the reference: the groups
placed by their rigid matrices must be its placements, and verify's figures on the two
must agree. The untessellated displacement pass (``displace_surface.glsl``) must draw the
surface the tessellated one does.
"""

from __future__ import annotations

import numpy as np
import pytest

from bumpkit.mesh import meshgen
from bumpkit.mesh.model import Instance, MeshArrays, Primitive
from bumpkit.mesh.scene import scene_arrays, scene_placements
from bumpkit.mesh.tangents.primitive import primitive_tangents
from bumpkit.mesh.transform import transform_arrays
from bumpkit.render.camera import frame_bounds
from bumpkit.render.context import get_context
from bumpkit.render.materials import Material
from bumpkit.render.pipeline import make_scene
from bumpkit.verify import height_check, report_files
from bumpkit.verify.compare import angles_deg, render_normals
from bumpkit.verify.height_check import verify_mesh


def _rotation(axis, angle):
    axis = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _matrix(linear, t):
    m = np.eye(4)
    m[:3, :3] = linear
    m[:3, 3] = t
    return m


def _with_tangents(mesh) -> Primitive:
    p, n, uv, t = mesh
    prim, _ = primitive_tangents(Primitive(positions=p, triangles=t, normals=n, uvs=uv), method="mikktspace",
                                 allow_unwrap=False, where="test")
    return prim


def _sphere_placements():
    """Rigid (one mirrored), uniformly scaled (one mirrored) and one stretched placement."""
    out = []
    for i in range(4):
        linear = _rotation((1, 2, 3), 0.7 * i)
        if i == 3:
            linear = linear @ np.diag([-1.0, 1.0, 1.0])
        out.append(_matrix(linear, (3.0 * i, 0.0, 0.0)))
    for i in range(3):
        linear = 0.5 * _rotation((0, 1, 0), 1.1 * i) @ (np.diag([1.0, -1.0, 1.0]) if i == 2 else np.eye(3))
        out.append(_matrix(linear, (3.0 * i, 3.0, 0.0)))
    out.append(_matrix(np.diag([1.0, 1.6, 0.7]), (0.0, -3.0, 1.0)))
    return out


@pytest.fixture(scope="module")
def sphere():
    return _with_tangents(meshgen.uv_sphere(12, 24))


def test_groups_placed_by_their_rigid_matrices_are_the_flattened_placements(sphere):
    matrices = _sphere_placements()
    instances = [Instance(0, m) for m in matrices]
    flat = scene_arrays([sphere], instances)
    placed = scene_placements([sphere], instances)
    assert list(placed.counts) == [4, 3, 1]  # rigid, scale 0.5, stretched
    assert placed.n_placed_triangles == flat.n_triangles
    for models in placed.models:  # rigid: orthogonal, det +-1
        r = models[:, :3, :3]
        assert np.allclose(r @ np.swapaxes(r, 1, 2), np.eye(3), atol=1e-9)
    np.testing.assert_allclose(placed.bounds, flat.bounds, rtol=0, atol=1e-5)
    matched = set()
    for j, models in enumerate(placed.models):
        group = MeshArrays(**placed.group(j))
        for model in models:
            world = transform_arrays(group, model)
            hits = [i for i in range(len(matrices)) if i not in matched and np.allclose(
                world.positions, flat.positions[flat.vertex_offsets[i]:flat.vertex_offsets[i + 1]], atol=2e-6)]
            assert len(hits) == 1
            i = hits[0]
            matched.add(i)
            v0, v1 = flat.vertex_offsets[i:i + 2]
            t0, t1 = flat.triangle_offsets[i:i + 2]
            np.testing.assert_allclose(world.normals, flat.normals[v0:v1], atol=2e-6)
            np.testing.assert_allclose(world.tangents, flat.tangents[v0:v1], atol=2e-6)  # w flipped alike
            np.testing.assert_array_equal(world.triangles, flat.triangles[t0:t1] - v0)  # winding alike
    assert matched == set(range(len(matrices)))


def test_single_placements_are_the_flattened_scene_exactly(sphere):
    instances = [Instance(0, m) for m in np.array(_sphere_placements())[[0, 4, 7]]]  # three stretches
    flat = scene_arrays([sphere], instances)
    placed = scene_placements([sphere], instances)
    assert list(placed.counts) == [1, 1, 1]
    np.testing.assert_array_equal(placed.arrays.positions, flat.positions)
    np.testing.assert_array_equal(placed.arrays.triangles, flat.triangles)
    np.testing.assert_array_equal(placed.arrays.tangents, flat.tangents)


def _height(size=64):
    y, x = np.mgrid[0:size, 0:size] * (2 * np.pi / size)
    return (0.5 + 0.25 * np.sin(3 * x) * np.cos(2 * y)).astype(np.float32)


def _as_arrays(sc):
    return sc.mesh_arrays()


def _compare_reports(flat_result, placed_result):
    assert placed_result.texels_per_unit == pytest.approx(flat_result.texels_per_unit, rel=1e-6)
    assert placed_result.scale == pytest.approx(flat_result.scale, rel=1e-6)
    for key in ("texel_size_ratio", "bounded_area_share", "bounded_vertex_share"):
        assert placed_result.relief[key] == pytest.approx(flat_result.relief[key], rel=1e-5, abs=1e-9)
    assert placed_result.uv_distortion["median"] == pytest.approx(flat_result.uv_distortion["median"], rel=1e-4)
    for key in ("texels_x", "texels_y"):
        assert np.allclose(placed_result.uv_distortion[key], flat_result.uv_distortion[key], atol=1)
    assert placed_result.uv_distortion["share_over_limit"] == pytest.approx(
        flat_result.uv_distortion["share_over_limit"], rel=1e-5, abs=1e-9)
    for a, b in zip(flat_result.views, placed_result.views):
        assert (b.azimuth, b.elevation) == pytest.approx((a.azimuth, a.elevation), abs=1e-6)
        assert abs(b.pixels - a.pixels) <= 0.002 * a.pixels + 2  # the same pixels compared
        assert b.mean == pytest.approx(a.mean, abs=0.005)
        assert b.p95 == pytest.approx(a.p95, abs=0.02)
    assert placed_result.passed == flat_result.passed


def test_verify_of_placements_equals_verify_of_the_flattened_scene(sphere):
    instances = [Instance(0, m) for m in _sphere_placements()]
    kwargs = dict(n_views=3, size=(160, 128), keep_images=False)
    flat = verify_mesh(_as_arrays(scene_arrays([sphere], instances)), _height(), **kwargs)
    placed = verify_mesh(scene_placements([sphere], instances), _height(), **kwargs)
    assert flat.passed and flat.pooled["pixels"] > 3000
    _compare_reports(flat, placed)


def test_views_of_a_flat_scene_face_the_side_its_placed_faces_point_to():
    """Tiles turned about their normal and one mirrored: a flat scene seen from the side the
    placed faces point to (choose_views with each placement's rotation)."""
    tile = _with_tangents(meshgen.height_field(8, 8, lambda x, y: 0.0 * x))
    lift = _rotation((1, 0, 0), -1.2)  # the tiles' +Z turned towards +Y (0, 0.93, 0.36)
    instances = [Instance(0, _matrix(lift @ _rotation((0, 0, 1), 0.4 * i) @ (np.diag([-1.0, 1, 1]) if i == 1
                                                                            else np.eye(3)),
                                     lift @ np.array([2.2 * (i % 3), 2.2 * (i // 3), 0.0])))
                 for i in range(6)]
    flat_arrays = _as_arrays(scene_arrays([tile], instances))
    placed = scene_placements([tile], instances)
    assert list(placed.counts) == [6]
    views_flat = height_check.choose_views(flat_arrays.positions, flat_arrays.triangles, 4)
    views_placed = height_check.choose_views(placed.arrays.positions, placed.arrays.triangles, 4, placed=placed)
    np.testing.assert_allclose(views_placed, views_flat, atol=1e-6)
    assert all(el > 20 for _, el in views_flat)  # a ring around +Y-ish: looking down at the faces


def test_verify_draws_placements_without_flattening_them(sphere, monkeypatch):
    """200 placements of one mesh: its vertices are transformed on the CPU once per group, not
    once per placement (the old path baked all 200 copies)."""
    calls = []
    real = transform_arrays

    def counting(arrays, matrix):
        calls.append(1)
        return real(arrays, matrix)

    monkeypatch.setattr("bumpkit.mesh.scene.transform_arrays", counting)
    instances = [Instance(0, _matrix(_rotation((0, 1, 0), 0.1 * i), (2.5 * (i % 20), 2.5 * (i // 20), 0)))
                 for i in range(200)]
    placed = scene_placements([sphere], instances)
    assert len(calls) == 1 and placed.n_placed_triangles == 200 * len(sphere.triangles)
    result = verify_mesh(placed, _height(), n_views=1, size=(128, 96), keep_images=False)
    assert result.views[0].pixels > 0


def _grid(n=48, size=2.0):
    p, nrm, uv, t = meshgen.height_field(n, n, lambda x, y: 0.15 * np.sin(2 * x) * np.cos(3 * y), size=size)
    return MeshArrays(p, t, normals=nrm, uvs=uv)


@pytest.mark.parametrize("move", [False, True])
def test_untessellated_displacement_draws_the_tessellated_surface(move):
    """The same displaced surface from displace_surface.glsl (no tessellation) and displace.glsl
    (tessellated: a base-colour map selects it), on a mesh finer than the height map's texels
    so that every tessellation level is 1."""
    ctx = get_context()
    arrays = _grid()
    height = _height(16)
    white = np.full((4, 4, 4), 255, np.uint8)
    common = dict(height_map=height, displace_scale=0.08)
    plain = make_scene(ctx, arrays, Material(**common), mipmaps=False, subdivide=False)
    tess = make_scene(ctx, arrays, Material(**common, base_map=white), mipmaps=False, subdivide=False)
    try:
        assert plain.max_edge * plain.texels_per_unit <= 1.0  # every level would be 1
        camera = frame_bounds(plain.bounds, 20.0, 50.0, 1.0, name="v")
        n_plain, c_plain, _ = render_normals(plain, camera, (128, 128), move=move, depth=False)
        n_tess, c_tess, _ = render_normals(tess, camera, (128, 128), move=move, depth=False)
    finally:
        plain.release()
        tess.release()
    both = (c_plain >= 1.0) & (c_tess >= 1.0)
    assert both.sum() > 0.3 * both.size
    assert abs(int((c_plain > 0).sum()) - int((c_tess > 0).sum())) <= 0.002 * both.size
    angles = angles_deg(n_plain, n_tess)[both]
    assert float(np.mean(angles)) < 0.02 and float(np.percentile(angles, 99)) < 0.2
    # and it is the displaced surface, not the base one
    flat = make_scene(ctx, arrays, Material(), mipmaps=False)
    try:
        n_base, _, _ = render_normals(flat, camera, (128, 128), depth=False)
    finally:
        flat.release()
    assert float(np.mean(angles_deg(n_plain, n_base)[both])) > 2.0


def test_report_folder_is_published_whole_or_not_at_all(tmp_path, sphere, monkeypatch):
    """The contact sheet and report.json land together: a failure writing the second (here
    report.json's encoding) leaves neither, and not the folder made for them."""
    result = verify_mesh(_as_arrays(scene_arrays([sphere])), _height(), n_views=1, size=(96, 80))
    folder = tmp_path / "new" / "report"

    def broken(*args, **kwargs):
        raise KeyboardInterrupt  # as Ctrl-C between the two files

    monkeypatch.setattr(report_files, "json_bytes", broken)
    with pytest.raises(KeyboardInterrupt):
        report_files.write_report_folder(folder, result, {"passed": True})
    assert not (tmp_path / "new").exists()
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    report_files.write_report_folder(folder, result, {"passed": True})
    assert sorted(p.name for p in folder.iterdir()) == ["contact_sheet.png", "report.json"]
