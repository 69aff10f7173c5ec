"""Files an asset names (glTF buffer and image URIs, OBJ material libraries and textures)
are read only under the policy of bumpkit.io.uris: inside the asset's folder unless
allowed, regular files only, every read bounded."""

import base64
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bumpkit.cli import main
from bumpkit.errors import InputError
from bumpkit.io import uris
from bumpkit.io.meshio import load_mesh

from gltf_validator import assert_valid
from hostile_gltf import PNG, external_gltf


def _cli(args, capsys):
    rc = main([str(a) for a in args])
    err = capsys.readouterr().err
    return rc, [line for line in err.splitlines() if "error" in line or "Traceback" in line]


def _tangents_refused(capsys, src, out, match):
    rc, errors = _cli(["tangents", src, "-o", out], capsys)
    assert rc == 1 and len(errors) == 1, errors
    assert errors[0].startswith(f"bumpkit: error: {src}: ") and match in errors[0], errors
    assert not out.exists()
    return errors[0]


def test_external_files_beside_the_asset_are_read(tmp_path, capsys):
    src, blob = external_gltf(tmp_path / "asset")
    out = tmp_path / "out.glb"
    assert main(["tangents", str(src), "-o", str(out)]) == 0, capsys.readouterr().err
    assert_valid(out)
    assert PNG in out.read_bytes()


@pytest.mark.parametrize("which", ["image", "buffer"])
@pytest.mark.parametrize("how", ["dotdot", "absolute", "percent", "symlink"])
def test_reference_outside_the_folder_is_refused(tmp_path, capsys, which, how):
    outside = tmp_path / "outside"
    outside.mkdir()
    asset = tmp_path / "asset"
    src, blob = external_gltf(asset)
    secret = outside / ("secret.png" if which == "image" else "secret.bin")
    secret.write_bytes(PNG if which == "image" else blob)
    uri = {"dotdot": "../outside/" + secret.name, "absolute": str(secret),
           "percent": "%2e%2e/outside/" + secret.name, "symlink": "link"}[how]
    if how == "symlink":
        (asset / "link").symlink_to(secret)
    src, _ = external_gltf(asset, **{f"{which}_uri": uri}, write_files=False)
    out = tmp_path / "out.glb"
    line = _tangents_refused(capsys, src, out, "is outside the file's folder")
    assert line.endswith("use --allow-external-uris to read it"), line
    with pytest.raises(InputError, match="pass allow_external=True to read it"):
        mesh = load_mesh(src)
        if which == "image":
            from bumpkit.io.gltf_write import gltf_bytes
            gltf_bytes(mesh.primitives, source=mesh)
    # allowed explicitly, the same file is read and embedded
    assert main(["tangents", str(src), "-o", str(out), "--allow-external-uris"]) == 0, capsys.readouterr().err
    assert_valid(out)
    if which == "image":
        assert PNG in out.read_bytes()


def test_etc_passwd_is_never_embedded(tmp_path, capsys):
    src, _ = external_gltf(tmp_path / "a" / "b", image_uri="../../../../../../../../etc/passwd")
    out = tmp_path / "out.glb"
    _tangents_refused(capsys, src, out, "resolves to /etc/passwd")
    # even when allowed: it is not an image, so it is not embedded
    rc, errors = _cli(["tangents", src, "-o", out, "--allow-external-uris"], capsys)
    assert rc == 1 and "is not a PNG, JPEG, KTX2, WebP or AVIF image" in errors[0], errors
    assert not out.exists()


def test_symlink_inside_the_folder_is_followed(tmp_path, capsys):
    asset = tmp_path / "asset"
    src, _ = external_gltf(asset)
    (asset / "textures").mkdir()
    (asset / "textures" / "real.png").write_bytes(PNG)
    (asset / "alias.png").symlink_to(asset / "textures" / "real.png")
    src, _ = external_gltf(asset, image_uri="alias.png", write_files=False)
    out = tmp_path / "out.glb"
    assert main(["tangents", str(src), "-o", str(out)]) == 0, capsys.readouterr().err
    assert PNG in out.read_bytes()


@pytest.mark.parametrize("uri", ["http://example.com/model.bin", "file:///etc/passwd", "ftp:model.bin"])
def test_other_schemes_are_refused(tmp_path, capsys, uri):
    src, _ = external_gltf(tmp_path / "asset", buffer_uri=uri)
    _tangents_refused(capsys, src, tmp_path / "out.glb", "scheme; only data: URIs and relative paths are read")


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom", "fifo"])
def test_devices_and_fifos_are_refused_without_hanging(tmp_path, device):
    """/dev/urandom or a FIFO as a buffer hung; /dev/zero grew to 10.9 GB. Run in a child
    process with a timeout, allowed explicitly so only the regular-file rule can refuse."""
    asset = tmp_path / "asset"
    if device == "fifo":
        asset.mkdir()
        os.mkfifo(asset / "pipe.bin")
        device = "pipe.bin"
    src, _ = external_gltf(asset, buffer_uri=device, write_files=False)
    proc = subprocess.run([sys.executable, "-m", "bumpkit", "tangents", str(src), "-o", str(tmp_path / "o.glb"),
                           "--allow-external-uris"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1, proc.stderr
    assert "is not a regular file" in proc.stderr and proc.stderr.count("\n") == 1, proc.stderr


def test_fifo_material_library_is_refused_without_hanging(tmp_path):
    obj = tmp_path / "m.obj"
    os.mkfifo(tmp_path / "m.mtl")
    obj.write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl a\nf 1/1 2/2 3/3\n")
    proc = subprocess.run([sys.executable, "-c", "import sys; from bumpkit.io.meshio import load_mesh\n"
                           "try: load_mesh(sys.argv[1])\nexcept ValueError as e: print(e); sys.exit(1)", str(obj)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1 and "is not a regular file" in proc.stdout, (proc.stdout, proc.stderr)


def test_buffer_read_is_bounded_by_its_byte_length(tmp_path):
    src, blob = external_gltf(tmp_path / "asset")
    with open(src.parent / "model.bin", "ab") as fh:
        fh.write(b"\xff" * 100_000)  # a larger file: only byteLength bytes are read
    mesh = load_mesh(src)
    assert len(mesh.buffers[0]) == len(blob)
    (src.parent / "model.bin").write_bytes(blob[:-8])
    with pytest.raises(InputError, match=rf"is truncated \({len(blob) - 8} of {len(blob)} bytes\)"):
        load_mesh(src)


def test_size_limit_is_checked_before_reading(tmp_path):
    folder = tmp_path / "asset"
    folder.mkdir()
    big = folder / "big.bin"
    with open(big, "wb") as fh:
        fh.truncate(2 ** 31)  # sparse: 2 GiB of zeros on disk
    with pytest.raises(InputError, match=f"more than the {uris.MAX_RESOURCE_BYTES}-byte limit"):
        uris.read_uri("big.bin", folder, what="buffers[0].uri", where="x.gltf")
    with pytest.raises(InputError, match="declares 2147483648 bytes, more than"):
        uris.read_uri("big.bin", folder, length=2 ** 31, what="buffers[0].uri", where="x.gltf")


@pytest.mark.parametrize("which", ["buffer", "image"])
def test_data_uri_without_a_comma(tmp_path, capsys, which):
    src, _ = external_gltf(tmp_path / "asset", **{f"{which}_uri": "data:application/octet-stream;base64"})
    _tangents_refused(capsys, src, tmp_path / "out.glb", "is a data URI without a comma")


@pytest.mark.parametrize("uri", ["empty.png", "data:image/png;base64,"])
def test_zero_length_image_is_refused(tmp_path, capsys, uri):
    src, _ = external_gltf(tmp_path / "asset", image_uri=uri)
    (src.parent / "empty.png").write_bytes(b"")
    _tangents_refused(capsys, src, tmp_path / "out.glb", "is empty")


def test_image_data_uri_is_embedded_with_its_real_mime_type(tmp_path, capsys):
    """A data URI labelled image/jpeg that holds a PNG is written as image/png (the validator checks)."""
    src, _ = external_gltf(tmp_path / "asset", image_uri="data:image/jpeg;base64," + base64.b64encode(PNG).decode())
    out = tmp_path / "out.glb"
    assert main(["tangents", str(src), "-o", str(out)]) == 0, capsys.readouterr().err
    assert_valid(out)
    assert load_mesh(out).document.images[0].mimeType == "image/png"


def test_render_refuses_an_absolute_texture_path(tmp_path, capsys):
    outside = tmp_path / "outside.png"
    outside.write_bytes(PNG)
    src, _ = external_gltf(tmp_path / "asset", image_uri=str(outside))
    out = tmp_path / "r.png"
    rc, errors = _cli(["render", src, "-o", out, "--size", "32"], capsys)
    assert rc == 1 and len(errors) == 1 and "is outside the file's folder" in errors[0], errors
    assert not out.exists()
    rc, errors = _cli(["render", src, "-o", out, "--size", "32", "--allow-external-uris"], capsys)
    assert rc == 0, errors
    from bumpkit.io.images import read_image
    img = read_image(out)
    # the quad faces the default camera: its texture's orange (200, 120, 40) shows
    assert (img[..., 0].astype(int) - img[..., 2].astype(int)).max() > 60


@pytest.mark.parametrize("how", ["dotdot", "absolute"])
def test_obj_material_library_outside_the_folder(tmp_path, how):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "lib.mtl").write_text("newmtl a\nKd 1 1 1\nmap_Kd tex.png\n")
    (outside / "tex.png").write_bytes(PNG)
    asset = tmp_path / "asset"
    asset.mkdir()
    name = "../outside/lib.mtl" if how == "dotdot" else str(outside / "lib.mtl")
    obj = asset / "m.obj"
    obj.write_text(f"mtllib {name}\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl a\nf 1/1 2/2 3/3\n")
    with pytest.raises(InputError, match=r"is outside the file's folder .*pass allow_external=True"):
        load_mesh(obj)
    # allowed: the library is read; its texture is named relative to the OBJ's folder
    # (as trimesh resolves it), where it is not, so the material has no texture
    (asset / "tex.png").write_bytes(PNG)
    mesh = load_mesh(obj, allow_external=True)
    assert mesh.primitives[0].material.base_color_texture is not None


def test_obj_texture_outside_the_folder_is_refused(tmp_path):
    (tmp_path / "secret.png").write_bytes(PNG)
    asset = tmp_path / "asset"
    asset.mkdir()
    (asset / "lib.mtl").write_text(f"newmtl a\nmap_Kd {tmp_path / 'secret.png'}\n")
    obj = asset / "m.obj"
    obj.write_text("mtllib lib.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl a\nf 1/1 2/2 3/3\n")
    with pytest.raises(InputError, match="is outside the file's folder"):
        load_mesh(obj)
    # an absolute path from the artist's machine still finds the texture beside the OBJ
    (asset / "secret.png").write_bytes(PNG)
    mesh = load_mesh(obj)
    assert mesh.primitives[0].material.base_color_texture is not None


def test_obj_with_mtllib_passwd_reads_nothing(tmp_path):
    obj = tmp_path / "m.obj"
    obj.write_text("mtllib /etc/passwd\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(InputError, match="resolves to /etc/passwd"):
        load_mesh(obj)


@pytest.mark.parametrize("command", ["unwrap", "render", "verify", "bake"])
def test_every_command_that_reads_meshes_has_the_flag(tmp_path, capsys, command, fixtures_dir):
    outside = tmp_path / "outside.bin"
    src, blob = external_gltf(tmp_path / "asset", buffer_uri=str(outside))
    outside.write_bytes(blob)
    height = fixtures_dir / "textures" / "SheetMetal002" / "SheetMetal002_1K-PNG_Displacement.png"
    extra = {"unwrap": [], "render": ["--size", "32"], "verify": ["--height", height, "--size", "32", "--views", "1"],
             "bake": ["--pattern", "bands", "--size", "32"]}[command]
    out = tmp_path / {"unwrap": "o.glb", "render": "o.png", "verify": "rep", "bake": "o.png"}[command]
    rc, errors = _cli([command, src, *extra, "-o", out], capsys)
    assert rc == 1 and len(errors) == 1 and "use --allow-external-uris" in errors[0], errors
    rc, errors = _cli([command, src, *extra, "-o", out, "--allow-external-uris", "-f"], capsys)
    assert not any("outside the file's folder" in e for e in errors), errors


def test_uri_policy_unit(tmp_path):
    (tmp_path / "a.bin").write_bytes(b"abcd")
    assert uris.read_uri("a.bin", tmp_path, what="u", where="f") == (b"abcd", None)
    assert uris.read_uri("data:text/plain,a%20b", tmp_path, what="u", where="f") == (b"a b", "text/plain")
    assert uris.read_uri("data:;base64,YWJj", tmp_path, length=2, what="u", where="f") == (b"ab", None)
    with pytest.raises(InputError, match="holds 3 bytes, fewer than the 4 declared"):
        uris.read_uri("data:;base64,YWJj", tmp_path, length=4, what="u", where="f")
    with pytest.raises(InputError, match="corrupt data URI"):
        uris.read_uri("data:;base64,YWJ", tmp_path, what="u", where="f")
    with pytest.raises(InputError, match="does not exist"):
        uris.read_uri("missing.bin", tmp_path, what="u", where="f")
    with pytest.raises(InputError, match="is not a regular file"):
        uris.read_uri(".", tmp_path, what="u", where="f")
    with pytest.raises(InputError, match="NUL"):
        uris.read_uri("a%00.bin", tmp_path, what="u", where="f")
    assert uris.resolve_uri("sub/../a.bin", tmp_path, what="u", where="f") == Path(os.path.realpath(tmp_path / "a.bin"))
    np.testing.assert_equal(uris.is_data_uri("DATA:,x"), True)
