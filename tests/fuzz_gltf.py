"""Fuzz the glTF reader (and the writer on what it accepts) with a fixed seed.

Each case mutates the valid GLB of ``hostile_gltf.base_gltf``: JSON numbers replaced
by boundary values (negative, zero, huge, fractional, strings, null), keys deleted,
or bytes of the binary chunk (or of the whole file) overwritten. Every case must end
in a result or an :class:`bumpkit.InputError`; any other exception is a failure.
A crash or hang shows as the process dying or timing out: the test runs this script
in a child process with a timeout, and the last ``case N`` line printed names the case.

``--base meshopt`` mutates that document packed by :func:`bumpkit.pack.geometry.pack_geometry`
(quantised, EXT_meshopt_compression views) instead: the decoder path of the reader.

Usage: ``python tests/fuzz_gltf.py --seed 1 --cases 500 --keep DIR``; prints one
JSON summary line last and exits 1 when any case failed. ``--keep`` writes the
outputs of accepted cases there (for the validator).
"""

from __future__ import annotations

import argparse
import copy
import json
import random
import sys
import tempfile
import traceback
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from hostile_gltf import base_gltf, glb  # noqa: E402

from bumpkit.errors import InputError  # noqa: E402
from bumpkit.io.gltf_read import read_gltf  # noqa: E402
from bumpkit.io.gltf_write import _build, gltf_bytes  # noqa: E402
from bumpkit.pack.geometry import pack_geometry  # noqa: E402
from bumpkit.pack.options import PackOptions  # noqa: E402

_VALUES = [-2 ** 63, -2 ** 31, -4000000, -64, -4, -1, 0, 1, 2, 3, 4, 5, 6, 7, 8, 11, 12, 16, 63, 64, 127, 128,
           200, 252, 253, 255, 256, 4096, 65535, 65536, 2 ** 31 - 1, 2 ** 31, 2 ** 32, 2 ** 63, 200_000_000,
           0.5, 1.5, -0.0, 1e308, "0", "", None, True, False, [], {}]


def _numbers(obj, path=()):
    """Paths of every number (and bool) in the JSON tree."""
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _numbers(v, path + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _numbers(v, path + (i,))
    elif isinstance(obj, (int, float)):
        yield path


def _keys(obj, path=()):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield path + (k,)
            yield from _keys(v, path + (k,))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _keys(v, path + (i,))


def _set(obj, path, value):
    for key in path[:-1]:
        obj = obj[key]
    if value is _DELETE:
        del obj[path[-1]]
    else:
        obj[path[-1]] = value


_DELETE = object()


def mutate(rng: random.Random, gltf: dict, blob: bytes) -> bytes:
    gltf = copy.deepcopy(gltf)
    kind = rng.random()
    if kind < 0.6:
        numbers = list(_numbers(gltf))
        for path in rng.sample(numbers, rng.randint(1, 3)):
            old = gltf
            for key in path:
                old = old[key]
            choice = rng.random()
            value = rng.choice(_VALUES) if choice < 0.7 else (old + rng.choice([-1, 1, -4, 4]) if choice < 0.9
                                                                else old * rng.choice([2, 16, 1000]))
            _set(gltf, path, value)
    elif kind < 0.75:
        _set(gltf, rng.choice(list(_keys(gltf))), _DELETE)
    if kind >= 0.6 and rng.random() < 0.5 or kind >= 0.9:
        data = bytearray(blob)
        for _ in range(rng.randint(1, 16)):
            data[rng.randrange(len(data))] = rng.randrange(256)
        blob = bytes(data)
    out = glb(gltf, blob)
    if kind >= 0.95:  # anywhere in the file: headers, chunk lengths, JSON text
        data = bytearray(out)
        for _ in range(rng.randint(1, 4)):
            data[rng.randrange(len(data))] = rng.randrange(256)
        out = bytes(data)
    return out


def meshopt_gltf() -> tuple[dict, bytes]:
    """``base_gltf()`` packed with meshopt: its JSON and binary chunk."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "base.glb"
        path.write_bytes(glb(*base_gltf()))
        mesh = read_gltf(path)
        doc, packer, _, _ = pack_geometry(*_build(mesh.primitives, source=mesh), PackOptions(geometry="meshopt"))
    return json.loads(doc.gltf_to_json()), packer.blob()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--cases", type=int, default=500)
    parser.add_argument("--keep", type=Path, default=None)
    parser.add_argument("--base", choices=("plain", "meshopt"), default="plain")
    args = parser.parse_args(argv)
    rng = random.Random(args.seed)
    gltf, blob = base_gltf() if args.base == "plain" else meshopt_gltf()
    accepted = refused = 0
    failures = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "case.glb"
        for case in range(args.cases):
            print(f"case {case}", flush=True)
            path.write_bytes(mutate(rng, gltf, blob))
            try:
                mesh = read_gltf(path)
                data = gltf_bytes(mesh.primitives, source=mesh)
            except InputError:
                refused += 1
                continue
            except Exception:  # noqa: BLE001 - the failure being hunted
                failures.append({"case": case, "error": traceback.format_exc(limit=3).strip().splitlines()[-1]})
                if args.keep is not None:
                    args.keep.mkdir(parents=True, exist_ok=True)
                    (args.keep / f"failure_{case}.glb").write_bytes(path.read_bytes())
                continue
            accepted += 1
            if args.keep is not None:
                args.keep.mkdir(parents=True, exist_ok=True)
                (args.keep / f"accepted_{case}.glb").write_bytes(data)
                (args.keep / f"input_{case}.glb").write_bytes(path.read_bytes())
    print(json.dumps({"cases": args.cases, "accepted": accepted, "refused": refused, "failures": failures}))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
