"""Benchmark bumpkit's tangent generation against the MikkTSpace reference.

Builds a ~1,000,000-triangle mesh with UVs, runs bumpkit's ``mikktspace`` and
``lengyel`` methods in-process, and the npm ``mikktspace`` reference (through node,
tools/node/mikktspace_ref.mjs) on the same corner arrays, and prints the times side by
side together with the deviation from the reference on that mesh.

    python tools/bench_tangents.py [--mesh sphere|height_field] [--repeat 3]

Needs ``npm ci --prefix tools/node`` for the reference column. Times are the best of
``--repeat`` runs after a full-size warm-up call. The reference's time is measured inside node around
``generateTangents`` only (no file I/O); bumpkit's includes input validation and the frame repair.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))


def _mesh(kind: str):
    from bumpkit.mesh import meshgen

    if kind == "sphere":
        return meshgen.uv_sphere(500, 1000)                # 998,000 triangles
    return meshgen.height_field(708, 708, mirrored_uv=True)  # 1,002,528 triangles


def _best(fn, repeat):
    times = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--mesh", choices=("sphere", "height_field"), default="sphere")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-reference", action="store_true", help="skip the npm reference")
    args = ap.parse_args(argv)

    from bumpkit.mesh import meshgen
    from bumpkit.mesh.tangents.compute import compute_tangents, corner_tangents

    mesh = _mesh(args.mesh)
    p, n, uv, tri = mesh
    print(f"mesh: {args.mesh}, {len(tri):,} triangles, {len(p):,} vertices; "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}")
    for method in ("mikktspace", "lengyel"):            # warm-up: compile / load caches,
        compute_tangents(*meshgen.quad(), method=method)  # start the thread pool, touch
        corner_tangents(*mesh, method=method)             # the allocator at full size

    rows = []
    t_mikk, ct = _best(lambda: corner_tangents(*mesh), args.repeat)
    rows.append(("bumpkit corner_tangents mikktspace", t_mikk))
    t, r = _best(lambda: compute_tangents(*mesh), args.repeat)
    rows.append(("bumpkit compute_tangents mikktspace (+ weld)", t))
    t_len, _ = _best(lambda: corner_tangents(*mesh, method="lengyel"), args.repeat)
    rows.append(("bumpkit corner_tangents lengyel", t_len))
    t, _ = _best(lambda: compute_tangents(*mesh, method="lengyel"), args.repeat)
    rows.append(("bumpkit compute_tangents lengyel (+ weld)", t))

    ref_s = None
    if not args.no_reference:
        from mikktspace_ref import available, reference_corner_tangents

        why = available()
        if why:
            print(f"reference skipped: {why}")
        else:
            t0 = time.perf_counter()
            ref, ms = reference_corner_tangents(*mesh)
            wall = time.perf_counter() - t0
            ref_s = ms / 1000.0
            rows.append(("npm mikktspace generateTangents (reference)", ref_s))
            rows.append(("npm mikktspace incl. node start + file I/O", wall))

    width = max(len(name) for name, _ in rows)
    print(f"{'':{width}}  seconds")
    for name, secs in rows:
        print(f"{name:{width}}  {secs:7.3f}")
    if ref_s is not None:
        print(f"speed-up mikktspace vs reference: {ref_s / t_mikk:.1f}x "
              f"(target >= 7x, and <= 2.0 s: {t_mikk:.2f} s)")
        t = ct.tangents.reshape(-1, 4).astype(np.float64)
        rr = ref.reshape(-1, 4).astype(np.float64)
        cross = np.linalg.norm(np.cross(t[:, :3], rr[:, :3]), axis=1)
        dev = np.degrees(np.arctan2(cross, np.sum(t[:, :3] * rr[:, :3], axis=1)))
        print(f"deviation from reference: max {dev.max():.2e} deg, mean {dev.mean():.2e} deg, "
              f"w mismatches {int((t[:, 3] != rr[:, 3]).sum())}, n_repaired {ct.n_repaired}")
    print(f"lengyel: {t_len:.3f} s (target <= 0.5 s); vertices out {len(r.tangents):,} "
          f"({r.n_split:,} split)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
