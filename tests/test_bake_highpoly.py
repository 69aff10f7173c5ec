"""High-poly -> low-poly baking: maps decoded in the low-poly's MikkTSpace frame give the
high-poly's analytic normals back; AO matches a configuration with a closed form; padding,
determinism, warnings and bad input."""

import dataclasses

import numpy as np
import pytest

from bumpkit.bake.highpoly import DEFAULTS, BakeOptions, bake_maps, check_uv_depth
from bumpkit.bake.options import TRACE_ROWS
from bumpkit.bake.texels import rasterize_samples, sample_offsets
from bumpkit.errors import InputError
from bumpkit.maps.normalmap import decode_normals, encode_normals
from bumpkit.mesh.meshgen import quad
from bumpkit.mesh.model import Primitive

from bake_fixtures import displacement, exact_normal, mirrored_sphere, subdivide_displace

SIZE = 192


@pytest.fixture(scope="module")
def pair():
    low = mirrored_sphere()
    return low, subdivide_displace(low, 8)


@pytest.fixture(scope="module")
def baked(pair):
    low, high = pair
    return bake_maps(low, high, BakeOptions(maps=("normal", "height", "object-normal"), size=SIZE, samples=1,
                                            padding=4))


def centre_frames(result):
    """Per baked texel: flat index, and the low-poly P, N, T (unnormalised, interpolated) at its centre."""
    lp = result.low[0]
    ts = rasterize_samples(lp.uvs, lp.triangles, result.baked.shape)
    keep = result.baked.ravel()[ts.texel]
    c = lp.triangles[ts.triangle[keep]]
    b = ts.bary[keep].astype(np.float64)

    def interp(a):
        return np.einsum("kc,kcd->kd", b, np.asarray(a, np.float64)[c])

    return ts.texel[keep], interp(lp.positions), interp(lp.normals), interp(lp.tangents)


def mikktspace_decode(x, n, t):
    """The MikkTSpace per-pixel reconstruction, written out: B = w cross(N, T), normalize(xT + yB + zN)."""
    b = np.where(t[:, 3:] < 0, -1.0, 1.0) * np.cross(n, t[:, :3])
    v = x[:, :1] * t[:, :3] + x[:, 1:2] * b + x[:, 2:3] * n
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def angles_deg(a, b):
    return np.degrees(np.arccos(np.clip((a * b).sum(1), -1.0, 1.0)))


def exact_at_hits(result, texel, p, n):
    """The analytic normal at each texel's hit point p + height * unit(N)."""
    h = result.height.ravel()[texel].astype(np.float64)
    return exact_normal(p + h[:, None] * n / np.linalg.norm(n, axis=1, keepdims=True))


@pytest.mark.parametrize("bits, tol", [(32, 0.25), (16, 0.25), (8, 0.5)])
def test_tangent_map_decodes_to_the_analytic_normal(baked, bits, tol):
    texel, p, n, t = centre_frames(baked)
    image = encode_normals(baked.normal, bits)
    x = decode_normals(image).reshape(-1, 3)[texel].astype(np.float64)
    err = angles_deg(mikktspace_decode(x, n, t), exact_at_hits(baked, texel, p, n))
    assert len(err) > 0.5 * SIZE * SIZE * 0.5
    assert np.percentile(err, 99) <= tol, np.percentile(err, [50, 99, 100])


def test_mirrored_chart_is_baked_in_its_own_frame(baked):
    """The two halves carry w = +1 and w = -1; both decode correctly (no mirror seam)."""
    texel, p, n, t = centre_frames(baked)
    x = baked.normal.reshape(-1, 3)[texel].astype(np.float64)
    err = angles_deg(mikktspace_decode(x, n, t), exact_at_hits(baked, texel, p, n))
    for side in (t[:, 3] > 0, t[:, 3] < 0):
        assert side.sum() > 1000
        assert np.percentile(err[side], 99) <= 0.25
    # decoded with the handedness flipped, the mirrored side is wrong by far more
    flipped = t.copy()
    flipped[:, 3] *= -1
    bad = angles_deg(mikktspace_decode(x, n, flipped), exact_at_hits(baked, texel, p, n))
    assert np.percentile(bad, 50) > 3.0


def test_object_space_map_is_the_analytic_normal(baked):
    texel, p, n, _ = centre_frames(baked)
    for bits, tol in ((32, 0.25), (16, 0.25), (8, 0.5)):
        x = decode_normals(encode_normals(baked.object_normal, bits)).reshape(-1, 3)[texel].astype(np.float64)
        err = angles_deg(x, exact_at_hits(baked, texel, p, n))
        assert np.percentile(err, 99) <= tol, (bits, np.percentile(err, [50, 99, 100]))


def test_height_is_the_signed_distance_to_the_surface(baked):
    texel, p, n, _ = centre_frames(baked)
    nu = n / np.linalg.norm(n, axis=1, keepdims=True)
    q = p + baked.height.ravel()[texel][:, None] * nu
    d = q / np.linalg.norm(q, axis=1, keepdims=True)
    f, _ = displacement(d)
    # the hit lies on the high-poly's flat triangles: within their sagitta of the exact surface
    assert np.abs(np.linalg.norm(q, axis=1) - (1.0 + f)).max() < 2e-3
    lo, hi = baked.height_range
    assert lo < 0 < hi  # the relief rises above and sinks below the low surface


def test_supersampled_bake_still_matches(pair):
    low, high = pair
    r = bake_maps(low, high, BakeOptions(maps=("normal", "height"), size=SIZE, samples=4, padding=2))
    texel, p, n, t = centre_frames(r)
    x = r.normal.reshape(-1, 3)[texel].astype(np.float64)
    err = angles_deg(mikktspace_decode(x, n, t), exact_at_hits(r, texel, p, n))
    assert np.percentile(err, 99) <= 0.25
    assert r.rays > 3.5 * r.baked.sum()


def test_lengyel_bake_decoded_with_mikktspace_is_wrong(pair):
    """The unsynced workflow: the map only holds in the frame it was baked in."""
    low, high = pair
    r = bake_maps(low, high, BakeOptions(maps=("normal", "height"), size=96, samples=1, tangents="lengyel"))
    mikk = bake_maps(low, high, BakeOptions(maps=("normal",), size=96, samples=1))
    texel, p, n, t = centre_frames(mikk)
    x = r.normal.reshape(-1, 3)[texel].astype(np.float64)
    err = angles_deg(mikktspace_decode(x, n, t), exact_at_hits(r, texel, p, n))
    print(np.percentile(err, [50, 95, 99]))
    assert np.percentile(err, 95) > 0.5  # twice the accuracy bound a synced bake meets at p99


def test_sample_offsets_are_a_rook_pattern():
    for s in (1, 2, 4, 8, 16):
        o = sample_offsets(s)
        assert o.shape == (s, 2) and (o > 0).all() and (o < 1).all()
        assert len(np.unique(np.floor(o[:, 0] * s))) == s and len(np.unique(np.floor(o[:, 1] * s))) == s
    assert np.allclose(sample_offsets(1), [[0.5, 0.5]])


def slab(z, size, normal):
    s = size / 2
    p = np.array([[-s, -s, z], [s, -s, z], [s, s, z], [-s, s, z]], np.float32)
    t = np.array([[0, 1, 2], [0, 2, 3]] if normal > 0 else [[0, 2, 1], [0, 3, 2]], np.int32)
    return p, t


@pytest.mark.parametrize("gap, reach", [(0.5, 1.0), (0.3, 1.2), (0.5, 0.4)])
def test_ao_under_an_infinite_ceiling(gap, reach):
    """A point on a floor under a parallel ceiling at height d, AO rays of length R: a
    cosine-weighted direction at angle theta is blocked when d / cos(theta) < R, and
    P(cos theta > c) = 1 - c^2, so AO = min(1, (d / R)^2)."""
    pos, _, uv, tri = quad(2.0)
    low = Primitive(positions=pos, triangles=tri, normals=np.tile([0, 0, 1], (4, 1)).astype(np.float32), uvs=uv)
    fp, ft = slab(-1e-4, 400.0, +1)
    cp, ct = slab(gap, 400.0, -1)
    high = Primitive(positions=np.concatenate([fp, cp]), triangles=np.concatenate([ft, ct + 4]))
    r = bake_maps(low, high, BakeOptions(maps=("ao", "height"), size=8, samples=1, ao_rays=256,
                                         ao_distance=reach, ray_front=0.1, ray_back=0.1))
    assert r.baked.all()
    expected = min(1.0, (gap / reach) ** 2)
    assert np.abs(r.ao - expected).max() < 0.02, (r.ao.min(), r.ao.max(), expected)
    assert np.abs(r.height + 1e-4).max() < 1e-5


def layers(planes, size=40.0):
    """Horizontal-ish slabs z = a + b x, one per (a, b), facing +Z."""
    pos, tri = [], []
    for i, (a, b) in enumerate(planes):
        p, t = slab(0.0, size, +1)
        p[:, 2] = a + b * p[:, 0]
        pos.append(p)
        tri.append(t + 4 * i)
    return Primitive(positions=np.concatenate(pos), triangles=np.concatenate(tri))


@pytest.mark.parametrize("planes", [
    # six layers below the low surface, and a tilted one crossing it: rays that start on
    # the wrong side go on past several hits (and past the packet's round limit)
    [(-0.5, 0), (-0.4, 0), (-0.3, 0), (-0.2, 0), (-0.15, 0), (-0.1, 0), (0.05, 0.1)],
    # the mirror image: the stack above
    [(0.5, 0), (0.4, 0), (0.3, 0), (0.2, 0), (0.15, 0), (0.1, 0), (-0.05, 0.1)],
    # equally far above and below: the hit ahead wins
    [(0.2, 0), (-0.2, 0)],
    # a slope through the surface: the nearest side switches along x
    [(0.0, 0.3), (0.25, 0), (-0.25, 0)],
])
def test_height_is_the_nearest_layer(planes):
    """With several surfaces on the ray, the height is the one nearest to the low surface
    (ahead on ties), whichever side each ray starts from."""
    pos, _, uv, tri = quad(2.0)
    low = Primitive(positions=pos, triangles=tri, normals=np.tile([0, 0, 1], (4, 1)).astype(np.float32), uvs=uv)
    size = 48
    opts = BakeOptions(maps=("height",), size=size, samples=1, ray_front=1.0, ray_back=1.0, padding=0)
    r = bake_maps(low, layers(planes), opts, threads=1)
    assert r.baked.all()
    x = -1.0 + 2.0 * (np.arange(size) + 0.5) / size
    z = np.array([a + b * x for a, b in planes])  # (layers, W)
    best = np.argmin(np.abs(z) - 1e-9 * (z > 0), axis=0)  # nearest; ahead on ties
    expected = np.broadcast_to(z[best, np.arange(size)], (size, size))
    np.testing.assert_allclose(r.height, expected, atol=2e-6)
    again = bake_maps(low, layers(planes), opts, threads=2)
    assert again.height.tobytes() == r.height.tobytes()


def test_padding_fills_the_band(pair):
    from scipy import ndimage

    low, high = pair
    pad = 3
    r = bake_maps(low, high, BakeOptions(maps=("normal",), size=96, samples=1, padding=pad))
    dist = ndimage.distance_transform_cdt(~np.pad(r.baked, pad, mode="wrap"), metric="chessboard")[pad:-pad, pad:-pad]
    band = (dist > 0) & (dist <= pad)
    assert band.sum() > 100
    flat = np.all(r.normal == np.float32([0, 0, 1]), axis=2)
    assert not flat[band].any()  # every band texel holds a baked value ...
    values = {tuple(v) for v in r.normal[r.baked]}
    assert all(tuple(v) in values for v in r.normal[band])  # ... copied from a chart texel
    assert flat[dist > pad].all()
    full = bake_maps(low, high, BakeOptions(maps=("normal",), size=96, samples=1, padding=-1))
    assert not np.all(full.normal == np.float32([0, 0, 1]), axis=2).any()


def test_bake_is_deterministic(pair):
    low, high = pair
    opts = BakeOptions(maps=("normal", "ao", "height"), size=64, samples=2, ao_rays=8)
    a = bake_maps(low, high, opts, threads=1)
    b = bake_maps(low, high, opts, threads=2)
    for name in ("normal", "ao", "height"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name


def test_progress_reports_rows_as_they_finish_and_its_error_stops_the_bake(pair):
    # one C call traces every row; its calling thread reports the rows done every TRACE_ROWS
    low, high = pair
    opts = BakeOptions(maps=("normal",), size=1024, samples=1)
    seen = []
    bake_maps(low, high, opts, threads=2, progress=lambda done, total: seen.append((done, total)))
    done = [d for d, _ in seen]
    assert {t for _, t in seen} == {1024} and done[-1] == 1024
    assert done == sorted(done) and len(done) >= 2
    assert all(b - a >= TRACE_ROWS for a, b in zip(done[:-2], done[1:-1]))  # the last one: the rest

    class Stop(Exception):
        pass

    calls = []

    def stop(done, total):
        calls.append(done)
        raise Stop(done)

    with pytest.raises(Stop):
        bake_maps(low, high, opts, threads=2, progress=stop)
    assert len(calls) == 1 and TRACE_ROWS <= calls[0] < 1024  # the first report stopped the bake


def test_cage_bake_matches_the_normal_direction_bake(pair):
    low, high = pair
    cage = dataclasses.replace(low, positions=(low.positions * 1.15).astype(np.float32))
    opts = BakeOptions(maps=("normal",), size=64, samples=1)
    plain = bake_maps(low, high, opts)
    caged = bake_maps(low, high, opts, cage=cage)
    both = plain.baked & caged.baked
    assert both.sum() > 0.9 * plain.baked.sum()
    # on a sphere the cage direction (radial) and the interpolated normal nearly agree
    err = angles_deg(plain.normal[both].astype(np.float64), caged.normal[both].astype(np.float64))
    assert np.percentile(err, 95) < 1.0


def test_short_rays_warn_and_misses_are_padded(pair):
    low, high = pair
    r = bake_maps(low, high, BakeOptions(maps=("normal",), size=64, samples=1, ray_front=0.004, ray_back=0.004))
    assert r.missed_texels > 0 and r.miss_share > 0.02
    assert any("missed the high-poly" in w for w in r.warnings)
    missed = r.covered & ~r.baked
    assert not np.all(r.normal[missed] == np.float32([0, 0, 1]), axis=1).all()  # filled from neighbours
    assert np.isfinite(r.normal).all()


def test_overlapping_charts_warn(pair):
    low, high = pair
    stacked = low.uvs.copy()
    right = stacked[:, 0] > 0.5
    stacked[right, 0] = 1.0 - stacked[right, 0]  # mirror the second chart onto the first
    r = bake_maps(dataclasses.replace(low, uvs=stacked), high, BakeOptions(maps=("normal",), size=64, samples=1))
    assert r.overlapping_texels > 100
    assert any("overlap" in w for w in r.warnings)


def test_bad_input(pair):
    low, high = pair
    opts = BakeOptions(size=16, samples=1)
    with pytest.raises(InputError, match="no UVs"):
        bake_maps(dataclasses.replace(low, uvs=None), high, opts)
    nan = low.positions.copy()
    nan[3] = np.nan
    with pytest.raises(InputError, match="NaN"):
        bake_maps(dataclasses.replace(low, positions=nan), high, opts)
    with pytest.raises(InputError, match="NaN"):
        bake_maps(low, dataclasses.replace(high, positions=np.full_like(high.positions, np.nan)), opts)
    with pytest.raises(InputError, match="empty"):
        bake_maps(low, dataclasses.replace(high, triangles=np.zeros((0, 3), np.int32)), opts)
    with pytest.raises(InputError, match="empty"):
        bake_maps([], high, opts)
    with pytest.raises(InputError, match="topology"):
        bake_maps(low, high, opts, cage=high)
    for bad in (dict(size=0), dict(size=100000), dict(samples=0), dict(samples=10**6), dict(maps=("nope",)),
                dict(ray_front=-1.0), dict(ray_back=float("nan")), dict(padding=10**6), dict(ao_rays=0),
                dict(convention="up"), dict(bits=12), dict(tangents="other")):
        with pytest.raises(InputError):
            bake_maps(low, high, dataclasses.replace(opts, **bad))
    far = dataclasses.replace(high, positions=high.positions + np.float32(100))
    with pytest.raises(InputError, match="no ray hit"):
        bake_maps(low, far, BakeOptions(size=16, samples=1, ray_front=0.1))


def test_uvs_piled_over_the_whole_atlas_are_refused_quickly():
    """Every triangle's UVs spanning the texture: triangles x texels of rasterising, refused
    from the boxes before any of it."""
    rng = np.random.default_rng(0)
    m = 4000
    pos = rng.normal(size=(3 * m, 3)).astype(np.float32)
    uv = np.tile(np.array([[0, 0], [1, 0], [0, 1]], np.float32), (m, 1))
    tri = np.arange(3 * m).reshape(m, 3)
    low = Primitive(positions=pos, triangles=tri, uvs=uv)
    with pytest.raises(InputError, match=r"40\d\d times over \(at most 64\)"):
        bake_maps(low, low, BakeOptions(size=512, samples=1))
    # a few stacked charts (mirrored halves, a box's faces on one square) are fine
    ok = Primitive(positions=pos[:24], triangles=tri[:8], uvs=uv[:24])
    check_uv_depth(ok.uvs, ok.triangles, 512)


def test_defaults_are_the_documented_ones():
    assert DEFAULTS.size == 2048 and DEFAULTS.samples == 4 and DEFAULTS.padding == 16
    assert DEFAULTS.maps == ("normal",) and DEFAULTS.convention == "opengl" and DEFAULTS.tangents == "mikktspace"
