"""Random fuzzer for the bake's library entry point: random small meshes and options into
``bake_maps``; every call gives finite maps of the asked shapes or one InputError.

Each case draws LOW and HIGH from generators meant to reach the kernels' edges (grids,
spheres, triangle soups with UVs outside the unit square or piled on one texel, degenerate
and far-off triangles, stray vertices, coordinates from 1e-20 to 1e30) and draws every
option (maps, size 1..48, samples, distances, cages, padding, projection, tangents, groups'
names). A case fails when ``bake_maps`` raises anything but :class:`InputError` (or an
InputError of more than one line), or returns a map that is not finite, of the wrong shape,
or outside its range (unit normals, AO in [0, 1]). The bake's C kernels (texels.c, bake.c,
dilate.c, rays.c) run on every case, and the UV rasteriser once more on its own (LOW's UVs at
a random image size and sample offset: each covered texel's weights must give its sample
point back).

    python tools/fuzz_bake.py [--seed 0] [--iterations 300] [--seconds S] [--module PATH]

``--module`` loads another build of ``bumpkit._native`` first, e.g. one made with
``-fsanitize=address,undefined`` (run python with the sanitizer runtimes preloaded:
``LD_PRELOAD="$(gcc -print-file-name=libasan.so) $(gcc -print-file-name=libubsan.so)"``).
"""

from __future__ import annotations

import argparse
import sys
import traceback
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from fuzzlib import add_budget_arguments, run_cases, use_native  # noqa: E402  (tools/, the script's folder)

MAPS = ("normal", "ao", "height", "object-normal", "curvature", "thickness", "position", "bent-normal", "id",
        "vertex-color")


def _scale(rng) -> float:
    return float(10.0 ** rng.choice([-20, -6, -2, 0, 0, 0, 0, 1, 3, 8, 30]))


def random_mesh(rng, with_uvs: bool, name: str):
    from bumpkit.mesh.meshgen import quad, uv_sphere
    from bumpkit.mesh.model import Primitive

    kind = int(rng.integers(5))
    if kind == 0:
        pos, nrm, uv, tri = quad(2.0)
    elif kind == 1:
        pos, nrm, uv, tri = uv_sphere(int(rng.integers(3, 9)), int(rng.integers(3, 13)))
    else:  # a soup
        m = int(rng.integers(1, 40))
        pos = rng.standard_normal((3 * m, 3))
        if kind == 3:  # piled: many triangles in one small region of UV space
            uv = 0.5 + rng.uniform(-1e-3, 1e-3, (3 * m, 2))
        else:
            uv = rng.uniform(-0.5, 2.5, (3 * m, 2)) if rng.random() < 0.1 else rng.uniform(0, 1, (3 * m, 2))
        nrm = rng.standard_normal((3 * m, 3))
        tri = np.arange(3 * m).reshape(m, 3)
        if kind == 4 and m > 1:  # degenerate: repeated corners
            tri[: m // 2, 2] = tri[: m // 2, 1]
    pos = np.asarray(pos, np.float64) * _scale(rng) + rng.standard_normal(3) * _scale(rng) * (rng.random() < 0.3)
    nrm = np.asarray(nrm, np.float64)
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-30)
    nrm[np.linalg.norm(nrm, axis=1) < 0.5] = (0, 0, 1)
    tri = np.asarray(tri, np.int64)
    if rng.random() < 0.2:  # a stray vertex, or a far degenerate triangle
        far = rng.standard_normal(3) * float(10.0 ** rng.integers(3, 30))
        pos = np.concatenate([pos, [far, far, far + 1.0]])
        nrm = np.concatenate([nrm, [[0, 0, 1]] * 3])
        uv = np.concatenate([np.asarray(uv, np.float64), rng.uniform(0, 1, (3, 2))])
        if rng.random() < 0.5:
            tri = np.concatenate([tri, [[len(pos) - 3, len(pos) - 2, len(pos) - 3]]])
    pos = np.clip(pos, -3e38, 3e38).astype(np.float32)
    return Primitive(positions=pos, triangles=tri.astype(np.int32), normals=nrm.astype(np.float32),
                     uvs=np.asarray(uv, np.float32) if with_uvs else None, name=name,
                     colors=None if with_uvs else rng.uniform(0, 1, (len(pos), 4)).astype(np.float32))


def near_copy(rng, low, name: str):
    """HIGH as LOW moved a little along its normals and jittered (so most rays hit)."""
    from bumpkit.mesh.model import Primitive

    size = float(np.ptp(low.positions, axis=0).max()) or 1.0
    pos = low.positions + low.normals * np.float32(size * rng.uniform(-0.05, 0.05))
    pos = pos + rng.uniform(-1e-3, 1e-3, pos.shape).astype(np.float32) * np.float32(size)
    return Primitive(positions=pos.astype(np.float32), triangles=low.triangles, name=name,
                     colors=rng.uniform(0, 1, (len(pos), 4)).astype(np.float32))


def random_options(rng, extent: float):
    from bumpkit.bake.highpoly import BakeOptions

    maps = tuple(m for m in MAPS if rng.random() < 0.25) or ("normal",)
    distance = lambda: (None if rng.random() < 0.6 else  # noqa: E731
                        float(np.clip(extent * 10.0 ** rng.uniform(-3, 1), 1e-12, 1e12)))
    cage = rng.random()
    return BakeOptions(maps=maps, size=int(rng.integers(1, 49)), samples=int(rng.integers(1, 6)),
                       ray_front=distance(), ray_back=distance(), padding=int(rng.choice([0, 1, 4, -1])),
                       convention=str(rng.choice(["opengl", "directx"])), bits=int(rng.choice([8, 16, 32])),
                       ao_rays=int(rng.integers(1, 20)), ao_distance=distance(),
                       tangents=str(rng.choice(["mikktspace", "lengyel"])),
                       projection=str(rng.choice(["averaged", "mesh-normals"])),
                       cage_offset=float(10.0 ** rng.uniform(-4, 0)) if cage < 0.15 else None,
                       cage_share=float(rng.uniform(0.001, 0.5)) if 0.15 <= cage < 0.25 else None,
                       match=str(rng.choice(["auto", "none", "none", "none", "names"])), seed=int(rng.integers(1000)),
                       curvature_distance=distance(), thickness_distance=distance())


def check_raster(rng, uvs: np.ndarray, triangles: np.ndarray) -> str | None:
    """The one UV rasteriser (texels.c) on its own, at a random (H, W) and offset: each covered
    texel's weights put together its triangle's corners at the texel's sample point."""
    from bumpkit.bake.texels import rasterize_pass

    h, w = int(rng.integers(1, 70)), int(rng.integers(1, 70))
    offset = (float(rng.uniform(0, 1)), float(rng.uniform(0, 1)))
    ps = rasterize_pass(uvs, triangles, (h, w), offset, count_overlap=True, threads=int(rng.integers(1, 3)))
    hit = np.flatnonzero(ps.triangle >= 0)
    if ps.covered != len(hit) or (ps.triangle >= len(triangles)).any() or not np.isfinite(ps.bary[hit]).all():
        return f"rasteriser: {ps.covered} covered for {len(hit)} texels, or a bad triangle or weight ({h}x{w})"
    corners = np.asarray(uvs, np.float64)[np.asarray(triangles)[ps.triangle[hit]]]  # (k, 3, 2)
    point = np.einsum("kc,kcd->kd", ps.bary[hit].astype(np.float64), corners)
    row, col = np.divmod(hit, w)
    expected = np.stack([(col + offset[0]) / w, 1.0 - (row + offset[1]) / h], axis=1)
    scale = np.abs(corners).max(axis=(1, 2)) + 1.0
    if len(hit) and (np.abs(point - expected).max(axis=1) / scale).max() > 1e-4:
        return f"rasteriser: weights that do not give the sample point back ({h}x{w}, offset {offset})"
    return None


def check(rng, refused: list) -> str | None:
    """One case; None when it held, else what went wrong (a refusal's message goes to ``refused``)."""
    from bumpkit.bake.highpoly import bake_maps
    from bumpkit.errors import InputError

    low = random_mesh(rng, with_uvs=True, name=str(rng.choice(["part_low", "part_low", "x_low", "LOW"])))
    names = lambda: str(rng.choice(["part_high", "part_high", "y_high", "HIGH"]))  # noqa: E731
    high = [near_copy(rng, low, names()) if rng.random() < 0.6 else random_mesh(rng, with_uvs=False, name=names())
            for _ in range(int(rng.integers(1, 3)))]
    opts = random_options(rng, float(np.ptp(low.positions.astype(np.float64), axis=0).max()) or 1.0)
    problem = check_raster(rng, low.uvs, low.triangles)
    if problem:
        return problem
    try:
        r = bake_maps(low, high, opts, threads=int(rng.integers(1, 3)))
    except InputError as exc:
        refused.append(str(exc))
        return None if "\n" not in str(exc) else f"a multi-line InputError: {exc!s:.300}"
    except Exception:  # noqa: BLE001 - the fuzzer reports any other exception
        return f"{opts}\n{traceback.format_exc()}"
    size = opts.size
    maps = {"normal": r.normal, "object-normal": r.object_normal, "height": r.height, "ao": r.ao, **r.extra}
    for name in opts.maps:
        m = maps.get(name)
        if m is None or m.shape[:2] != (size, size) or not np.isfinite(m).all():
            return f"{name}: missing, of shape {None if m is None else m.shape}, or not finite ({opts})"
        if name in ("normal", "object-normal", "bent-normal"):
            length = np.linalg.norm(m[r.baked], axis=-1)
            if length.size and np.abs(length - 1).max() > 1e-3:
                return f"{name}: a baked vector of length {length.min()} .. {length.max()} ({opts})"
        elif name != "height" and m.size and (m.min() < 0 or m.max() > 1):
            return f"{name}: values {m.min()} .. {m.max()} outside [0, 1] ({opts})"
    if not (np.isfinite(r.ray_front) and np.isfinite(r.ray_back) and np.isfinite(r.ao_distance)):
        return f"distances not finite: {r.ray_front}, {r.ray_back}, {r.ao_distance}"
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_budget_arguments(ap, iterations=300)
    ap.add_argument("--module", default=None, help="another build of bumpkit._native")
    args = ap.parse_args(argv)
    if args.module:
        use_native(args.module)
        from bumpkit.bake import highpoly

        print(f"bumpkit._native from {highpoly._native.__file__}")
    import warnings

    warnings.simplefilter("ignore")
    rng = np.random.default_rng(args.seed)
    refused = []
    i, failures, seconds = run_cases(args, lambda _: check(rng, refused))
    print(f"{i} bakes ({i - len(refused)} baked, {len(refused)} refused) in {seconds:.1f} s, "
          f"seed {args.seed}: {failures} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
