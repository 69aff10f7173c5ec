"""The programs without a closed-form image, against golden images.

Scenes: a UV sphere with a gloss map (specular modulated, glTF roughness = 1 - gloss),
the same sphere displaced by a height map (tessellation), bump-mapped with a normal map,
and alpha-blended. Goldens are small PNGs in fixtures/golden/, regenerated with
``python tools/make_golden_render.py`` after an intended change.

Metric and tolerance: per pixel, the largest absolute difference over RGBA in 8-bit
levels. A scene matches when at most 0.5% of its pixels differ by more than 8 levels and
the mean difference is at most 1 level. Mesa llvmpipe output is bit-for-bit repeatable,
so on the CI machine the difference is 0; the tolerance leaves room for other Mesa
versions and GPUs (rasterisation and texture filtering round differently), in the spirit
of Blender's and three.js's render tests, while any change to a program's maths moves
far more pixels than that.
"""

from pathlib import Path

import numpy as np
import pytest

from bumpkit.mesh import meshgen
from bumpkit.render.context import get_context
from bumpkit.render.materials import Material
from bumpkit.mesh.model import MeshArrays
from bumpkit.render.pipeline import render_mesh
from bumpkit.render.frame import Light

GOLDEN = Path(__file__).resolve().parent.parent / "fixtures" / "golden"
SIZE = (160, 160)
MAX_SHARE_OVER = 0.005
OVER_LEVELS = 8
MAX_MEAN_LEVELS = 1.0


def _sphere():
    from bumpkit.mesh.tangents.compute import compute_tangents

    p, n, uv, t = meshgen.uv_sphere(24, 48)
    r = compute_tangents(p, n, uv, t)
    s = r.source_vertex
    return MeshArrays(p[s], r.triangles, normals=n[s], uvs=uv[s], tangents=r.tangents)


def _field(n=128):
    y, x = np.mgrid[0:n, 0:n] / n
    return x, y


def gloss_scene():
    x, y = _field()
    gloss = np.where((np.floor(x * 8) % 2) == 0, 0.95, 0.2).astype(np.float32)
    return _sphere(), Material(base_color=(0.6, 0.1, 0.1, 1), gloss_map=gloss, gloss=1.0, specular=1.0)


def displace_scene():
    x, y = _field()
    h = (0.5 + 0.5 * np.sin(2 * np.pi * 6 * x) * np.sin(2 * np.pi * 3 * y)).astype(np.float32)
    return _sphere(), Material(base_color=(0.7, 0.7, 0.7, 1), height_map=h, displace_scale=0.12, specular=0.3)


def bump_scene():
    from bumpkit.maps.normalmap import encode_normals, height_to_normal

    x, y = _field(256)
    h = (0.5 + 0.5 * np.sin(2 * np.pi * 10 * x) * np.sin(2 * np.pi * 5 * y)).astype(np.float32)
    nmap = encode_normals(height_to_normal(h, height_range=0.05, texel_size=2 * np.pi / 256))
    return _sphere(), Material(base_color=(0.8, 0.8, 0.8, 1), normal_map=nmap, specular=0.4, gloss=0.6)


def blend_scene():
    x, y = _field()
    alpha = (0.15 + 0.85 * (((np.floor(x * 6) + np.floor(y * 3)) % 2) == 0)).astype(np.float32)
    return _sphere(), Material(base_color=(0.2, 0.5, 0.9, 1), alpha_map=alpha, alpha_mode="blend",
                               double_sided=True)


SCENES = {"gloss": gloss_scene, "displace": displace_scene, "bump": bump_scene, "blend": blend_scene}


def render_golden_scene(name: str) -> np.ndarray:
    arrays, material = SCENES[name]()
    light = Light((0.5, 0.6, 0.8), ambient=(0.1, 0.1, 0.1))
    return render_mesh(arrays, material, light=light, views=["30,20"], size=SIZE, msaa=4)[0]


def image_difference(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """(share of pixels over OVER_LEVELS, mean level difference), max over RGBA per pixel."""
    d = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=-1)
    return float((d > OVER_LEVELS).mean()), float(d.mean())


@pytest.mark.parametrize("name", sorted(SCENES))
def test_program_matches_golden(name):
    from bumpkit.io.images import read_image

    ctx = get_context()
    image = render_golden_scene(name)
    assert ctx.error == "GL_NO_ERROR"
    golden = read_image(GOLDEN / f"render_{name}.png")
    assert golden.shape == image.shape
    share, mean = image_difference(image, golden)
    assert share <= MAX_SHARE_OVER and mean <= MAX_MEAN_LEVELS, (share, mean)


def test_goldens_are_distinct_and_the_metric_can_fail():
    """Each golden differs from the others by far more than the tolerance."""
    from bumpkit.io.images import read_image

    images = {n: read_image(GOLDEN / f"render_{n}.png") for n in SCENES}
    names = sorted(images)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            share, _ = image_difference(images[a], images[b])
            assert share > 10 * MAX_SHARE_OVER, (a, b, share)
