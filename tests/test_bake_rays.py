"""The bake's two C kernels against brute force: the UV rasteriser (which triangle, which
weights, per sub-texel sample) and Embree's nearest hits and occlusion (Moller-Trumbore
over every triangle, in float64)."""

import numpy as np
import pytest

from bumpkit.bake.rays import RayScene
from bumpkit.bake.texels import EDGE_EPS, INTERIOR_EPS, rasterize_pass, sample_offsets
from bumpkit.mesh.meshgen import uv_sphere
from bumpkit.mesh.uvraster import rasterize_coverage


def brute_raster(uv, tri, size, offset):
    """Every texel's sample against every triangle: the lowest-numbered one containing it."""
    h, w = size
    col, row = np.meshgrid(np.arange(w), np.arange(h))
    x = (col + offset[0]).ravel()
    y = (row + offset[1]).ravel()
    px, py = uv[:, 0] * w, (1.0 - uv[:, 1]) * h
    triangle = np.full(h * w, -1)
    bary = np.zeros((h * w, 3))
    inside_count = np.zeros(h * w, int)
    for k, (a, b, c) in enumerate(tri):
        ax, ay, bx, by, cx, cy = px[a], py[a], px[b], py[b], px[c], py[c]
        area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        if area == 0:
            continue
        wb = ((x - ax) * (cy - ay) - (y - ay) * (cx - ax)) / area
        wc = ((bx - ax) * (y - ay) - (by - ay) * (x - ax)) / area
        wa = 1.0 - wb - wc
        inside = (wa > -EDGE_EPS) & (wb > -EDGE_EPS) & (wc > -EDGE_EPS)
        inside_count += (wa > INTERIOR_EPS) & (wb > INTERIOR_EPS) & (wc > INTERIOR_EPS)
        new = inside & (triangle < 0)
        triangle[new] = k
        bary[new] = np.stack([wa, wb, wc], axis=1)[new]
    return triangle, bary, int((inside_count >= 2).sum())


@pytest.mark.parametrize("seed", [0, 1])
def test_rasteriser_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    uv = rng.random((60, 2)) * 1.2 - 0.1  # some corners outside the unit square
    tri = rng.integers(0, 60, (80, 3))
    size = (37, 53)
    for offset in sample_offsets(4):
        got = rasterize_pass(uv, tri, size, offset, count_overlap=True)
        triangle, bary, overlapping = brute_raster(uv, tri, size, offset)
        np.testing.assert_array_equal(got.triangle, triangle)
        covered = triangle >= 0
        np.testing.assert_allclose(got.bary[covered], bary[covered], atol=1e-6)
        assert got.overlapping == overlapping > 0
        assert got.covered == covered.sum()


def brute_coverage(uv, tri, width, height):
    """Every texel centre against every triangle: how many contain it by more than 1e-9
    in each weight (the atlas checks' rule), weights as ratios of signed areas."""
    px, py = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    x, y = uv[:, 0] * width, uv[:, 1] * height
    count = np.zeros((height, width), int)
    for a, b, c in tri:
        area = (x[b] - x[a]) * (y[c] - y[a]) - (y[b] - y[a]) * (x[c] - x[a])
        if area == 0:
            continue
        w0 = ((x[b] - px) * (y[c] - py) - (y[b] - py) * (x[c] - px)) / area
        w1 = ((x[c] - px) * (y[a] - py) - (y[c] - py) * (x[a] - px)) / area
        count += (w0 > 1e-9) & (w1 > 1e-9) & (1.0 - w0 - w1 > 1e-9)
    return count


@pytest.mark.parametrize("seed", [0, 1])
def test_coverage_counts_match_brute_force(seed):
    """The atlas checks' coverage comes from the bake's rasteriser: the same counts as the
    direct edge-function test, shared edges through texel centres counting for neither."""
    rng = np.random.default_rng(seed)
    # a grid of quads whose shared edges pass through texel centres, and random triangles
    g = np.stack(np.meshgrid(np.arange(5), np.arange(5)), -1).reshape(-1, 2) * (4 / 40) + 0.5 / 40
    quads = [(i * 5 + j, i * 5 + j + 1, i * 5 + j + 6, i * 5 + j + 5) for i in range(4) for j in range(4)]
    grid_tri = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    uv = np.concatenate([g, rng.random((60, 2)) * 1.2 - 0.1])
    tri = np.concatenate([grid_tri, 25 + rng.integers(0, 60, (80, 3))])
    got = rasterize_coverage(uv, tri, 40, 40)
    want = brute_coverage(uv, tri, 40, 40)
    np.testing.assert_array_equal(got, want)
    assert want.max() >= 2 and (want[:20, :20] == 0).any()  # overlaps, and edges on centres uncounted
    # the grid alone: a valid atlas covers no texel twice
    assert rasterize_coverage(uv, grid_tri, 40, 40).max() == 1


def brute_hits(pos, tri, origins, dirs, tfar):
    """Nearest hit in [0, tfar] of each ray: (triangle or -1, t)."""
    a, b, c = (pos[tri[:, i]].astype(np.float64) for i in range(3))
    e1, e2 = b - a, c - a
    best_t = np.full(len(origins), np.inf)
    best = np.full(len(origins), -1)
    for k in range(len(tri)):
        pvec = np.cross(dirs, e2[k])
        det = pvec @ e1[k]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / det
            s = origins - a[k]
            u = (s * pvec).sum(1) * inv
            q = np.cross(s, e1[k])
            v = (dirs * q).sum(1) * inv
            t = (q @ e2[k]) * inv
        ok = (np.abs(det) > 1e-12) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= tfar) & (t < best_t)
        best_t[ok] = t[ok]
        best[ok] = k
    return best, best_t


def test_nearest_hits_and_occlusion_match_brute_force():
    pos, _, _, tri = uv_sphere(8, 16)
    rng = np.random.default_rng(3)
    k = 400
    origins = rng.normal(size=(k, 3)) * 0.4
    dirs = rng.normal(size=(k, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    tfar = rng.uniform(0.2, 2.0, k)
    scene = RayScene(pos, tri)
    hits = scene.intersect(origins, dirs, tfar)
    want_tri, want_t = brute_hits(pos, tri, origins, dirs, tfar)
    hit = want_tri >= 0
    assert 0.2 < hit.mean() < 1.0
    np.testing.assert_array_equal(hits.hit, hit)
    np.testing.assert_allclose(hits.t[hit], want_t[hit], atol=1e-5)
    same = hits.triangle[hit] == want_tri[hit]
    assert same.mean() > 0.99  # others: hits on an edge, given to either triangle
    # the reported (u, v) give the hit point
    a, b, c = (pos[tri[hits.triangle[hit], i]] for i in range(3))
    u, v = hits.u[hit, None], hits.v[hit, None]
    point = (1 - u - v) * a + u * b + v * c
    np.testing.assert_allclose(point, origins[hit] + hits.t[hit, None] * dirs[hit], atol=1e-5)
    np.testing.assert_array_equal(scene.occluded(origins, dirs, tfar), hit)
    # the same answers from one thread
    one = RayScene(pos, tri, threads=1).intersect(origins, dirs, tfar)
    assert one.triangle.tobytes() == hits.triangle.tobytes() and one.t.tobytes() == hits.t.tobytes()


# Embree 4's structures as its public headers declare them (include/embree4/rtcore_ray.h,
# Embree 4.0 to 4.4: RTCRay, RTCHit and their packets of 8 under RTC_ALIGN(16) / RTC_ALIGN(32)),
# byte offsets of each field. RTCHit ends with instID[RTC_MAX_INSTANCE_LEVEL_COUNT] (and, with
# RTC_GEOMETRY_INSTANCE_ARRAY, instPrimID[...]): 32 or 48 bytes at one level; bumpkit's copy
# is padded past that (bumpkit/csrc/embree.h), so only a lower bound holds for its size.
EMBREE4_RAY = {"org_x": 0, "org_y": 4, "org_z": 8, "tnear": 12, "dir_x": 16, "dir_y": 20, "dir_z": 24,
               "time": 28, "tfar": 32, "mask": 36, "id": 40, "flags": 44}
EMBREE4_HIT = {"Ng_x": 0, "Ng_y": 4, "Ng_z": 8, "u": 12, "v": 16, "primID": 20, "geomID": 24, "instID": 28}
EMBREE4_LAYOUT = {
    "RTCRay": (48, EMBREE4_RAY),
    "RTCHit": (48, EMBREE4_HIT),  # at least
    "RTCRayHit": (96, {"ray": 0, "hit": 48}),  # at least
    "RTCRay8": (384, {k: 8 * v for k, v in EMBREE4_RAY.items()}),  # a lane's 4 bytes x 8
    "RTCHit8": (288, {k: 8 * v for k, v in EMBREE4_HIT.items()}),  # at least
    "RTCRayHit8": (672, {"ray": 0, "hit": 384}),  # at least
}


def test_the_embree_structures_have_embree4s_layout():
    from bumpkit import _native

    got = _native.embree_layout()
    assert got.keys() == EMBREE4_LAYOUT.keys()
    for name, (size, fields) in EMBREE4_LAYOUT.items():
        got_size, got_fields = got[name]
        assert got_fields == fields, name
        if name in ("RTCRay", "RTCRay8"):
            assert got_size == size, name
        else:  # room for more instance levels after the last field, never before
            assert got_size >= size, name
    # the packets' alignment (RTC_ALIGN(32)) puts the hit right after the 384-byte ray
    assert got["RTCRayHit"][0] % 16 == 0 and got["RTCRayHit8"][0] % 32 == 0


def test_the_embree_library_is_the_major_version_the_abi_declares():
    """The loaded library reports Embree 4 (rtcGetDeviceProperty), as the embreex pin promises."""
    from importlib import metadata

    from bumpkit import _native
    from bumpkit.bake.rays import load_embree

    load_embree()
    info = _native.embree_info()
    assert info["version"][0] == 4
    # embreex's version names the Embree it bundles (embreex 4.4.0.post1 ships Embree 4.4.0)
    wheel = tuple(int(x) for x in metadata.version("embreex").split(".")[:2])
    assert info["version"][:2] == wheel


FAKE_EMBREE = r"""
#include <stddef.h>
#include <sys/types.h>
static int device;
void *rtcNewDevice(const char *c) { (void)c; return &device; }
void rtcReleaseDevice(void *d) { (void)d; }
ssize_t rtcGetDeviceProperty(void *d, int p) { (void)d; return p == 1 ? MAJOR : p == 2 ? 1 : 0; }
int rtcGetDeviceError(void *d) { (void)d; return 0; }
#define STUB(name) void name(void) {}
STUB(rtcNewScene) STUB(rtcSetSceneFlags) STUB(rtcCommitScene) STUB(rtcReleaseScene) STUB(rtcNewGeometry)
STUB(rtcSetNewGeometryBuffer) STUB(rtcCommitGeometry) STUB(rtcAttachGeometry) STUB(rtcReleaseGeometry)
STUB(rtcIntersect1) STUB(rtcOccluded1) STUB(rtcIntersect8) STUB(rtcOccluded8)
"""


@pytest.mark.parametrize("major", [3, 5])
def test_a_library_of_another_major_version_is_refused(tmp_path, major):
    """A stand-in library with every entry point but another version: one line, no call made."""
    import shutil
    import subprocess
    import sys

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    src = tmp_path / "fake.c"
    src.write_text(FAKE_EMBREE)
    lib = tmp_path / "libembree_fake.so"
    subprocess.run([cc, "-shared", "-fPIC", f"-DMAJOR={major}", "-o", str(lib), str(src)], check=True)
    probe = ("import sys\nfrom bumpkit import _native\n"
             "try:\n    _native.embree_load(sys.argv[1])\n"
             "except OSError as e:\n    print(e)\n    sys.exit(3)\n")
    run = subprocess.run([sys.executable, "-c", probe, str(lib)], check=False, capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 3, run.stderr
    message = run.stdout.strip()
    assert "\n" not in message and f"is Embree {major}.1.0" in message and "embreex>=4.3,<5" in message


def test_threads_creating_scenes_at_once_share_one_device(tmp_path):
    """Scenes built by several threads at once, in a fresh process (no device yet): Embree
    is opened and its device made once, and every thread's scene answers as one built alone."""
    import subprocess
    import sys

    probe = tmp_path / "threads.py"
    probe.write_text(
        "import threading\nimport numpy as np\n"
        "from bumpkit import _native\nfrom bumpkit.bake.rays import RayScene\n"
        "from bumpkit.mesh.meshgen import uv_sphere\n"
        "pos, _, _, tri = uv_sphere(24, 48)\n"
        "rng = np.random.default_rng(0)\n"
        "o = rng.normal(size=(2000, 3)) * 0.3\nd = rng.normal(size=(2000, 3))\n"
        "d /= np.linalg.norm(d, axis=1, keepdims=True)\n"
        "n = 8\nbarrier = threading.Barrier(n)\nout = [None] * n\n"
        "def work(i):\n    barrier.wait()\n    s = RayScene(pos, tri, threads=1)\n"
        "    out[i] = s.intersect(o, d, 3.0).triangle.tobytes()\n"
        "ts = [threading.Thread(target=work, args=(i,)) for i in range(n)]\n"
        "[t.start() for t in ts]\n[t.join() for t in ts]\n"
        "alone = RayScene(pos, tri).intersect(o, d, 3.0).triangle.tobytes()\n"
        "assert all(x == alone for x in out)\n"
        "print(_native.embree_info()['devices'])\n")
    run = subprocess.run([sys.executable, str(probe)], check=False, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "1"
