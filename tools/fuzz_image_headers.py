"""Mutation fuzzer for bumpkit's image header parsers and decoders (PNG, EXR, TIFF).

Each round takes a file of the corpus (tests/corpus/images), mutates it (byte and
bit flips, 32-bit fields overwritten with hostile values such as -8 or 0xFFFFFF00,
truncation, a duplicated or spliced range), and feeds it to
``imageheader.read_header`` and ``images.decode_image`` under a small pixel limit.
Each must return or raise ``InputError``; any other exception is a finding. A hang is
found by running this under a timeout (tests/test_hostile_images.py does).

    python tools/fuzz_image_headers.py --seed 0 --rounds 3000
    python tools/fuzz_image_headers.py --seconds 600 --save-findings out/  # a longer hunt

Prints one summary line; exit status 1 when something other than InputError was raised.
"""

from __future__ import annotations

import argparse
import random
import struct
import sys
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
CORPUS = HERE.parent / "tests" / "corpus" / "images"
HOSTILE_INTS = (0, 1, 2, 7, 8, 15, 16, 255, 0x7FFF, 0x8000, 0xFFFF, 0x7FFFFFFF, 0x80000000,
                0xFFFFFF00, 0xFFFFFFF8, 0xFFFFFFFF, 65536, 1 << 24)


def mutate(data: bytes, rng: random.Random) -> bytes:
    buf = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(7)
        if not buf:
            break
        i = rng.randrange(len(buf))
        if op == 0:
            buf[i] = rng.randrange(256)
        elif op == 1:
            buf[i] ^= 1 << rng.randrange(8)
        elif op in (2, 3) and i + 4 <= len(buf):  # a 32-bit field, either byte order
            v = rng.choice(HOSTILE_INTS)
            buf[i:i + 4] = struct.pack("<I" if op == 2 else ">I", v & 0xFFFFFFFF)
        elif op == 4:
            del buf[rng.randrange(len(buf)):]
        elif op == 5:  # duplicate a range (a second IHDR, a second dataWindow, a repeated tag)
            j = rng.randrange(len(buf))
            a, b = min(i, j), max(i, j)
            buf[b:b] = buf[a:min(b, a + 64)]
        else:
            buf[i:i] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 16)))
    return bytes(buf)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rounds", type=int, default=3000)
    ap.add_argument("--seconds", type=float, default=None, help="run this long instead of --rounds")
    ap.add_argument("--corpus", type=Path, default=CORPUS)
    ap.add_argument("--save-findings", type=Path, default=None)
    ap.add_argument("--save-current", type=Path, default=None,
                    help="write each input here before trying it (finds the one that crashes a decoder)")
    args = ap.parse_args(argv)

    from bumpkit.errors import InputError
    from bumpkit.io.imageheader import read_header
    from bumpkit.io.images import decode_image, quiet_decoders

    seeds = sorted(p for p in args.corpus.iterdir() if p.is_file())
    corpus = [p.read_bytes() for p in seeds]
    rng = random.Random(args.seed)
    findings, rounds, accepted = [], 0, 0
    end = time.monotonic() + args.seconds if args.seconds else None
    while (rounds < args.rounds) if end is None else (time.monotonic() < end):
        data = mutate(rng.choice(corpus), rng)
        rounds += 1
        if args.save_current:
            args.save_current.write_bytes(data)
        try:
            with quiet_decoders():
                read_header(data, "fuzz")
                decode_image(data, "fuzz", max_pixels=1 << 16)
            accepted += 1
        except InputError:
            pass
        except Exception:  # noqa: BLE001 - every other exception is a finding
            findings.append((data, traceback.format_exc(limit=3)))
            if args.save_findings:
                args.save_findings.mkdir(parents=True, exist_ok=True)
                (args.save_findings / f"finding{len(findings)}.bin").write_bytes(data)
    for data, tb in findings[:3]:
        print(tb.strip().splitlines()[-1], file=sys.stderr)
    print(f"fuzz_image_headers: seed {args.seed}, {rounds} inputs from {len(corpus)} seeds, "
          f"{accepted} decoded, {len(findings)} findings")
    return 1 if findings else 0


if __name__ == "__main__":
    sys.exit(main())
