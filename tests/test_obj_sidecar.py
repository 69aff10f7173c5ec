"""Files an OBJ names (material library, textures): never a placeholder texture, never a
read outside the asset's folder, a warning naming every file that was not used."""

import io
import os
import warnings

import numpy as np
import pytest
from PIL import Image

from bumpkit.cli import main
from bumpkit.errors import BumpkitWarning, InputError
from bumpkit.io.gltf_read import read_gltf
from bumpkit.io.meshio import load_mesh
from gltf_validator import assert_valid

QUAD = ("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        "usemtl paint\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n")


def _obj(folder, name, mtllib=None):
    path = folder / f"{name}.obj"
    path.write_text((f"mtllib {mtllib}\n" if mtllib else "") + QUAD)
    return path


def _load(path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mesh = load_mesh(path)
    return mesh, [str(w.message) for w in caught if issubclass(w.category, BumpkitWarning)]


@pytest.fixture
def asset(tmp_path):
    folder = tmp_path / "asset"
    folder.mkdir()
    return folder


def test_missing_material_library_is_a_warning_and_no_texture(asset):
    mesh, caught = _load(_obj(asset, "m", "missing.mtl"))
    assert mesh.primitives[0].material is None  # as if the file named no material at all
    assert mesh.primitives[0].uvs is not None
    assert len(caught) == 1 and "'missing.mtl': not found" in caught[0] and str(asset / "m.obj") in caught[0]
    plain, none = _load(_obj(asset, "plain"))
    assert plain.primitives[0].material is None and none == []


def test_missing_texture_keeps_the_colour_and_no_texture(asset):
    (asset / "m.mtl").write_text("newmtl paint\nKd 1 0 0\nmap_Kd gone.png\n")
    mesh, caught = _load(_obj(asset, "m", "m.mtl"))
    material = mesh.primitives[0].material
    assert material.base_color_texture is None and material.base_color_factor == (1.0, 0.0, 0.0, 1.0)
    assert len(caught) == 1 and "texture 'gone.png': not found" in caught[0] and "untextured" in caught[0]


def test_present_texture_is_the_files_pixels(asset):
    pixels = np.arange(4 * 4 * 3, dtype=np.uint8).reshape(4, 4, 3) * 5
    Image.fromarray(pixels).save(asset / "paint.png")
    (asset / "m.mtl").write_text("newmtl paint\nmap_Kd paint.png\n")
    mesh, caught = _load(_obj(asset, "m", "m.mtl"))
    assert caught == []
    data = mesh.primitives[0].material.base_color_texture
    np.testing.assert_array_equal(np.asarray(Image.open(io.BytesIO(data)).convert("RGB")), pixels)


@pytest.mark.parametrize("reference, reason", [
    ("../outside.png", "outside"),
    ("{outside}", "outside"),            # an absolute path
    ("link.png", "outside"),             # a symlink pointing out
    ("fifo.png", "not a regular file"),  # would hang a plain read
])
def test_references_leaving_the_folder_or_not_files_are_refused(asset, reference, reason):
    """The URI policy (bumpkit.io.uris): an error naming the mesh, unless allowed."""
    outside = asset.parent / "outside.png"
    Image.fromarray(np.full((4, 4, 3), 77, np.uint8)).save(outside)
    os.symlink(outside, asset / "link.png")
    os.mkfifo(asset / "fifo.png")
    (asset / "m.mtl").write_text(f"newmtl paint\nKd 0 1 0\nmap_Kd {reference.format(outside=outside)}\n")
    with pytest.raises(InputError, match=reason) as exc:
        _load(_obj(asset, "m", "m.mtl"))
    assert str(asset / "m.obj") in str(exc.value)
    if reason == "outside":  # allowed: read, and it is the outside file's pixels
        with warnings.catch_warnings():
            warnings.simplefilter("error", BumpkitWarning)
            mesh = load_mesh(asset / "m.obj", allow_external=True)
        data = mesh.primitives[0].material.base_color_texture
        assert np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))[0, 0].tolist() == [77, 77, 77]


def test_absolute_material_library_is_refused(asset, tmp_path):
    secret = tmp_path / "secret.mtl"
    secret.write_text("newmtl paint\nKd 0 0 1\n")
    with pytest.raises(InputError, match="outside"):
        _load(_obj(asset, "m", str(secret)))


def test_cli_warns_once_and_writes_an_untextured_valid_glb(asset, tmp_path, capsys):
    out = tmp_path / "out.glb"
    assert main(["tangents", str(_obj(asset, "m", "missing.mtl")), "-o", str(out)]) == 0
    lines = capsys.readouterr().err.strip().splitlines()
    warning = [line for line in lines if line.startswith("bumpkit: warning: ")]
    assert len(warning) == 1 and "missing.mtl" in warning[0], lines
    assert_valid(out)
    written = read_gltf(out)
    assert not written.document.images and not written.document.textures
