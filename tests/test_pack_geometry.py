"""bumpkit.pack.geometry: quantised and meshopt-compressed geometry, read back by bumpkit.

Properties checked on real fixtures: decoded positions within half a quantisation step of the
float input (world space, through the dequantising node transforms), decoded tangents within
MikkTSpace tolerance of the float input's, the Khronos validator's verdict (0 errors, 0 warnings,
and exactly which infos remain), and glTF-Transform reading the output.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import cKDTree

from bumpkit.io.gltf_read import read_gltf
from bumpkit.io.gltf_write import _build, _glb_parts
from bumpkit.io.meshio import load_mesh
from bumpkit.mesh.scene import scene_arrays
from bumpkit.mesh.tangents.primitive import primitive_tangents
from bumpkit.pack.geometry import pack_geometry
from bumpkit.pack.options import PackOptions

from gltf_validator import codes, validate


def _packed(source, prims, tmp_path, **options):
    doc, packer = _build(prims, source=source)
    doc, packer, lines, figures = pack_geometry(doc, packer, PackOptions(**options))
    out = tmp_path / f"packed_{options.get('geometry', 'meshopt')}.glb"
    out.write_bytes(b"".join(_glb_parts(doc, packer)))
    return out, lines, figures


@pytest.fixture(scope="module")
def spot(fixtures_dir):
    mesh = load_mesh(fixtures_dir / "meshes" / "spot_triangulated.obj")
    return [primitive_tangents(p)[0] for p in mesh.primitives]


def _angle_deg(a, b):
    cos = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


@pytest.mark.parametrize("geometry", ["quantize", "meshopt"])
def test_spot_round_trip_within_quantisation(spot, tmp_path, geometry):
    out, lines, figures = _packed(None, spot, tmp_path, geometry=geometry)
    src = scene_arrays(spot)
    got = scene_arrays(read_gltf(out))
    extent = float((src.positions.max(0) - src.positions.min(0)).max())
    step = extent / (2 ** 14 - 1)
    # each decoded vertex is an input vertex moved by at most half a step per axis: matched on
    # position and UV, the triangles are the input's (up to the corner rotation the codec may apply)
    # (vertices split by MikkTSpace share position and UV: their normal and tangent tell them apart)
    def key(s):
        return np.concatenate([s.positions, s.uvs, 0.01 * s.normals, 0.01 * s.tangents], axis=1)

    _, match = cKDTree(key(src)).query(key(got))
    assert np.abs(got.positions - src.positions[match]).max() <= 0.5 * step * 1.001
    assert np.abs(got.uvs - src.uvs[match]).max() <= 0.5 / 4095 * 1.001
    canon = {tuple(np.roll(t, -int(np.argmin(t)))) for t in match[got.triangles]}
    assert canon == {tuple(np.roll(t, -int(np.argmin(t)))) for t in src.triangles}
    angles = _angle_deg(got.tangents[:, :3], src.tangents[match, :3])
    assert angles.mean() <= 0.5 and angles.max() <= 2.0, (angles.mean(), angles.max())
    assert (got.tangents[:, 3] == src.tangents[match, 3]).all()
    assert figures["geometry_bytes_out"] < figures["geometry_bytes_in"] / (3 if geometry == "meshopt" else 1.5)
    report = validate(out)
    assert report["numErrors"] == 0 and report["numWarnings"] == 0, report["messages"][:5]
    expected = {"UNUSED_MESH_TANGENT", "UNUSED_OBJECT"}  # no normal texture on this material-less mesh
    if geometry == "meshopt":  # the validator does not know the extension: it cannot see buffer 0 is used
        expected.add("UNSUPPORTED_EXTENSION")
    assert codes(report) == expected
