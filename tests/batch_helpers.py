"""Small generated asset libraries and recipes for the batch tests."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from bumpkit.io.images import write_image
from bumpkit.mesh.meshgen import uv_sphere


def height_png(path: Path, size: int, seed: int) -> None:
    """A smooth random 16-bit height map (a sum of a few sinusoids)."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:size, 0:size] / size
    h = np.zeros((size, size))
    for _ in range(4):
        fx, fy = rng.integers(1, 6, 2)
        h += np.sin(2 * np.pi * (fx * x + fy * y) + rng.uniform(0, 6.28))
    h = (h - h.min()) / (np.ptp(h) or 1)
    write_image(path, (h * 65535).astype(np.uint16), force=True)


def sphere_obj(path: Path, n_lat: int, seed: int = 0) -> None:
    """A UV sphere with v/vt/vn/f lines; ``seed`` squashes it a little so files differ."""
    positions, normals, uvs, triangles = uv_sphere(n_lat, 2 * n_lat)
    positions = positions * np.float32([1.0, 1.0 + 0.05 * seed, 1.0])
    lines = ["# generated"]
    lines += [f"v {a:.6f} {b:.6f} {c:.6f}" for a, b, c in positions]
    lines += [f"vt {a:.6f} {b:.6f}" for a, b in uvs]
    lines += [f"vn {a:.6f} {b:.6f} {c:.6f}" for a, b, c in normals]
    lines += [f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}" for a, b, c in triangles + 1]
    path.write_text("\n".join(lines) + "\n")


RECIPE = """\
output_root = "out"

[[step]]
name = "normals"
op = "normals"
inputs = ["src/*.png"]
output = "{{stem}}_normal.png"
[step.options]
blur = {blur}
height-range = 4

[[step]]
name = "height"
op = "height"
inputs = ["@normals"]
output = "{{stem}}_height.png"

[[step]]
name = "tangents"
op = "tangents"
inputs = ["src/*.obj"]
output = "{{stem}}.glb"
[step.options]
normal-map = "@normals"
{extra}"""

RENDER_STEP = """
[[step]]
name = "render"
op = "render"
inputs = ["@tangents"]
output = "{stem}_render.png"
[step.options]
size = "48"
view = ["front", "-120,15"]
"""


def make_library(folder: Path, *, n: int = 3, size: int = 64, n_lat: int = 8, blur: float = 0.5,
                 extra: str = "") -> Path:
    """``n`` height maps ``src/aK.png`` and meshes ``src/aK.obj`` and a recipe over them."""
    src = folder / "src"
    src.mkdir(parents=True, exist_ok=True)
    for k in range(n):
        height_png(src / f"a{k}.png", size, k)
        sphere_obj(src / f"a{k}.obj", n_lat, k)
    recipe = folder / "recipe.toml"
    recipe.write_text(RECIPE.format(blur=blur, extra=extra))
    return recipe


def tree_bytes(folder: Path) -> dict[str, str]:
    """{relative path: sha256} of every file below ``folder``, the manifest and its lock excepted."""
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and not p.name.startswith(".bumpkit-manifest")}
