"""Named views follow glTF's convention and the default light turns with the camera.

- glTF 2.0 (3.4 Coordinate System): "the front of a glTF asset faces +Z", so the ``front``
  view puts the viewer on +Z: a marker on the +Z side is what it sees.
- ``Light()`` is a key light tied to the camera plus a fill, so a view from behind is lit
  like a view from the front; its colour is checked against the same sum in numpy.
"""

import numpy as np
import pytest

from bumpkit.mesh import meshgen
from bumpkit.mesh.model import MeshArrays
from bumpkit.mesh.transform import transform_arrays
from bumpkit.render.camera import NAMED_VIEWS, look_at
from bumpkit.render.materials import Material
from bumpkit.render.pipeline import cameras_for, render_mesh
from bumpkit.render.frame import Light
from bumpkit.maps.colour import linear_to_srgb


@pytest.fixture(autouse=True)
def gl(ctx):
    yield


def sphere():
    p, n, uv, t = meshgen.uv_sphere(16, 32)
    return MeshArrays(p, t, normals=n, uvs=uv)


def marker(z: float, facing: float):
    """A small quad at depth ``z`` whose normal points along ``facing`` * +Z."""
    p, n, uv, t = meshgen.quad(0.5)
    p = p.copy()
    p[:, 2] = z
    if facing < 0:
        t = t[:, ::-1]
        n = -n
    return MeshArrays(p.astype(np.float32), np.ascontiguousarray(t), normals=n.astype(np.float32), uvs=uv)


def test_front_view_sees_the_plus_z_side():
    red = Material(base_color=(1, 0, 0, 1), specular=0.0, double_sided=False)
    blue = Material(base_color=(0, 0, 1, 1), specular=0.0, double_sided=False)
    grey = Material(base_color=(0.5, 0.5, 0.5, 1), specular=0.0)
    meshes = [sphere(), marker(1.05, +1), marker(-1.05, -1)]
    front, back = render_mesh(meshes, [grey, red, blue], views=["front", "back"], size=(64, 64), msaa=0)
    centre = (slice(28, 36), slice(28, 36))
    assert (front[centre][..., 0] > 100).all() and (front[centre][..., 2] < 10).all()  # red marker on +Z
    assert (back[centre][..., 2] > 100).all() and (back[centre][..., 0] < 10).all()    # blue one on -Z
    assert NAMED_VIEWS["front"] == (0.0, 0.0)
    cam = cameras_for(np.array([[-1, -1, -1], [1, 1, 1]], float), ["front"], (64, 64))[0]
    assert cam.position[2] > 0 and abs(cam.position[0]) < 1e-6  # the eye is on +Z


def expected_quad_colour(light, camera, base):
    """sRGB 8-bit colour of a Lambert quad facing the camera (specular off), computed in numpy."""
    key, key_color, fill, fill_color = light.world(camera)
    to_eye = camera.position / np.linalg.norm(camera.position)
    n = to_eye  # the quad is turned to face this camera
    irradiance = (np.asarray(light.ambient) + max(float(n @ key), 0.0) * key_color
                  + max(float(n @ fill), 0.0) * fill_color)
    return np.round(linear_to_srgb(np.asarray(base[:3]) * irradiance) * 255)


@pytest.mark.parametrize("view", ["front", "back", "left", "-150,30", "top"])
def test_default_rig_lights_every_view_alike(view):
    base = (0.7, 0.6, 0.5, 1.0)
    material = Material(base_color=base, specular=0.0, double_sided=True)
    quad = marker(0.0, +1)
    cam = cameras_for(np.array([[-1, -1, -0.01], [1, 1, 0.01]], float), [view], (32, 32))[0]
    # turn the quad to face the camera: then the rig lights it the same from every side
    face = np.linalg.inv(look_at(cam.position, (0, 0, 0)).astype(np.float64))
    face[:3, 3] = 0
    faced = transform_arrays(quad, face)
    light = Light()
    image = render_mesh(faced, material, light=light, cameras=[cam], size=(32, 32), msaa=0)[0]
    want = expected_quad_colour(light, cam, base)
    got = image[16, 16, :3].astype(float)
    assert np.abs(got - want).max() <= 1, (got, want)
    assert want.min() > 100  # well lit: key + fill + ambient


def test_an_explicit_direction_is_a_fixed_world_light():
    """--light X,Y,Z keeps its meaning: one light in the world, so the far side is dark."""
    material = Material(base_color=(0.8, 0.8, 0.8, 1), specular=0.0)
    light = Light((0.0, 0.0, 1.0), ambient=(0.0, 0.0, 0.0))
    front, back = render_mesh(sphere(), material, light=light, views=["front", "back"], size=(32, 32), msaa=0)
    assert front[16, 16, 0] > 200 and back[16, 16, 0] == 0
    rig_back = render_mesh(sphere(), material, views=["back"], size=(32, 32), msaa=0)[0]
    assert rig_back[16, 16, 0] > 150
