"""The proof of ``bumpkit pack``: the packed asset (KTX2 textures and meshopt-compressed quantised
geometry together) still shades like its source.

On NormalTangentMirrorTest (a textured glTF with mirrored UVs), packed with ``--max-size 256``:
``bumpkit verify`` passes on the same views as the unpacked file and as a control packed at the
same texture size without compression (``--textures png --geometry float``), the decoded
tangents agree with the float input's (mean <= 0.5 deg, max <= 2 deg, w equal), and
``bumpkit render`` of the packed file matches the unpacked render within the bound measured here.
"""

from __future__ import annotations

import json
import struct
import subprocess

import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial import cKDTree

from bumpkit.cli import main
from bumpkit.io.gltf_read import read_gltf
from bumpkit.io.images import read_image
from bumpkit.mesh.scene import scene_arrays

VIEWS, SIZE = "2", "96"


def _json(path) -> dict:
    data = path.read_bytes()
    (length,) = struct.unpack_from("<I", data, 12)
    return json.loads(data[20:20 + length])


@pytest.fixture(scope="module")
def assets(fixtures_dir, tmp_path_factory):
    d = tmp_path_factory.mktemp("proof")
    src = fixtures_dir / "gltf" / "NormalTangentMirrorTest.glb"
    packed, control = d / "packed.glb", d / "control.glb"
    assert main(["pack", str(src), "-o", str(packed), "--max-size", "256"]) == 0
    assert main(["pack", str(src), "-o", str(control), "--max-size", "256", "--textures", "png",
                 "--geometry", "float"]) == 0
    return {"source": src, "packed": packed, "control": control, "dir": d}


def test_the_packed_file_is_compressed_throughout(assets):
    doc = _json(assets["packed"])
    assert {"KHR_texture_basisu", "EXT_meshopt_compression", "KHR_mesh_quantization"} <= set(doc["extensionsRequired"])
    assert {im["mimeType"] for im in doc["images"]} == {"image/ktx2"}
    assert all(t.get("source") is None for t in doc["textures"])  # no PNG fallback for a reader to take instead
    assert assets["packed"].stat().st_size * 10 < assets["source"].stat().st_size


def test_verify_passes_on_the_same_views(assets, capsys):
    """Same views judged, all pass; compression adds little to the control's error at the same size
    (measured, 2 views of 96 px: mean 0.31 deg source, 0.96 deg control, 1.28 deg packed; the rise from
    the source is the 2048 -> 256 reduction, which the control has too)."""
    verdicts = {}
    for name in ("source", "control", "packed"):
        report = assets["dir"] / f"report_{name}"
        assert main(["verify", str(assets[name]), "--views", VIEWS, "--size", SIZE, "-o", str(report)]) == 0
        verdicts[name] = json.loads((report / "report.json").read_text())
    capsys.readouterr()
    judged = {k: [v["view"] for v in r["views"] if v["judged"]] for k, r in verdicts.items()}
    assert judged["packed"] == judged["source"] == judged["control"] and len(judged["source"]) == int(VIEWS)
    assert all(r["passed"] for r in verdicts.values())
    means = {k: r["overall"]["mean_deg"] for k, r in verdicts.items()}
    assert means["packed"] - means["control"] < 0.6, means
    assert means["packed"] < 2.5, means


def test_decoded_tangents_stay_mikktspace_consistent(assets):
    """Tangents decoded from the packed file (meshopt, octahedral filter, 8 bits) against the float
    input's MikkTSpace tangents, corner by corner."""
    src, got = scene_arrays(read_gltf(assets["source"])), scene_arrays(read_gltf(assets["packed"]))
    _, match = cKDTree(np.concatenate([src.positions, src.uvs, 0.01 * src.normals], 1)).query(
        np.concatenate([got.positions, got.uvs, 0.01 * got.normals], 1))
    a, b = got.tangents[:, :3], src.tangents[match, :3]
    cos = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    angles = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    assert angles.mean() <= 0.5 and angles.max() <= 2.0, (angles.mean(), angles.max())
    assert np.array_equal(got.tangents[:, 3], src.tangents[match, 3])


def test_render_of_the_packed_file_matches_the_unpacked_render(assets, capsys):
    """``bumpkit render`` (pbr look, fixed exposure) of the packed file against the source's, on the
    pixels both cover away from the silhouette (which quantised positions move by a pixel): measured
    mean 2.2/255 and p99 22/255 (the PNG control at the same size: 0.9 and 6); bound 3.5 and 40."""
    images = {}
    for name in ("source", "packed"):
        out = assets["dir"] / f"render_{name}.png"
        assert main(["render", str(assets[name]), "-o", str(out), "--size", SIZE, "--exposure", "0"]) == 0
        images[name] = read_image(out).astype(np.float64)
    capsys.readouterr()
    a, b = images["source"], images["packed"]
    inside = ndimage.binary_erosion((a[..., 3] == 255) & (b[..., 3] == 255))
    assert inside.sum() > 500
    diff = np.abs(a - b)[..., :3].max(axis=2)[inside]
    assert diff.mean() <= 3.5 and np.percentile(diff, 99) <= 40, (diff.mean(), np.percentile(diff, 99))
    # and the packed render is not the empty or a flat image: it has the source's shading range
    assert np.ptp(b[..., :3][inside]) > 0.5 * np.ptp(a[..., :3][inside])


def test_gltf_transform_reads_the_packed_file(assets):
    """A second opinion: glTF-Transform (its own meshopt decoder and KTX2 reader) inspects the packed
    file without error and lists its KTX2 textures at the packed size."""
    from conftest import NODE_TOOLS

    tool = NODE_TOOLS / "node_modules" / ".bin" / "gltf-transform"
    proc = subprocess.run([str(tool), "inspect", str(assets["packed"]), "--format", "csv"], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0 and "error" not in proc.stderr.lower(), proc.stderr[-500:]
    rows = [line.split(",") for line in proc.stdout.splitlines() if ",image/ktx2," in line]
    assert len(rows) == 4, proc.stdout[-2000:]
    rgba8 = 4 * sum(4 ** -k * 256 * 256 for k in range(9))  # 256^2 RGBA8 with its chain
    for row in rows:  # ..., mimeType, compression, resolution, size, gpuSize
        compression, resolution, gpu = row[-4], row[-3], float(row[-1])
        assert resolution == "256x256" and compression in ("UASTC", "ETC1S")
        # GPU memory 4x below RGBA8 (UASTC -> 8 bpp), 8x for opaque ETC1S, by glTF-Transform's count
        assert gpu <= rgba8 / (8 if compression == "ETC1S" else 4) * 1.001, row
