"""Peak memory of reading images and of the commands that read them, against the
decoded image size (the memory budget the README states).

Each figure is one child process. "read" runs ``read_image`` alone and reports the
child's VmHWM (peak RSS of its own address space) after the imports and after the
read; the difference over the decoded size is the read's multiple. "command" runs
the CLI under GNU time, beside the same command on a 16 x 16 image in the same run
(the baseline: interpreter, imports, GL context); the difference over the decoded size
is the command's multiple.

    python tools/bench_image_memory.py            # 4096^2 images (about a minute)
    python tools/bench_image_memory.py --size 8192
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from benchlib import run_child  # noqa: E402

from bumpkit.io.images import write_image  # noqa: E402

MIB = 1 << 20

_READ = """
import sys
from bumpkit.io.images import read_image
def hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
import numpy, imagecodecs, OpenEXR, PIL.Image  # the codecs' own footprint is the baseline
base = hwm()
a = read_image(sys.argv[1], max_pixels=1 << 40)
print(base, hwm(), a.nbytes)
"""


def make_images(folder: Path, n: int) -> dict:
    """Smooth test images (they compress like real maps; noise would not)."""
    y, x = np.mgrid[0:n, 0:n].astype(np.float32) / n
    field = 0.5 + 0.25 * np.sin(12 * x) * np.cos(9 * y)
    rgb = np.stack([field, field[::-1], field[:, ::-1]], axis=-1)
    rgba = np.concatenate([rgb, field[..., None]], axis=-1)
    images = {
        "PNG 8-bit gray": ("g8.png", np.round(field * 255).astype(np.uint8)),
        "PNG 8-bit RGB": ("rgb8.png", np.round(rgb * 255).astype(np.uint8)),
        "PNG 16-bit RGBA": ("rgba16.png", np.round(rgba * 65535).astype(np.uint16)),
        "TIFF 16-bit RGB": ("rgb16.tif", np.round(rgb * 65535).astype(np.uint16)),
        "EXR float RGB": ("rgbf.exr", rgb.astype(np.float32)),
    }
    out = {}
    for label, (name, arr) in images.items():
        write_image(folder / name, arr, force=True)
        out[label] = folder / name
    from PIL import Image

    Image.fromarray(np.round(rgb * 255).astype(np.uint8)).save(folder / "rgb8.jpg", quality=90)
    out["JPEG 8-bit RGB (Pillow)"] = folder / "rgb8.jpg"
    write_image(folder / "tiny_g8.png", np.zeros((16, 16), np.uint8), force=True)
    write_image(folder / "tiny_rgb8.png", np.zeros((16, 16, 3), np.uint8), force=True)
    return out


def quad_obj(folder: Path) -> Path:
    obj = folder / "quad.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
                   "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n")
    return obj


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=4096)
    args = ap.parse_args(argv)
    n = args.size
    with tempfile.TemporaryDirectory(prefix="bench_mem_") as tmp:
        folder = Path(tmp)
        images = make_images(folder, n)
        print(f"images {n}x{n}; peak RSS over the baseline, in MiB and as a multiple of the decoded size")
        print(f"{'read_image':<28} {'decoded':>9} {'file':>9} {'baseline':>9} {'peak':>9} {'extra':>9} {'multiple':>8}")
        for label, path in images.items():
            out = subprocess.run([sys.executable, "-c", _READ, str(path)], capture_output=True, text=True,
                                 check=True).stdout.split()
            base, peak, decoded = map(int, out)
            extra = peak - base
            print(f"{label:<28} {decoded / MIB:9.1f} {path.stat().st_size / MIB:9.1f} {base / MIB:9.1f} "
                  f"{peak / MIB:9.1f} {extra / MIB:9.1f} {extra / decoded:8.2f}")

        obj = quad_obj(folder)
        bk = [sys.executable, "-m", "bumpkit"]
        cmds = [
            ("normals 8-bit gray", images["PNG 8-bit gray"], "tiny_g8.png",
             lambda src, o: bk + ["normals", src, "-o", o, "-f"], "n.png"),
            ("normals 16-bit RGBA", images["PNG 16-bit RGBA"], "tiny_rgb8.png",
             lambda src, o: bk + ["normals", src, "--bits", "16", "-o", o, "-f"], "n.png"),
            ("filter blur 8-bit RGB", images["PNG 8-bit RGB"], "tiny_rgb8.png",
             lambda src, o: bk + ["filter", src, "--op", "blur", "-o", o, "-f"], "f.png"),
            ("filter blur 16-bit RGBA", images["PNG 16-bit RGBA"], "tiny_rgb8.png",
             lambda src, o: bk + ["filter", src, "--op", "blur", "-o", o, "-f"], "f.png"),
            ("render 64^2, 8-bit RGB base", images["PNG 8-bit RGB"], "tiny_rgb8.png",
             lambda src, o: bk + ["render", obj, "--base", src, "--size", "64", "-o", o, "-f"], "r.png"),
            ("tangents --normal-map RGB8", images["PNG 8-bit RGB"], "tiny_rgb8.png",
             lambda src, o: bk + ["tangents", obj, "--normal-map", src, "-o", o, "-f"], "t.glb"),
        ]
        print(f"\n{'command':<28} {'decoded':>9} {'baseline':>9} {'peak':>9} {'extra':>9} "
              f"{'multiple':>8} {'wall s':>7}")
        for label, src, tiny, make, out_name in cmds:
            decoded = _decoded_bytes(src)
            small = run_child(make(folder / tiny, folder / ("small_" + out_name)))
            big = run_child(make(src, folder / out_name))
            if big.returncode or small.returncode:
                print(f"{label:<28} failed: {big.stderr_tail or small.stderr_tail}")
                continue
            extra = (big.peak_mib - small.peak_mib) * MIB
            print(f"{label:<28} {decoded / MIB:9.1f} {small.peak_mib:9.1f} {big.peak_mib:9.1f} "
                  f"{extra / MIB:9.1f} {extra / decoded:8.2f} {big.wall:7.2f}")
    return 0


def _decoded_bytes(path: Path) -> int:
    from bumpkit.io.imageheader import read_header

    header = read_header(path.read_bytes(), str(path))
    if header is not None:
        return header.decoded_bytes
    from PIL import Image

    with Image.open(path) as im:
        return im.width * im.height * len(im.getbands())


if __name__ == "__main__":
    sys.exit(main())
