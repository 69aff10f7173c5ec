"""Mutation fuzzer for the OBJ reader: every input ends, reads the same in any number of pieces, and is a valid
mesh or one InputError.

Mutates the files of ``--corpus`` (byte flips, inserted OBJ tokens and hostile
numbers, deleted and repeated spans, lines spliced from other files) and checks
on each result:

- ``parse_obj`` returns the same status and arrays in 1, 3 and 8 pieces;
- ``load_mesh`` returns primitives that pass validation, or raises ``InputError``
  with a one-line message naming the file; any other exception is a failure.

A hang is caught by whoever runs this with a timeout (the test suite does).

    python tools/fuzz_obj.py [--seed 0] [--iterations 2000] [--seconds S] [--save DIR]
        [--module PATH]

``--module`` loads another build of ``bumpkit._native`` for the OBJ kernels, e.g. one
made with ``-fsanitize=address,undefined`` (run python with the sanitizer runtimes
preloaded: ``LD_PRELOAD="$(gcc -print-file-name=libasan.so) $(gcc -print-file-name=libubsan.so)"``).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from fuzzlib import add_budget_arguments, run_cases, use_native  # tools/, the script's folder

ROOT = Path(__file__).resolve().parent.parent
CORPUS = ROOT / "tests" / "corpus" / "obj"

TOKENS = [b"f ", b"v ", b"vt ", b"vn ", b"/", b"//", b"-", b"0", b"1", b"-1", b"3", b"99", b"\n",
          b"\r\n", b"#", b" ", b"\t", b".", b"e", b"e-", b"E+", b"nan", b"inf", b"Infinity",
          b"18446744073709551615", b"9223372036854775808", b"-9223372036854775809",
          b"1e18446744073709551617", b"0e99999", b"1e-400", b"4e38", b"3.4028235e38",
          b"\x00", b"\x01", b"\x0b", b"\x0c", b"\x1f", b"\xe9", b"\xff", b"mtllib m.mtl\n",
          b"usemtl x\n", b"l 1 2\n", b"o x\n", b"g\n", b"s off\n"]


def mutate(data: bytes, rng: np.random.Generator, others: list[bytes]) -> bytes:
    buf = bytearray(data)
    for _ in range(int(rng.integers(1, 5))):
        op = int(rng.integers(6))
        at = int(rng.integers(len(buf) + 1))
        if op == 0 and buf:  # flip a byte
            buf[min(at, len(buf) - 1)] = int(rng.integers(256))
        elif op in (1, 2):  # insert a token
            buf[at:at] = TOKENS[int(rng.integers(len(TOKENS)))]
        elif op == 3 and buf:  # delete a span
            del buf[at:at + int(rng.integers(1, 16))]
        elif op == 4:  # repeat a span
            span = bytes(buf[at:at + int(rng.integers(1, 64))])
            buf[at:at] = span * int(rng.integers(1, 4))
        else:  # splice in a line of another file
            lines = others[int(rng.integers(len(others)))].splitlines(keepends=True)
            if lines:
                buf[at:at] = lines[int(rng.integers(len(lines)))]
    return bytes(buf)


def check(data: bytes, path: Path) -> str | None:
    """None when every property holds, else what failed."""
    from bumpkit.errors import InputError
    from bumpkit.io.meshio import load_mesh
    from bumpkit.io.objparse import parse_obj

    arr = np.frombuffer(data, np.uint8)
    runs = [parse_obj(arr, chunks) for chunks in (1, 3, 8)]
    for other in runs[1:]:
        if other[0] != runs[0][0]:
            return f"status depends on the pieces: {runs[0][0]} vs {other[0]}"
        if runs[0][0] != 0:
            continue
        # status, pos, col, tex, nrm, tri_v, tri_t, tri_n, n_colour (col is
        # only written where a v line has a colour)
        fields = [1, 3, 4, 5, 6, 7] + ([2] if runs[0][8] == len(runs[0][1]) else [])
        if other[8] != runs[0][8] or any(runs[0][f].tobytes() != other[f].tobytes() for f in fields):
            return "arrays depend on the pieces"
    path.write_bytes(data)
    try:
        mesh = load_mesh(path)
    except InputError as exc:
        msg = str(exc)
        if "\n" in msg or str(path) not in msg:
            return f"error message not one line naming the file: {msg!r}"
        return None
    except Exception as exc:  # noqa: BLE001 - any other exception is what we look for
        return f"{type(exc).__name__}: {exc}"
    for prim in mesh.primitives:
        n = prim.n_vertices
        if prim.n_triangles == 0 or prim.triangles.min() < 0 or prim.triangles.max() >= n:
            return "a primitive with no triangles or indices out of range"
        for a in (prim.positions, prim.uvs):  # NaN normals are repaired later, not refused
            if a is not None and (len(a) != n or not np.isfinite(a).all()):
                return "an attribute with the wrong length or NaN/Inf"
        if prim.normals is not None and len(prim.normals) != n:
            return "normals of the wrong length"
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_budget_arguments(ap, iterations=2000)
    ap.add_argument("--corpus", type=Path, default=CORPUS)
    ap.add_argument("--save", type=Path, default=None, help="write failing inputs here")
    ap.add_argument("--module", default=None, help="another build of bumpkit._native")
    args = ap.parse_args(argv)
    if args.module:
        from bumpkit.io import objparse

        use_native(args.module, objparse)  # the OBJ kernels of another build
    import warnings

    warnings.simplefilter("ignore")  # trimesh warns on some mangled files
    seeds = [p.read_bytes() for p in sorted(args.corpus.glob("*.obj"))]
    rng = np.random.default_rng(args.seed)
    with tempfile.TemporaryDirectory(prefix="fuzz_obj_") as tmp:
        path = Path(tmp) / "case.obj"

        def case(i):
            data = mutate(seeds[int(rng.integers(len(seeds)))], rng, seeds)
            problem = check(data, path)
            if problem and args.save:
                args.save.mkdir(parents=True, exist_ok=True)
                (args.save / f"fail_{args.seed}_{i}.obj").write_bytes(data)
            return problem and f"{problem}\n  input: {data!r}"

        i, failures, seconds = run_cases(args, case)
    print(f"{i} inputs from {len(seeds)} seeds in {seconds:.1f} s, "
          f"seed {args.seed}: {failures} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(main())
