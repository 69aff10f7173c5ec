"""Print bumpkit's deviation from the MikkTSpace reference, mesh by mesh.

For every mesh the comparison tests use: max / mean angular deviation of bumpkit's
final tangents from the npm ``mikktspace`` reference on the corners where the
reference produced a valid unit tangent, w mismatches there, corners bumpkit
repaired, and the same against the tangents stored in NormalTangentMirrorTest.glb.

    python tools/tangent_accuracy.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))


def main() -> int:
    from mikktspace_ref import available, reference_corner_tangents
    from test_mikktspace import MESHES, _angle_deg, _reference_valid

    from bumpkit.mesh.tangents.mikktspace import corner_frames
    from bumpkit.mesh.tangents.compute import corner_tangents

    why = available()
    if why:
        print(f"reference unavailable: {why}")
        return 1
    print(f"{'mesh':30} {'tris':>6} {'valid':>6} {'max deg':>9} {'mean deg':>9} "
          f"{'w diff':>6} {'repaired':>8} {'raw==ref':>8}")
    for name, make in MESHES.items():
        p, n, uv, tri = make()
        ref, _ = reference_corner_tangents(p, n, uv, tri)
        ct = corner_tangents(p, n, uv, tri)
        fr = corner_frames(p, n, uv, tri)
        valid = _reference_valid(ref, n, tri) & fr.reached
        dev = _angle_deg(ct.tangents[..., :3][valid], ref[..., :3][valid])
        wdiff = int((ct.tangents[..., 3][valid] != ref[..., 3][valid]).sum())
        raw_equal = bool(np.array_equal(fr.tangent, ref[..., :3])
                         and np.array_equal(np.where(fr.orient, 1.0, -1.0), ref[..., 3]))
        print(f"{name:30} {len(tri):6d} {int(valid.sum()):6d} {dev.max(initial=0):9.2e} "
              f"{dev.mean() if dev.size else 0:9.2e} {wdiff:6d} {ct.n_repaired:8d} "
              f"{str(raw_equal):>8}")
    from bumpkit.io.meshio import load_mesh

    prim = load_mesh(ROOT / "fixtures" / "gltf" / "NormalTangentMirrorTest.glb").primitives[0]
    ct = corner_tangents(prim.positions, prim.normals, prim.uvs, prim.triangles)
    stored = prim.tangents[prim.triangles]
    dev = _angle_deg(ct.tangents[..., :3], stored[..., :3])
    print(f"NormalTangentMirrorTest.glb vs its stored TANGENT: max {dev.max():.2e} deg, "
          f"mean {dev.mean():.2e} deg, w mismatches {int((ct.tangents[..., 3] != stored[..., 3]).sum())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
