"""The MikkTSpace port against the reference implementation run on the same arrays.

The reference is the npm ``mikktspace`` package (WASM build of the Rust port of
mikktspace.c), run through node on the unindexed corner list. Two levels:

* the port's raw per-corner output (before bumpkit repairs anything) equals the
  reference's on every corner, zero vectors and defaults included;
* bumpkit's final tangents are within 0.05 degrees of the reference, with identical
  w, on every corner where the reference computed a valid unit tangent, and every
  other corner gets a valid frame and is counted in ``n_repaired``.
"""

import numpy as np
import pytest

from bumpkit.mesh import meshgen
from bumpkit.mesh.tangents.mikktspace import corner_frames
from bumpkit.mesh.tangents.compute import corner_tangents

from conftest import FIXTURES
from mikktspace_ref import available, reference_corner_tangents



@pytest.fixture(autouse=True)
def _reference_is_installed():
    # the comparisons are the point of this file: a missing reference fails, never skips
    reason = available()
    if reason is not None:
        pytest.fail(reason)

MAX_DEVIATION_DEG = 0.05


def _angle_deg(a, b):
    a = np.asarray(a, np.float64)
    b = np.asarray(b, np.float64)
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1)))


def _spot():
    from bumpkit.mesh.geometry import vertex_normals
    from bumpkit.io.meshio import load_mesh

    p = load_mesh(FIXTURES / "meshes" / "spot_triangulated.obj").primitives[0]
    return p.positions, vertex_normals(p.positions, p.triangles), p.uvs, p.triangles


def _mirror_test():
    from bumpkit.io.meshio import load_mesh

    p = load_mesh(FIXTURES / "gltf" / "NormalTangentMirrorTest.glb").primitives[0]
    return p.positions, p.normals, p.uvs, p.triangles


def _collapsed_cluster():
    """A height field plus 300 triangles collapsed onto one of its vertices with random
    UVs: one weld leaf with 900+ corners of many classes (the large-leaf path)."""
    p, n, uv, t = meshgen.height_field(12, 10)
    rng = np.random.default_rng(4)
    k = 900
    p2 = np.repeat(p[40:41], k, axis=0)
    n2 = np.repeat(n[40:41], k, axis=0)
    uv2 = np.round(rng.random((k, 2)) * 8).astype(np.float32) / 8   # repeats on purpose
    t2 = len(p) + np.arange(k).reshape(-1, 3)
    return (np.concatenate([p, p2]), np.concatenate([n, n2]), np.concatenate([uv, uv2]),
            np.concatenate([t, t2]).astype(np.int32))


MESHES = {
    "spot_triangulated.obj": _spot,
    "NormalTangentMirrorTest.glb": _mirror_test,
    "uv_sphere": lambda: meshgen.uv_sphere(24, 48),
    # a single shared pole vertex: a 48-triangle fan whose tangents point every way,
    # and the vertex whose edges the reference's sort leaves in its unsorted last run
    "uv_sphere_shared_poles": lambda: meshgen.uv_sphere(24, 48, shared_poles=True),
    "height_field": lambda: meshgen.height_field(40, 30),
    "height_field_mirrored_uv": lambda: meshgen.height_field(40, 30, mirrored_uv=True),
    "zero_area_uv": meshgen.zero_area_uv,
    "slivers": meshgen.slivers,
    "repeated_positions": meshgen.repeated_positions,
    "nonmanifold_fan": meshgen.nonmanifold_fan,
    "all_degenerate": meshgen.all_degenerate,
    "collapsed_cluster": _collapsed_cluster,
    "random_soup_0": lambda: meshgen.random_soup(seed=0),
    "random_soup_1": lambda: meshgen.random_soup(400, 150, seed=1, degenerate_fraction=0.4),
    "random_soup_2": lambda: meshgen.random_soup(300, 60, seed=2),
    # the benchmark's scan-like mesh, small: irregular valence, collapsed points,
    # mirrored and lattice-snapped UV islands
    "scan_like": lambda: meshgen.scan_like(3000, seed=3, charts=4),
}


@pytest.fixture(scope="module")
def runs():
    """Each mesh with the reference's corner tangents, computed once."""
    cache = {}

    def get(name):
        if name not in cache:
            mesh = MESHES[name]()
            ref, _ = reference_corner_tangents(*mesh)
            cache[name] = mesh, ref
        return cache[name]
    return get


def _reference_valid(ref, normals, triangles):
    n = np.asarray(normals, np.float64)[triangles]
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-30)
    t = ref[..., :3].astype(np.float64)
    length = np.linalg.norm(t, axis=-1)
    return (np.abs(length - 1) < 1e-3) & (np.abs(np.sum(t * n, axis=-1)) < 1e-3) \
        & np.isin(ref[..., 3], (-1.0, 1.0))


@pytest.mark.parametrize("name", MESHES)
def test_raw_port_output_equals_the_reference_on_every_corner(name, runs):
    mesh, ref = runs(name)
    fr = corner_frames(*mesh)
    np.testing.assert_array_equal(fr.tangent, ref[..., :3])
    np.testing.assert_array_equal(np.where(fr.orient, 1.0, -1.0), ref[..., 3])


@pytest.mark.parametrize("name", MESHES)
def test_final_tangents_match_the_reference_where_it_is_valid(name, runs):
    mesh, ref = runs(name)
    positions, normals, uvs, triangles = mesh
    ct = corner_tangents(*mesh)
    fr = corner_frames(*mesh)
    # corners the reference computed (not its default frame) with a valid unit tangent
    valid = _reference_valid(ref, normals, triangles) & fr.reached
    if name not in ("all_degenerate", "collapsed_cluster"):
        assert valid.mean() > 0.5
    dev = _angle_deg(ct.tangents[..., :3][valid], ref[..., :3][valid])
    assert dev.max(initial=0.0) <= MAX_DEVIATION_DEG, f"max deviation {dev.max():.4f} deg"
    np.testing.assert_array_equal(ct.tangents[..., 3][valid], ref[..., 3][valid])
    # everything else was rebuilt and counted
    assert ct.n_repaired == int((~valid).sum())


def test_mirror_test_asset_matches_its_stored_tangents():
    """Khronos's NormalTangentMirrorTest ships MikkTSpace tangents in glTF's convention."""
    from bumpkit.io.meshio import load_mesh

    p = load_mesh(FIXTURES / "gltf" / "NormalTangentMirrorTest.glb").primitives[0]
    assert p.tangents is not None
    ct = corner_tangents(p.positions, p.normals, p.uvs, p.triangles)
    stored = p.tangents[p.triangles]
    dev = _angle_deg(ct.tangents[..., :3], stored[..., :3])
    assert dev.max() <= 0.1, f"max deviation from stored tangents {dev.max():.4f} deg"
    # w in the file is glTF's; ours is too, without any flip (UVs are v-up internally)
    np.testing.assert_array_equal(ct.tangents[..., 3], stored[..., 3])
    assert (stored[..., 3] == -1).any() and (stored[..., 3] == 1).any()


def _collapsed_mesh():
    """Every triangle has two equal corner positions: nothing for MikkTSpace to work with."""
    p, n, uv, t = meshgen.all_degenerate(9)
    keep = [k for k in range(len(t)) if k % 3 != 2]
    return p, n, uv, t[keep]


def test_every_triangle_degenerate():
    mesh = _collapsed_mesh()
    try:
        ref, _ = reference_corner_tangents(*mesh)
    except RuntimeError:        # the reference crashes here (REFERENCE.md section 2)
        ref = None
    fr = corner_frames(*mesh)
    assert not fr.reached.any()                        # default frame everywhere
    if ref is not None:
        np.testing.assert_array_equal(fr.tangent, ref[..., :3])
    ct = corner_tangents(*mesh)
    assert ct.n_repaired == ct.tangents.shape[0] * 3
    t = ct.tangents
    assert np.isfinite(t).all() and np.isin(t[..., 3], (-1.0, 1.0)).all()
    np.testing.assert_allclose(np.linalg.norm(t[..., :3], axis=-1), 1.0, atol=1e-6)


def _fuzz_mesh(seed):
    """A height field or sphere mangled the ways real assets are: UV seams (vertices
    duplicated with other UVs), mirrored islands, flipped winding, duplicated
    triangles (non-manifold edges), collapsed triangles, zero-area UVs and positions
    snapped to a coarse grid so exact coincidences happen."""
    rng = np.random.default_rng(seed)
    if seed % 2:
        p, n, uv, t = meshgen.uv_sphere(6, 10, shared_poles=bool(seed % 4 == 1))
    else:
        p, n, uv, t = meshgen.height_field(8, 6, mirrored_uv=bool(seed % 4 == 0))
    p, n, uv, t = p.copy(), n.copy(), uv.copy(), t.astype(np.int64)
    m = len(t)
    # seams: give some corners their own vertex with a shifted UV
    for _ in range(m // 4):
        f, k = rng.integers(m), rng.integers(3)
        v = t[f, k]
        p = np.vstack([p, p[v]])
        n = np.vstack([n, n[v]])
        uv = np.vstack([uv, uv[v] + rng.normal(0, 0.05, 2).astype(np.float32)])
        t[f, k] = len(p) - 1
    # mirrored UVs on some triangles (their own copies of the corners)
    for f in rng.choice(m, m // 6, replace=False):
        base = len(p)
        p = np.vstack([p, p[t[f]]])
        n = np.vstack([n, n[t[f]]])
        uv = np.vstack([uv, uv[t[f]] * [-1, 1] + [1, 0]])
        t[f] = base + np.arange(3)
    flip = rng.random(m) < 0.05
    t[flip] = t[flip][:, ::-1]
    dup = t[rng.choice(m, 4, replace=False)]
    t = np.vstack([t, dup])
    collapse = rng.choice(len(t), 3, replace=False)
    t[collapse, 1] = t[collapse, 0]
    zero_uv = rng.choice(len(t), 3, replace=False)
    uv[t[zero_uv, 2]] = uv[t[zero_uv, 0]]
    p = np.round(p * 64) / 64
    return p.astype(np.float32), n.astype(np.float32), uv.astype(np.float32), t.astype(np.int32)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(8))
def test_fuzz_against_the_reference(seed):
    mesh = _fuzz_mesh(seed)
    ref, _ = reference_corner_tangents(*mesh)
    fr = corner_frames(*mesh)
    np.testing.assert_array_equal(fr.tangent, ref[..., :3])
    np.testing.assert_array_equal(np.where(fr.orient, 1.0, -1.0), ref[..., 3])
    ct = corner_tangents(*mesh)
    valid = _reference_valid(ref, mesh[1], mesh[3]) & fr.reached
    dev = _angle_deg(ct.tangents[..., :3][valid], ref[..., :3][valid])
    assert dev.max(initial=0.0) <= MAX_DEVIATION_DEG
    np.testing.assert_array_equal(ct.tangents[..., 3][valid], ref[..., 3][valid])
    assert ct.n_repaired == int((~valid).sum())


MIKK_NON_FINITE = r"""
import numpy as np
from bumpkit.mesh.tangents.mikktspace import corner_frames
P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.float32)
N = np.tile(np.float32([0, 0, 1]), (4, 1))
UV = P[:, :2].copy()
tri = np.array([[0, 1, 2], [1, 3, 2]])
for what, value in (("positions", np.inf), ("positions", -np.inf), ("positions", np.nan), ("normals", np.inf),
                    ("uvs", np.nan)):
    arrays = {"positions": P.copy(), "normals": N.copy(), "uvs": UV.copy()}
    arrays[what][3, 0] = value
    try:
        corner_frames(arrays["positions"], arrays["normals"], arrays["uvs"], tri)
    except ValueError as exc:
        assert str(exc) == f"mikktspace: {what} contain NaN or Inf (vertex 3)", exc
    else:
        raise AssertionError(f"{what} {value} accepted")
print("ok")
"""


def test_the_native_entry_point_refuses_non_finite_input_instead_of_hanging():
    # internal API (compute_tangents validates first), but it must refuse or finish: with an
    # infinite position its welding stage never ended (a child process: a hang fails the test)
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", MIKK_NON_FINITE], capture_output=True, text=True, timeout=60,
                          check=False)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-2000:]
