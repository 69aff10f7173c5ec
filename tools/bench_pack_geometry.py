"""Benchmark bumpkit's packed geometry against gltfpack -cc and the float32 input, in one run.

For each input glTF (paths on the command line, e.g. DamagedHelmet.glb) and, with
``--heightfield``, a 1,002,528-triangle height field with MikkTSpace tangents
(``meshgen.height_field(708, 708, mirrored_uv=True)``, the tangent benchmark's mesh), prints
the geometry bytes (the buffer views of the mesh primitives' accessors; for meshopt views the
compressed bytes) and wall time of:

* the float32 input,
* ``bumpkit`` ``pack_geometry`` with the default PackOptions (meshopt over quantisation),
* ``gltfpack -cc`` (npm ``gltfpack``, tools/node; same 14/12/8-bit defaults),

with the attributes each output stores, so the comparison is on the same attributes; then, for the
files given, the whole ``bumpkit pack`` (textures too) beside the input file and ``gltfpack -cc``'s.

Usage: ``python tools/bench_pack_geometry.py /work/assets/DamagedHelmet.glb --heightfield``
"""

from __future__ import annotations

import argparse
import io
import json
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from PIL import Image

from bumpkit.io.gltf_read import read_gltf
from bumpkit.io.gltf_write import _build, _glb_parts, write_glb
from bumpkit.mesh import meshgen
from bumpkit.mesh.model import Primitive
from bumpkit.mesh.tangents.primitive import primitive_tangents
from bumpkit.pack.geometry import pack_geometry
from bumpkit.pack.options import DEFAULTS

GLTFPACK = Path(__file__).resolve().parent / "node" / "node_modules" / ".bin" / "gltfpack"


def _json(path: Path) -> dict:
    data = path.read_bytes()
    (length,) = struct.unpack_from("<I", data, 12)
    return json.loads(data[20:20 + length])


def geometry_bytes(path: Path) -> tuple[int, list[str]]:
    """Bytes of the views the mesh primitives' accessors read (compressed size for meshopt views),
    and the attribute names stored."""
    doc = _json(path)
    views, names = set(), set()
    for mesh in doc.get("meshes", []):
        for p in mesh["primitives"]:
            accs = list(p["attributes"].items()) + ([("indices", p["indices"])] if "indices" in p else [])
            for name, a in accs:
                names.add(name)
                view = doc["accessors"][a].get("bufferView")
                if view is not None:
                    views.add(view)
    total = 0
    for v in views:
        ext = (doc["bufferViews"][v].get("extensions") or {}).get("EXT_meshopt_compression")
        total += ext["byteLength"] if ext else doc["bufferViews"][v]["byteLength"]
    return total, sorted(names)


def pack_bumpkit(src: Path, out: Path) -> float:
    t0 = time.perf_counter()
    mesh = read_gltf(src)
    doc, packer, _, _ = pack_geometry(*_build(mesh.primitives, source=mesh), DEFAULTS)
    out.write_bytes(b"".join(_glb_parts(doc, packer)))
    return time.perf_counter() - t0


def pack_gltfpack(src: Path, out: Path) -> float | None:
    if not GLTFPACK.exists():
        return None
    t0 = time.perf_counter()
    subprocess.run([str(GLTFPACK), "-cc", "-i", str(src), "-o", str(out)], check=True, capture_output=True)
    return time.perf_counter() - t0


def pack_cli(src: Path, out: Path) -> float:
    """The whole ``bumpkit pack`` (defaults: KTX2 textures, meshopt geometry), as a user runs it."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "bumpkit", "pack", str(src), "-o", str(out), "-f"], check=True,
                   capture_output=True)
    return time.perf_counter() - t0


def whole_files(inputs, tmp: Path) -> None:
    """File bytes and wall time of the whole ``bumpkit pack`` beside the input and ``gltfpack -cc``
    (whose npm build keeps the images as they are: its gain is geometry only)."""
    print(f"\n{'input':<22} {'what':<26} {'file bytes':>12} {'vs input':>9} {'wall s':>7}")
    for src in inputs:
        rows = [("input", src.stat().st_size, None)]
        out = tmp / f"{src.stem}.packed.glb"
        secs = pack_cli(src, out)
        rows.append(("bumpkit pack (defaults)", out.stat().st_size, secs))
        ref = tmp / f"{src.stem}.gltfpack-file.glb"
        gsecs = pack_gltfpack(src, ref)
        if gsecs is not None:
            rows.append(("gltfpack -cc (images kept)", ref.stat().st_size, gsecs))
        for what, size, secs in rows:
            wall = f"{secs:.2f}" if secs is not None else "-"
            print(f"{src.name[:22]:<22} {what:<26} {size:>12,} {rows[0][1] / size:>8.2f}x {wall:>7}")


def heightfield(folder: Path) -> Path:
    positions, normals, uvs, triangles = meshgen.height_field(708, 708, mirrored_uv=True)
    prim = primitive_tangents(Primitive(positions=positions, normals=normals, uvs=uvs, triangles=triangles))[0]
    flat = io.BytesIO()  # a normal texture, so gltfpack keeps TANGENT and TEXCOORD_0 (it drops unused ones)
    Image.new("RGB", (4, 4), (128, 128, 255)).save(flat, format="PNG")
    return write_glb(folder / "heightfield_1M.glb", [prim], normal_map=flat.getvalue())


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("inputs", nargs="*", type=Path)
    parser.add_argument("--heightfield", action="store_true", help="also the 1M-triangle height field")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        inputs = list(args.inputs) + ([heightfield(tmp)] if args.heightfield else [])
        if not inputs:
            parser.error("name at least one .glb/.gltf or --heightfield")
        print(f"{'input':<22} {'what':<16} {'geometry bytes':>15} {'vs float':>9} {'vs gltfpack':>12} "
              f"{'wall s':>7}  attributes")
        for src in inputs:
            base, names = geometry_bytes(src)
            rows = [("float32 input", base, None, names)]
            out = tmp / f"{src.stem}.bumpkit.glb"
            secs = pack_bumpkit(src, out)
            rows.append(("bumpkit meshopt", *geometry_bytes(out)[:1], secs, geometry_bytes(out)[1]))
            ref = tmp / f"{src.stem}.gltfpack.glb"
            gsecs = pack_gltfpack(src, ref)
            gbytes = None
            if gsecs is not None:
                gbytes, gnames = geometry_bytes(ref)
                rows.append(("gltfpack -cc", gbytes, gsecs, gnames))
            for what, size, secs, attrs in rows:
                vs_g = f"{size / gbytes:.3f}x" if gbytes else "-"
                wall = f"{secs:.2f}" if secs is not None else "-"
                print(f"{src.name[:22]:<22} {what:<16} {size:>15,} {base / size:>8.2f}x {vs_g:>12} {wall:>7}  "
                      f"{','.join(attrs)}")
        whole_files(list(args.inputs), tmp)
    return 0


if __name__ == "__main__":
    sys.exit(main())
