"""Run the MikkTSpace reference implementation (npm ``mikktspace``) on arrays.

The reference runs on an unindexed corner list, exactly as MikkTSpace is meant to be
fed; bumpkit's ``corner_tangents`` returns the same layout, so results compare corner
by corner. Node and the package are installed by ``npm ci --prefix tools/node``.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "tools" / "node" / "mikktspace_ref.mjs"
PACKAGE = ROOT / "tools" / "node" / "node_modules" / "mikktspace"


def available() -> str | None:
    """None when the reference can run, else the reason it cannot."""
    if shutil.which("node") is None:
        return "node is not installed"
    if not PACKAGE.is_dir():
        return "npm package mikktspace missing: run `npm ci --prefix tools/node`"
    return None


def reference_corner_tangents(positions, normals, uvs, triangles, *, timeout=600):
    """Reference MikkTSpace tangents per corner.

    Parameters
    ----------
    positions, normals : (n, 3) float32
    uvs : (n, 2) float32, v up (the reference then yields glTF's w directly)
    triangles : (m, 3) int

    Returns
    -------
    tangents : (m, 3, 4) float32
    generate_ms : float
        Time spent inside the reference's ``generateTangents``.
    """
    tri = np.asarray(triangles).reshape(-1)
    with tempfile.TemporaryDirectory(prefix="bumpkit-mikk-") as tmp:
        tmp = Path(tmp)
        paths = []
        for name, arr in (("p", positions), ("n", normals), ("uv", uvs)):
            path = tmp / f"{name}.f32"
            np.ascontiguousarray(np.asarray(arr, dtype="<f4")[tri]).tofile(path)
            paths.append(str(path))
        out = tmp / "t.f32"
        proc = subprocess.run(["node", str(SCRIPT), *paths, str(out)], capture_output=True,
                              text=True, timeout=timeout)
        if proc.returncode != 0:
            raise RuntimeError(f"mikktspace reference failed ({proc.returncode}): "
                               f"{proc.stderr.strip()[-500:]}")
        info = json.loads(proc.stdout.strip().splitlines()[-1])
        tangents = np.fromfile(out, dtype="<f4").reshape(-1, 3, 4)
    return tangents, float(info["generate_ms"])
