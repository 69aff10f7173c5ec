"""bumpkit.pack.textures and `bumpkit pack`: decoded normal-map error per codec against the source
(SheetMetal002 and a smooth fBm map), unit normals on every decoded mip level, the roughness filter's
exact value on a map of known spread, the KTX2 images the packed glTF carries (independent parser),
the Khronos validator's verdict on a packed asset, and bad input."""

import numpy as np
import pygltflib
import pytest

from bumpkit.cli import main
from bumpkit.errors import InputError
from bumpkit.io.gltf_write import write_glb
from bumpkit.io.images import decode_image, encode_png, read_image
from bumpkit.io.ktx2 import TRANSFER_LINEAR, TRANSFER_SRGB, decode_ktx2, parse_ktx2
from bumpkit.maps.mips import prefilter_roughness
from bumpkit.mesh.model import Primitive
from bumpkit.pack.options import PackOptions
from bumpkit.pack.pack import pack_gltf
from bumpkit.pack.textures import (encode_normal_bc5, encode_normal_chain, normal_levels, roughness_levels,
                                   storage_size)

from gltf_validator import codes, validate
from height_helpers import smooth_map


def vectors(encoded):
    v = encoded[..., :3].astype(np.float64) / np.iinfo(encoded.dtype).max * 2 - 1
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def angles(a, b):
    return np.degrees(np.arccos(np.clip(np.einsum("...i,...i->...", a, b), -1, 1)))


def bc5_vectors(xy):
    v = xy.astype(np.float64) / 255 * 2 - 1
    z = np.sqrt(np.clip(1 - (v ** 2).sum(-1), 0, None))
    v = np.dstack([v, z])
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@pytest.fixture(scope="module")
def sheetmetal(fixtures_dir):
    n = read_image(fixtures_dir / "textures/SheetMetal002/SheetMetal002_1K-PNG_NormalGL.png")
    return n[:256, :256]


@pytest.mark.parametrize("codec", ["uastc", "bc5"])
@pytest.mark.parametrize("which", ["smooth", "sheetmetal"])
def test_decoded_error_at_mip_0(codec, which, sheetmetal):
    src = smooth_map() if which == "smooth" else sheetmetal
    chain, notes = normal_levels(src, PackOptions())
    packed = encode_normal_chain(chain, PackOptions()) if codec == "uastc" else encode_normal_bc5(chain)
    decoded = decode_ktx2(packed.data)
    got = vectors(decoded) if codec == "uastc" else bc5_vectors(decoded)
    a = angles(got, vectors(src))
    mean, p99 = a.mean(), np.percentile(a, 99)
    print(f"{which} {codec}: mean {mean:.3f} deg, p99 {p99:.3f} deg")
    # measured (256^2 crops, UASTC level 1): smooth UASTC 0.38/1.0 (level 0: 0.52/2.0, over the 0.5),
    # BC5 0.09/0.63; SheetMetal002 UASTC 1.1/5.3, BC5 1.4/13
    limits = {("smooth", "uastc"): (0.5, 1.5), ("smooth", "bc5"): (0.3, 1.0),
              ("sheetmetal", "uastc"): (1.2, 6.0), ("sheetmetal", "bc5"): (2.0, 16.0)}[which, codec]
    assert mean <= limits[0] and p99 <= limits[1]


def test_every_decoded_level_is_unit_within_codec_error():
    chain, _ = normal_levels(smooth_map(), PackOptions())
    packed = encode_normal_chain(chain, PackOptions())
    info = parse_ktx2(packed.data)
    assert len(info.levels) == len(chain) == 9
    for k, level in enumerate(chain):
        d = decode_ktx2(packed.data, level=k).astype(np.float64) / 255 * 2 - 1
        assert d.shape[:2] == level.normals.shape[:2]
        length = np.linalg.norm(d, axis=-1)
        dev = np.abs(length - 1)
        assert np.percentile(dev, 99) < 0.03 and dev.max() < 0.1, (k, dev.max())  # 8-bit + UASTC error
        assert angles(d / length[..., None], level.normals).mean() < 2.0, k


def test_roughness_of_a_checkerboard_of_two_tilts_is_the_formula():
    theta, rho = np.radians(30.0), 0.4
    size = 16
    n = np.zeros((size, size, 3), np.float32)
    sign = np.where((np.add.outer(np.arange(size), np.arange(size)) % 2) == 0, 1.0, -1.0)
    n[..., 0], n[..., 2] = np.sin(theta) * sign, np.cos(theta)
    chain, _ = normal_levels(((n * 0.5 + 0.5) * 65535).round().astype(np.uint16), PackOptions())
    levels = roughness_levels(chain, np.float32(rho), options=PackOptions())
    r = np.cos(theta)  # the mean of the two unit tilts has length cos(theta)
    kappa = (3 * r - r ** 3) / (1 - r * r)
    expected = np.sqrt(np.sqrt(rho ** 4 + 2 / kappa))
    assert levels[0][..., 1] == pytest.approx(rho, abs=1e-6)  # level 0: no spread
    for level in levels[1:]:
        assert level[..., 1] == pytest.approx(expected, abs=2e-4)
        assert np.all(level[..., [0, 2]] == 1.0)
    assert expected == pytest.approx(prefilter_roughness(rho, r), abs=1e-6)
    assert expected > rho + 0.2  # the spread roughens


def test_storage_sizes():
    assert storage_size(1023, 1021, None) == (1020, 1020)
    assert storage_size(2, 6, None) == (4, 4)
    assert storage_size(4096, 2048, 1024) == (1024, 512)
    assert storage_size(20, 12, None) == (20, 12)  # not a power of two: kept (a multiple of 4)


def test_bad_normal_maps_warn_with_counts():
    src = smooth_map(64)
    src[:3, :5] = (128, 128, 20)  # z < 0
    src[10, :7] = (250, 250, 250)  # |v| far from 1
    chain, notes = normal_levels(src[:62, :61], PackOptions())
    assert chain[0].normals.shape[:2] == (60, 60)
    text = " ".join(notes)
    assert "15 with z < 0" in text and "resized 61x62 -> 60x60" in text and "multiples of 4" in text
    assert "renormalised 22 of 3782" in text
    assert np.allclose(np.linalg.norm(chain[0].normals, axis=-1), 1, atol=1e-5)
    assert (chain[0].normals[..., 2] >= 0).all()


def _textured_glb(path, size=32):
    """A quad with an 8-bit normal map (and an sRGB base colour), written by bumpkit."""
    h = 0.5
    prim = Primitive(positions=np.float32([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]]),
                     triangles=np.int32([[0, 1, 2], [0, 2, 3]]), normals=np.float32([[0, 0, 1]] * 4),
                     uvs=np.float32([[0, 0], [1, 0], [1, 1], [0, 1]]),
                     tangents=np.float32([[1, 0, 0, 1]] * 4))
    write_glb(path, [prim], normal_map=encode_png(smooth_map(size)))
    return path


def test_packed_asset_images_and_validator(tmp_path):
    src = _textured_glb(tmp_path / "in.glb")
    result = pack_gltf(src, PackOptions(geometry="float"))
    out = tmp_path / "out.glb"
    out.write_bytes(result.glb)
    doc = pygltflib.GLTF2().load(str(out))
    blob = doc.binary_blob()
    assert doc.extensionsRequired == ["KHR_texture_basisu"] and "KHR_texture_basisu" in doc.extensionsUsed
    mat = doc.materials[0]
    kinds = {}
    for role, info in (("normal", mat.normalTexture), ("mr", mat.pbrMetallicRoughness.metallicRoughnessTexture)):
        tex = doc.textures[info.index]
        assert tex.source is None
        image = doc.images[tex.extensions["KHR_texture_basisu"]["source"]]
        view = doc.bufferViews[image.bufferView]
        data = blob[view.byteOffset:view.byteOffset + view.byteLength]
        info_ = parse_ktx2(data)
        # the normal map UASTC, the (derived) roughness data texture the default data codec, ETC1S
        assert image.mimeType == "image/ktx2" and info_.codec == ("uastc" if role == "normal" else "etc1s")
        assert (info_.transfer, info_.primaries) == (TRANSFER_LINEAR, 0)  # linear data either way
        assert (info_.width, info_.height, len(info_.levels)) == (32, 32, 6)
        kinds[role] = decode_image(data, role)  # the one decoder reads KTX2
    assert kinds["normal"].shape == (32, 32, 3)
    assert mat.pbrMetallicRoughness.roughnessFactor == 1.0
    assert any("derived texture" in line for line in result.lines)
    assert len(doc.images) == 2  # the PNG is gone (no fallback)
    report = validate(out)
    assert report["numErrors"] == 0
    # what remains: the validator cannot read KTX2 payloads and does not know the extension
    assert codes(report) <= {"UNSUPPORTED_EXTENSION", "VALUE_NOT_IN_LIST", "UNUSED_OBJECT",
                             "IMAGE_UNRECOGNIZED_FORMAT"}


def test_fallback_keeps_png_sources(tmp_path):
    src = _textured_glb(tmp_path / "in.glb")
    result = pack_gltf(src, PackOptions(geometry="float", fallback=True, normal_codec="bc5"))
    out = tmp_path / "out.glb"
    out.write_bytes(result.glb)
    doc = pygltflib.GLTF2().load(str(out))
    assert not doc.extensionsRequired and "KHR_texture_basisu" in doc.extensionsUsed
    for tex in doc.textures:
        assert doc.images[tex.source].mimeType == "image/png"
        assert doc.images[tex.extensions["KHR_texture_basisu"]["source"]].mimeType == "image/ktx2"
    (name, data), = result.side_files.items()
    assert name.endswith(".bc5.ktx2") and parse_ktx2(data).vk_format == 141
    assert validate(out)["numErrors"] == 0


def test_already_ktx2_input_is_kept_not_encoded_twice(tmp_path):
    src = _textured_glb(tmp_path / "in.glb")
    first = tmp_path / "first.glb"
    first.write_bytes(pack_gltf(src, PackOptions(geometry="float")).glb)
    again = pack_gltf(first, PackOptions(geometry="float"))
    assert any("already KTX2, kept" in line for line in again.lines)
    doc1 = pygltflib.GLTF2().load(str(first))
    out = tmp_path / "again.glb"
    out.write_bytes(again.glb)
    doc2 = pygltflib.GLTF2().load(str(out))
    assert len(doc2.images) == len(doc1.images)


def decode_glb_image(path, index=0):
    doc = pygltflib.GLTF2().load(str(path))
    view = doc.bufferViews[doc.images[index].bufferView]
    return doc.binary_blob()[view.byteOffset:view.byteOffset + view.byteLength]


def test_cli_pack_and_bad_input(tmp_path, capsys):
    src = _textured_glb(tmp_path / "in.glb", size=16)
    out = tmp_path / "out.glb"
    assert main(["pack", str(src), "-o", str(out), "--geometry", "float"]) == 0
    assert parse_ktx2(decode_glb_image(out)).codec == "uastc"
    assert main(["pack", str(src), "-o", str(out)]) != 0  # exists, no --force
    assert "exists" in capsys.readouterr().err
    assert main(["pack", str(src), "-o", str(tmp_path / "x.gltf")]) != 0
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err
    with pytest.raises(InputError):
        decode_ktx2(b"\xabKTX 20\xbb\r\n\x1a\n" + b"\0" * 70)
    assert not list(tmp_path.glob("*.tmp*"))


def test_colour_dfd_is_srgb(tmp_path):
    from bumpkit.io.ktx2 import encode_basis

    rgba = np.dstack([np.random.default_rng(0).integers(0, 255, (8, 8, 3), dtype=np.uint8),
                      np.full((8, 8), 255, np.uint8)])
    info = parse_ktx2(encode_basis([rgba], codec="etc1s", srgb=True))
    assert (info.transfer, info.primaries, info.codec) == (TRANSFER_SRGB, 1, "etc1s")


def test_png_textures_are_resized_on_unit_vectors_and_stay_png(tmp_path):
    """``textures="png"``: PNG out, normal map reduced on its unit vectors as the KTX2 path does
    (the same level 0), colour in linear light; no KHR_texture_basisu; the validator has no error."""
    src = _textured_glb(tmp_path / "in.glb", size=64)
    options = PackOptions(textures="png", geometry="float", max_size=16)
    result = pack_gltf(src, options)
    out = tmp_path / "out.glb"
    out.write_bytes(result.glb)
    doc = pygltflib.GLTF2().load(str(out))
    assert "KHR_texture_basisu" not in (doc.extensionsUsed or [])
    assert {im.mimeType for im in doc.images} == {"image/png"}
    normal = decode_image(decode_glb_image(out, doc.textures[doc.materials[0].normalTexture.index].source), "n")
    assert normal.shape == (16, 16, 3) and normal.dtype == np.uint8
    chain, _ = normal_levels(smooth_map(64), options)  # the KTX2 path's level 0 at the same size
    assert np.abs(normal.astype(int) - np.round((chain[0].normals * 0.5 + 0.5) * 255)).max() <= 1
    assert any("roughness not filtered" in line for line in result.lines)
    assert validate(out)["numErrors"] == 0
    # nothing to change (PNG at its size, unit texels, multiples of 4): the bytes are kept
    again = pack_gltf(out, PackOptions(textures="png", geometry="float"))
    assert any("nothing to change: kept" in line for line in again.lines)
