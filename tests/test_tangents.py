"""bumpkit.mesh.tangents.compute: conventions, output properties, vertex splitting, the course's
formula (lengyel) against analytic ground truth, and bad input."""

import numpy as np
import pytest

from bumpkit import InputError
from bumpkit.mesh import meshgen
from bumpkit.mesh.tangents import compute
from bumpkit.mesh.tangents.compute import (DEFAULT_METHOD, METHODS, compute_tangents,
                              corner_tangents)


def _assert_valid(tangents, normals):
    """glTF TANGENT rules: finite, xyz unit, w exactly +-1, xyz perpendicular to N."""
    t = tangents.reshape(-1, 4)
    n = np.asarray(normals, np.float64).reshape(-1, 3)
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    assert t.dtype == np.float32
    assert np.isfinite(t).all()
    assert np.isin(t[:, 3], (-1.0, 1.0)).all()
    np.testing.assert_allclose(np.linalg.norm(t[:, :3].astype(np.float64), axis=1), 1.0,
                               atol=1e-6)
    assert np.abs(np.sum(t[:, :3] * n, axis=1)).max() < 1e-5


def test_methods_constants():
    assert DEFAULT_METHOD == "mikktspace" and set(METHODS) == {"mikktspace", "lengyel"}


@pytest.mark.parametrize("method", METHODS)
def test_gltf_w_convention(method):
    """u along +X and v up (internal convention) on a +Z quad: T = +X and glTF's
    bitangent cross(N, T) * w = +Y must point along +v, so w = +1."""
    r = compute_tangents(*meshgen.quad(), method=method)
    np.testing.assert_array_equal(r.tangents, np.tile([1, 0, 0, 1], (4, 1)))
    n = np.array([0.0, 0.0, 1.0])
    assert np.cross(n, r.tangents[0, :3]) @ np.array([0, 1, 0]) * r.tangents[0, 3] == 1.0
    # mirroring u mirrors the frame: T = -X, bitangent still +v = +Y, so w = -1
    p, n_, uv, tri = meshgen.quad()
    uv = uv.copy()
    uv[:, 0] = 1 - uv[:, 0]
    r = compute_tangents(p, n_, uv, tri, method=method)
    np.testing.assert_array_equal(r.tangents, np.tile([-1, 0, 0, -1], (4, 1)))


MESHES = {
    "quad": meshgen.quad,
    "uv_sphere": lambda: meshgen.uv_sphere(12, 24),
    "uv_sphere_shared_poles": lambda: meshgen.uv_sphere(12, 24, shared_poles=True),
    "height_field_mirrored": lambda: meshgen.height_field(12, 8, mirrored_uv=True),
    "zero_area_uv": meshgen.zero_area_uv,
    "slivers": meshgen.slivers,
    "repeated_positions": meshgen.repeated_positions,
    "nonmanifold_fan": meshgen.nonmanifold_fan,
    "all_degenerate": meshgen.all_degenerate,
    **{f"random_soup_{s}": (lambda s=s: meshgen.random_soup(150, 90, seed=s,
                                                            degenerate_fraction=0.3))
       for s in range(4)},
}


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name", MESHES)
def test_output_is_always_a_valid_frame(name, method):
    p, n, uv, tri = MESHES[name]()
    ct = corner_tangents(p, n, uv, tri, method=method)
    assert ct.tangents.shape == (len(tri), 3, 4)
    _assert_valid(ct.tangents, n[tri])
    r = compute_tangents(p, n, uv, tri, method=method)
    _assert_valid(r.tangents, n[r.source_vertex])
    assert r.triangles.dtype == np.int32 and r.triangles.shape == tri.shape
    # re-indexing is consistent: every corner sees its own tangent and source vertex
    np.testing.assert_array_equal(r.tangents[r.triangles], ct.tangents)
    np.testing.assert_array_equal(r.source_vertex[r.triangles], tri)
    assert r.n_repaired == ct.n_repaired
    assert len(r.tangents) == len(p) + r.n_split


def test_zero_and_default_frames_are_repaired_and_counted():
    p, n, uv, tri = meshgen.all_degenerate()
    ct = corner_tangents(p, n, uv, tri)
    assert ct.n_repaired == 3 * len(tri)          # MikkTSpace reaches none of them
    _assert_valid(ct.tangents, n[tri])
    p, n, uv, tri = meshgen.height_field(6, 6)
    assert corner_tangents(p, n, uv, tri).n_repaired == 0


@pytest.mark.parametrize("method", METHODS)
def test_non_unit_normals_still_give_perpendicular_tangents(method):
    p, n, uv, tri = meshgen.uv_sphere(10, 20)
    scale = np.random.default_rng(3).uniform(0.5, 2.0, (len(n), 1)).astype(np.float32)
    ct = corner_tangents(p, n * scale, uv, tri, method=method)
    _assert_valid(ct.tangents, n[tri])
    unit = corner_tangents(p, n, uv, tri, method=method)
    assert (ct.tangents[..., 3] == unit.tangents[..., 3]).mean() > 0.99


def test_zero_normal_still_gives_a_unit_tangent():
    p, n, uv, tri = meshgen.quad()
    n = n.copy()
    n[0] = 0
    t = compute_tangents(p, n, uv, tri).tangents
    assert np.isfinite(t).all()
    np.testing.assert_allclose(np.linalg.norm(t[:, :3], axis=1), 1, atol=1e-6)


@pytest.mark.parametrize("method", METHODS)
def test_nothing_splits_on_a_mesh_without_seams(method):
    p, n, uv, tri = meshgen.height_field(10, 7)
    r = compute_tangents(p, n, uv, tri, method=method)
    assert r.n_split == 0 and len(r.tangents) == len(p)
    np.testing.assert_array_equal(r.source_vertex, np.arange(len(p)))
    np.testing.assert_array_equal(r.triangles, tri)


@pytest.mark.parametrize("method", METHODS)
def test_vertices_split_exactly_along_a_mirror_seam(method):
    nx, ny = 8, 5
    p, n, uv, tri = meshgen.height_field(nx, ny, mirrored_uv=True)
    r = compute_tangents(p, n, uv, tri, method=method)
    seam = np.flatnonzero(np.isclose(p[:, 0], 0.0))
    assert len(seam) == ny + 1
    assert r.n_split == len(seam)
    np.testing.assert_array_equal(np.sort(r.source_vertex[len(p):]), seam)
    # each side of the seam has one handedness; the copies carry the other one
    cx = p[tri][:, :, 0].mean(axis=1)
    w_tri = r.tangents[r.triangles][..., 3]
    assert (w_tri[cx < 0] == -1).all() and (w_tri[cx > 0] == 1).all()


def test_unused_vertices_keep_their_place():
    p, n, uv, tri = meshgen.quad()
    p2 = np.concatenate([p, [[5, 5, 5]]]).astype(np.float32)
    n2 = np.concatenate([n, [[0, 1, 0]]]).astype(np.float32)
    uv2 = np.concatenate([uv, [[0, 0]]]).astype(np.float32)
    r = compute_tangents(p2, n2, uv2, tri)
    assert len(r.tangents) == 5 and r.n_split == 0
    _assert_valid(r.tangents, n2)


@pytest.mark.parametrize("gen", ["height_field", "mirrored", "repeated_positions", "unused", "duplicate"])
def test_distinct_flag_matches_a_full_weld(gen):
    """``distinct`` claims that welding the output again merges nothing: check it
    against the full weld over position, normal, UV and tangent, both ways."""
    from bumpkit.mesh.weld import weld

    if gen == "mirrored":
        p, n, uv, tri = meshgen.height_field(6, 4, mirrored_uv=True)
    elif gen in ("height_field", "unused", "duplicate"):
        p, n, uv, tri = meshgen.height_field(6, 4)
    else:
        p, n, uv, tri = getattr(meshgen, gen)()
    p, n, uv, tri = (np.array(a) for a in (p, n, uv, tri))
    if gen == "unused":  # a vertex no triangle uses
        p, n, uv = (np.concatenate([a, a[:1]]) for a in (p, n, uv))
    if gen == "duplicate":  # a copy of vertex 0 used by one triangle
        p, n, uv = (np.concatenate([a, a[:1]]) for a in (p, n, uv))
        tri[tri == 0] = np.where(np.arange((tri == 0).sum()) == 0, len(p) - 1, 0)
    r = compute_tangents(p, n, uv, tri)
    s = r.source_vertex
    _, rep = weld(p[s], n[s], uv[s], r.tangents)
    merges = len(rep) < len(s)
    assert r.distinct == (not merges and gen != "unused")
    assert r.distinct == (gen in ("height_field", "mirrored"))
    assert not compute_tangents(p, n, uv, tri, method="lengyel").distinct
    # the primitive-level pipeline still merges what the flag does not rule out
    from bumpkit.mesh.model import Primitive
    from bumpkit.mesh.tangents.primitive import primitive_tangents

    out, _ = primitive_tangents(Primitive(positions=p.astype(np.float32), triangles=tri.astype(np.int32),
                                          normals=n.astype(np.float32), uvs=uv.astype(np.float32)))
    assert out.n_vertices == len(rep)


# ------------------------------------------------------------------ lengyel


def _planar_mesh(seed=3):
    """Irregular triangulation of a tilted plane."""
    rng = np.random.default_rng(seed)
    from scipy.spatial import Delaunay

    xy = np.concatenate([rng.random((60, 2)), [[0, 0], [1, 0], [0, 1], [1, 1]]])
    tri = Delaunay(xy).simplices.astype(np.int32)
    e1 = np.array([1.0, 0.2, 0.3])
    e2 = np.array([-0.1, 1.0, 0.5])
    pos = xy[:, :1] * e1 + xy[:, 1:] * e2
    nrm = np.cross(e1, e2)
    nrm /= np.linalg.norm(nrm)
    area = np.cross(pos[tri[:, 1]] - pos[tri[:, 0]], pos[tri[:, 2]] - pos[tri[:, 0]]) @ nrm
    tri[area < 0] = tri[area < 0][:, ::-1]
    return pos, np.tile(nrm, (len(pos), 1)), xy, tri, e1, e2


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("affine", [[[2.0, 0.5], [-0.3, 1.5]], [[-1.0, 0.4], [0.2, 0.7]]])
def test_affine_uv_on_a_plane_gives_the_exact_tangent(method, affine):
    """uv = A (s, t) + c on the plane P = s e1 + t e2: dP/du is known in closed form
    (every triangle agrees on it, so any weighting gives it exactly)."""
    pos, nrm, st, tri, e1, e2 = _planar_mesh()
    A = np.array(affine)
    uv = st @ A.T + [0.25, -0.5]
    dst_duv = np.linalg.inv(A)                       # (s, t) per unit (u, v)
    dP_du = dst_duv[0, 0] * e1 + dst_duv[1, 0] * e2
    dP_dv = dst_duv[0, 1] * e1 + dst_duv[1, 1] * e2
    n = nrm[0]
    t_exp = dP_du - (dP_du @ n) * n
    t_exp /= np.linalg.norm(t_exp)
    w_exp = np.sign(np.cross(n, t_exp) @ dP_dv)
    assert w_exp == np.sign(np.linalg.det(A))
    r = compute_tangents(pos.astype(np.float32), nrm.astype(np.float32), uv.astype(np.float32),
                         tri, method=method)
    # exact up to the float32 rounding of the inputs (and MikkTSpace's float32 arithmetic)
    np.testing.assert_allclose(r.tangents[:, :3], np.tile(t_exp, (len(pos), 1)), atol=2e-5)
    assert (r.tangents[:, 3] == w_exp).all()
    assert r.n_split == 0


def _course_formula(p, n, uv, tri):
    """The course's formula written out directly (independent of bumpkit.mesh.tangents.lengyel)."""
    p = p.astype(np.float64)
    uv = uv.astype(np.float64)
    e1 = p[tri[:, 1]] - p[tri[:, 0]]
    e2 = p[tri[:, 2]] - p[tri[:, 0]]
    d1 = uv[tri[:, 1]] - uv[tri[:, 0]]
    d2 = uv[tri[:, 2]] - uv[tri[:, 0]]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    r = 1.0 / det
    T = r[:, None] * (d2[:, 1:2] * e1 - d1[:, 1:2] * e2)
    B = r[:, None] * (-d2[:, 0:1] * e1 + d1[:, 0:1] * e2)
    side = (det < 0).astype(int)
    accT = np.zeros((len(p), 2, 3))
    accB = np.zeros((len(p), 2, 3))
    for k in range(3):
        np.add.at(accT, (tri[:, k], side), T)
        np.add.at(accB, (tri[:, k], side), B)
    N = n.astype(np.float64)[tri]
    N /= np.linalg.norm(N, axis=-1, keepdims=True)
    Tv = accT[tri, side[:, None]]
    Bv = accB[tri, side[:, None]]
    Tv = Tv - np.sum(Tv * N, axis=-1, keepdims=True) * N
    Tv /= np.linalg.norm(Tv, axis=-1, keepdims=True)
    w = np.sign(np.sum(np.cross(N, Tv) * Bv, axis=-1))
    return Tv, w


@pytest.mark.parametrize("mirrored", [False, True])
def test_lengyel_is_the_course_formula(mirrored):
    p, n, uv, tri = meshgen.height_field(10, 7, lambda x, y: 0.4 * np.sin(3 * x) * y,
                                         mirrored_uv=mirrored)
    rng = np.random.default_rng(0)
    uv = (uv + rng.normal(0, 0.01, uv.shape)).astype(np.float32)  # irregular UV spacing
    t_exp, w_exp = _course_formula(p, n, uv, tri)
    ct = corner_tangents(p, n, uv, tri, method="lengyel")
    np.testing.assert_allclose(ct.tangents[..., :3], t_exp, atol=2e-6)
    np.testing.assert_array_equal(ct.tangents[..., 3], w_exp)
    assert ct.n_repaired == 0


def test_lengyel_single_triangle_by_hand():
    p = np.array([[0, 0, 0], [2, 0, 0], [0, 3, 0]], np.float32)
    n = np.tile(np.array([0, 0, 1], np.float32), (3, 1))
    uv = np.array([[0, 0], [0.5, 0.5], [-0.5, 0.5]], np.float32)
    # det = 0.5*0.5 - (-0.5)*0.5 = 0.5; T = 2 (0.5 E1 - 0.5 E2) = (2, -3, 0)
    ct = corner_tangents(p, n, uv, [[0, 1, 2]], method="lengyel")
    np.testing.assert_allclose(ct.tangents[0, :, :3], np.tile(np.array([2, -3, 0]) / np.sqrt(13),
                                                              (3, 1)), atol=1e-7)
    assert (ct.tangents[0, :, 3] == 1).all()     # B = 2 (-(-0.5) E1 + 0.5 E2) = (2, 3, 0)


def test_lengyel_ignores_zero_uv_area_triangles():
    p, n, uv, tri = meshgen.zero_area_uv()
    ct = corner_tangents(p, n, uv, tri, method="lengyel")
    keep = np.ones(len(tri), bool)
    d1 = uv[tri[:, 1]] - uv[tri[:, 0]]
    d2 = uv[tri[:, 2]] - uv[tri[:, 0]]
    zero = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1] == 0
    assert zero.sum() >= 8
    keep[zero] = False
    # the healthy triangles alone give the same tangents at their corners
    ref = corner_tangents(p, n, uv, tri[keep], method="lengyel")
    np.testing.assert_allclose(ct.tangents[keep], ref.tangents, atol=1e-6)
    _assert_valid(ct.tangents, n[tri])


def test_lengyel_differs_from_mikktspace_on_curved_meshes():
    """Different weighting, so not interchangeable for baked maps (REFERENCE.md 2)."""
    p, n, uv, tri = meshgen.uv_sphere(10, 20)
    a = corner_tangents(p, n, uv, tri).tangents
    b = corner_tangents(p, n, uv, tri, method="lengyel").tangents
    dev = np.degrees(np.arccos(np.clip(np.sum(a[..., :3] * b[..., :3], axis=-1), -1, 1)))
    assert dev.max() > 1.0


# ---------------------------------------------------------------- bad input

@pytest.mark.parametrize("case, match", [
    ("nan_positions", "positions contain NaN"),
    ("inf_uvs", "uvs contain NaN or Inf"),
    ("index_range", "out of range"),
    ("negative_index", "out of range"),
    ("no_triangles", "no triangles"),
    ("bad_shape", r"uvs must be a numeric \(n, 2\)"),
    ("row_mismatch", "normals has 3 rows"),
    ("float_triangles", "integer"),
    ("missing_uvs", "uvs missing"),
    ("method", "unknown tangent method"),
])
def test_bad_input_raises_input_error_naming_the_problem(case, match):
    p, n, uv, tri = meshgen.quad()
    kw = {}
    if case == "nan_positions":
        p = p.copy()
        p[1, 2] = np.nan
    elif case == "inf_uvs":
        uv = uv.copy()
        uv[0, 0] = np.inf
    elif case == "index_range":
        tri = tri.copy()
        tri[1, 2] = 4
    elif case == "negative_index":
        tri = tri.copy()
        tri[0, 0] = -1
    elif case == "no_triangles":
        tri = np.zeros((0, 3), np.int32)
    elif case == "bad_shape":
        uv = np.zeros((4, 3), np.float32)
    elif case == "row_mismatch":
        n = n[:3]
    elif case == "float_triangles":
        tri = tri.astype(np.float32)
    elif case == "missing_uvs":
        uv = None
    elif case == "method":
        kw["method"] = "blender"
    with pytest.raises(InputError, match=match):
        compute_tangents(p, n, uv, tri, name="mesh.obj", **kw)
    with pytest.raises(InputError, match="^mesh.obj: "):
        compute_tangents(p, n, uv, tri, name="mesh.obj", **kw)


def test_inputs_are_not_modified():
    p, n, uv, tri = meshgen.random_soup(seed=5)
    copies = [a.copy() for a in (p, n, uv, tri)]
    compute_tangents(p, n, uv, tri)
    compute_tangents(p, n, uv, tri, method="lengyel")
    for a, b in zip((p, n, uv, tri), copies):
        np.testing.assert_array_equal(a, b)


def test_public_names_are_lazy_exports():
    import bumpkit

    assert bumpkit.compute_tangents is compute_tangents
    assert bumpkit.corner_tangents is corner_tangents


# ------------------------------------------------------------------ morph targets

_SCALE = np.array([1.4, 1.0, 0.7])


def _morphed_sphere():
    """A UV sphere and a morph target that squashes it into an ellipsoid: positions
    scaled by S, normals the analytic ellipsoid normals S^-1 n (normalised)."""
    from bumpkit.mesh.model import Primitive

    p, n, uv, t = meshgen.uv_sphere(16, 32)
    p_def = (p * _SCALE).astype(np.float32)
    n_def = n / _SCALE
    n_def = (n_def / np.linalg.norm(n_def, axis=1, keepdims=True)).astype(np.float32)
    prim = Primitive(positions=p, triangles=t, normals=n, uvs=uv,
                     targets=[{"POSITION": p_def - p, "NORMAL": n_def - n},
                              {"POSITION": np.zeros_like(p)}])
    return prim, p_def, n_def


def test_morph_tangent_deltas_are_mikktspace_of_the_morphed_mesh():
    from bumpkit.mesh.tangents import primitive_tangents

    prim, p_def, n_def = _morphed_sphere()
    out, _ = primitive_tangents(prim)
    base = corner_tangents(prim.positions, prim.normals, prim.uvs, prim.triangles).tangents
    morphed = corner_tangents(p_def, n_def, prim.uvs, prim.triangles).tangents
    corners = out.triangles
    np.testing.assert_array_equal(out.tangents[corners], base)
    delta = out.targets[0]["TANGENT"]
    # base + delta on every corner is MikkTSpace run on the ellipsoid
    np.testing.assert_allclose(out.tangents[corners][..., :3] + delta[corners], morphed[..., :3],
                               atol=2e-6)
    assert np.abs(delta).max() > 0.1            # the squash really turns the tangents
    assert "TANGENT" not in out.targets[1]      # a target that moves nothing gets none


def test_morph_tangents_written_are_validator_clean(tmp_path):
    from gltf_validator import assert_valid

    from bumpkit.io.gltf_write import write_glb
    from bumpkit.io.meshio import load_mesh
    from bumpkit.mesh.tangents import primitive_tangents

    prim, _, _ = _morphed_sphere()
    out, _ = primitive_tangents(prim)
    path = tmp_path / "morph.glb"
    write_glb(path, [out])
    assert_valid(path)                          # 0 errors, 0 warnings
    back = load_mesh(path).primitives[0]
    np.testing.assert_array_equal(back.targets[0]["TANGENT"], out.targets[0]["TANGENT"])


@pytest.mark.parametrize("label, bad", [("POSITION", "nan"), ("NORMAL", "count")])
def test_bad_morph_targets_are_one_line_errors(label, bad):
    from bumpkit.mesh.tangents import primitive_tangents

    prim, _, _ = _morphed_sphere()
    d = prim.targets[0][label].copy()
    if bad == "nan":
        d[5, 1] = np.nan
    else:
        d = d[:-1]
    prim.targets[0][label] = d
    with pytest.raises(InputError, match=f"sphere: morph target 0 {label} ") as err:
        primitive_tangents(prim, where="sphere")
    assert "\n" not in str(err.value)


# ------------------------------------------------------------------ quantised inputs

def test_khr_mesh_quantization_input_reads_dequantised(fixtures_dir, tmp_path):
    """glTF-Transform's ``quantize`` (its defaults: 14-bit positions, 10-bit normals, 12-bit
    UVs) stores positions and normals as normalised shorts and UVs as normalised unsigned
    shorts, with the dequantisation (scale, offset) on the node (KHR_mesh_quantization).
    Read back, the node's matrix applied, every attribute equals the original within its
    quantisation step, and ``bumpkit tangents`` writes a
    validator-clean file whose tangents, mapped to world space, agree with the original
    asset's stored MikkTSpace tangents (up to what 16-bit UVs move on tiny triangles)."""
    import subprocess

    from conftest import NODE_TOOLS
    from gltf_validator import assert_valid

    from bumpkit.cli import main
    from bumpkit.io.meshio import load_mesh

    tool = NODE_TOOLS / "node_modules" / ".bin" / "gltf-transform"
    if not tool.exists():
        pytest.fail("gltf-transform is required: run `npm ci --prefix tools/node`")
    src = fixtures_dir / "gltf" / "NormalTangentMirrorTest.glb"
    quantised = tmp_path / "q.glb"
    subprocess.run([str(tool), "quantize", str(src), str(quantised)], check=True, capture_output=True)
    orig = load_mesh(src).primitives[0]
    qfile = load_mesh(quantised)
    q = qfile.primitives[0]
    matrix = qfile.instances[0].matrix
    world = q.positions.astype(np.float64) @ matrix[:3, :3].T + matrix[:3, 3]
    extent = np.ptp(orig.positions, axis=0).max()
    assert np.abs(world - orig.positions).max() <= extent / 2 ** 13
    assert np.abs(q.normals - orig.normals).max() <= 2 / 2 ** 9
    assert np.abs(q.uvs - orig.uvs).max() <= 1 / 2 ** 11
    out = tmp_path / "q_tangents.glb"
    assert main(["tangents", str(quantised), "-o", str(out)]) == 0
    assert_valid(out)
    t = load_mesh(out).primitives[0].tangents
    stored = orig.tangents
    world_t = t[:, :3].astype(np.float64) @ matrix[:3, :3].T       # uniform scale: a direction
    dev = np.degrees(np.arccos(np.clip(np.sum(world_t * stored[:, :3], axis=1)
                                       / np.linalg.norm(world_t, axis=1), -1, 1)))
    # 12-bit UVs and 10-bit normals move the frames themselves: 0.46 deg median here
    assert np.median(dev) < 1.0 and np.percentile(dev, 90) < 3.0, (np.median(dev), dev.max())
    np.testing.assert_array_equal(t[:, 3], stored[:, 3])


def test_meshopt_compressed_input_is_decoded(fixtures_dir, tmp_path, capsys):
    """EXT_meshopt_compression (glTF-Transform's ``meshopt``, a second encoder) is decoded on read:
    ``bumpkit tangents`` on the packed file gives the tangents it gives on the original, and
    writes plain glTF (the extension gone, the validator content)."""
    import subprocess

    from conftest import NODE_TOOLS
    from gltf_validator import assert_valid

    from scipy.spatial import cKDTree

    from bumpkit.cli import main
    from bumpkit.io.gltf_read import read_gltf
    from bumpkit.mesh.scene import scene_arrays

    tool = NODE_TOOLS / "node_modules" / ".bin" / "gltf-transform"
    if not tool.exists():
        pytest.fail("gltf-transform is required: run `npm ci --prefix tools/node`")
    original = fixtures_dir / "gltf" / "NormalTangentMirrorTest.glb"
    packed = tmp_path / "m.glb"
    subprocess.run([str(tool), "meshopt", str(original), str(packed)], check=True, capture_output=True)
    assert b"EXT_meshopt_compression" in packed.read_bytes()[:4096]
    for name, src in (("plain.glb", original), ("out.glb", packed)):
        assert main(["tangents", str(src), "-o", str(tmp_path / name)]) == 0
    capsys.readouterr()
    plain, out = scene_arrays(read_gltf(tmp_path / "plain.glb")), scene_arrays(read_gltf(tmp_path / "out.glb"))
    assert "EXT_meshopt_compression" not in (read_gltf(tmp_path / "out.glb").document.extensionsUsed or [])
    assert_valid(tmp_path / "out.glb")
    assert len(out.triangles) == len(plain.triangles)
    # glTF-Transform quantises before compressing: the frames agree within its quantisation
    _, match = cKDTree(np.concatenate([plain.positions, plain.uvs], 1)).query(
        np.concatenate([out.positions, out.uvs], 1))
    cos = np.einsum("ij,ij->i", out.tangents[:, :3], plain.tangents[match, :3])
    assert np.median(np.degrees(np.arccos(np.clip(cos, -1, 1)))) < 1.0


def test_meshes_past_the_ports_int_corner_names_are_an_input_error(monkeypatch):
    """The port refuses more than 2^29 triangles (the reference's int corner index) with a
    ValueError; the public functions say it first, as one InputError line (here with the
    bound lowered to a mesh of a few triangles)."""
    p, n, uv, t = meshgen.quad()
    assert len(t) == 2
    monkeypatch.setattr(compute, "MAX_TRIANGLES", 1)
    with pytest.raises(InputError, match="at most 1 triangles"):
        compute.corner_tangents(p, n, uv, t)
