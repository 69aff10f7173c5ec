"""The library speaks the library: what its public functions accept, and how its errors read.

The library's errors name the keyword that fixes them (``pass force=True``); the CLI
shows its flag of the same name instead. Public functions take what the README shows
them taking and raise InputError, not AttributeError, for anything else.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import bumpkit
from bumpkit import InputError, OutputError
from bumpkit.cli import main
from bumpkit.render.gltfmaterial import material_for_primitive
from bumpkit.render.prepare import prepare_primitive


def test_output_exists_names_the_keyword_in_the_library_and_the_flag_in_the_cli(tmp_path, capsys):
    out = tmp_path / "n.png"
    bumpkit.write_image(out, np.zeros((4, 4), np.uint8))
    with pytest.raises(OutputError) as exc:
        bumpkit.write_image(out, np.zeros((4, 4), np.uint8))
    assert str(exc.value) == f"{out}: output exists; pass force=True to overwrite"
    assert "--" not in str(exc.value)
    bumpkit.write_image(tmp_path / "h.png", np.zeros((4, 4), np.uint8))
    assert main(["normals", str(tmp_path / "h.png"), "-o", str(out)]) == 1
    assert capsys.readouterr().err == f"bumpkit: error: {out}: output exists; use --force to overwrite\n"


def test_pixel_limit_names_max_pixels_both_ways(tmp_path, capsys):
    src = tmp_path / "h.png"
    bumpkit.write_image(src, np.zeros((8, 8), np.uint8))
    with pytest.raises(InputError, match=r"over the limit of 10; pass max_pixels=64 if this is intended"):
        bumpkit.read_image(src, max_pixels=10)
    assert main(["normals", str(src), "--max-pixels", "10"]) == 1
    assert "over the limit of 10; use --max-pixels 64 if this is intended" in capsys.readouterr().err


def test_no_uvs_names_allow_unwrap_in_the_library():
    from bumpkit.mesh.meshgen import uv_sphere
    from bumpkit.mesh.model import Primitive
    from bumpkit.mesh.tangents import primitive_tangents

    p, n, _, t = uv_sphere(8, 6)
    with pytest.raises(InputError, match=r"no UVs.*pass allow_unwrap=True to unwrap it with xatlas first"):
        primitive_tangents(Primitive(positions=p, triangles=t, normals=n), allow_unwrap=False)


def test_render_mesh_takes_a_loaded_mesh_file_and_renders_what_the_prepared_arrays_render(fixtures_dir):
    mesh = bumpkit.load_mesh(fixtures_dir / "meshes" / "spot_triangulated.obj")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        from_file = bumpkit.render_mesh(mesh, size=(96, 96), msaa=0)[0]
    assert any("normals" in str(w.message) for w in caught)  # the notice the CLI prints
    prim = mesh.primitives[0]
    material = material_for_primitive(mesh, prim)
    arrays, _ = prepare_primitive(prim, material)
    by_hand = bumpkit.render_mesh(arrays, material, size=(96, 96), msaa=0)[0]
    assert (from_file[..., 3] > 0).mean() > 0.1  # something was drawn
    np.testing.assert_array_equal(from_file, by_hand)
    with pytest.warns(UserWarning, match="normals"):
        from_prim = bumpkit.render_mesh(prim, size=(96, 96), msaa=0)[0]
    np.testing.assert_array_equal(from_prim, by_hand)


@pytest.mark.parametrize("bad", ["mesh.obj", 3, [None]])
def test_render_mesh_refuses_what_it_cannot_draw_with_input_error(bad):
    with pytest.raises(InputError, match="render_mesh: expected MeshArrays, a MeshFile or a Primitive"):
        bumpkit.render_mesh(bad, size=(8, 8))
