"""Texture orientation, decided once in bumpkit.render.textures.upload_texture.

Images are stored row 0 = top; internal UVs are v-up. So the texel at image row 0,
column 0 must show where (u, v) = (0, 1), i.e. at the top-left of a quad whose v runs
up the screen, and read-back must return the top row first.
"""

import numpy as np
import pytest

from bumpkit.mesh import meshgen
from bumpkit.conventions import gltf_uv_to_internal
from bumpkit.render.camera import Camera, look_at, orthographic
from bumpkit.render.context import get_context
from bumpkit.render.materials import Material
from bumpkit.mesh.model import MeshArrays
from bumpkit.render.pipeline import render_mesh


@pytest.fixture
def camera():
    get_context()
    return Camera(look_at((0, 0, 5), (0, 0, 0)), orthographic(-1, 1, -1, 1, 0.1, 10), np.array([0, 0, 5], np.float32))


def quadrant_image(n=8):
    img = np.zeros((n, n, 3), np.uint8)
    h = n // 2
    img[:h, :h] = (255, 0, 0)      # top-left red
    img[:h, h:] = (0, 255, 0)      # top-right green
    img[h:, :h] = (0, 0, 255)      # bottom-left blue
    img[h:, h:] = (255, 255, 255)  # bottom-right white
    return img


def render_unlit(arrays, image, camera, size=32):
    material = Material(base_color=(0, 0, 0, 1), emissive_map=image, emissive=(1, 1, 1), specular=0.0)
    return render_mesh(arrays, material, cameras=[camera], size=(size, size), msaa=0)[0]


def test_image_row0_is_the_top_of_a_v_up_quad(camera):
    p, n, uv, t = meshgen.quad()
    out = render_unlit(MeshArrays(p, t, normals=n, uvs=uv), quadrant_image(), camera)
    assert tuple(out[2, 2, :3]) == (255, 0, 0)
    assert tuple(out[2, -3, :3]) == (0, 255, 0)
    assert tuple(out[-3, 2, :3]) == (0, 0, 255)
    assert tuple(out[-3, -3, :3]) == (255, 255, 255)


def test_gltf_uvs_converted_once_give_the_same_picture(camera):
    """glTF UVs (v down) go through conventions.gltf_uv_to_internal and render the same."""
    p, n, uv, t = meshgen.quad()
    gltf_uv = uv.copy()
    gltf_uv[:, 1] = 1 - gltf_uv[:, 1]  # how a glTF file stores this quad's UVs
    a = render_unlit(MeshArrays(p, t, normals=n, uvs=uv), quadrant_image(), camera)
    b = render_unlit(MeshArrays(p, t, normals=n, uvs=gltf_uv_to_internal(gltf_uv)), quadrant_image(), camera)
    assert np.array_equal(a, b)
    c = render_unlit(MeshArrays(p, t, normals=n, uvs=gltf_uv), quadrant_image(), camera)
    assert not np.array_equal(a, c)  # unconverted v-down UVs show the picture upside down
