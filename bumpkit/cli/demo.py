"""``bumpkit demo OUT_DIR``: run every capability on the bundled fixtures.

It is the first thing a new user runs, so it stays honest: every file it lists
was written by the same library calls the other commands use.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..io.bundled import fixtures_dir
from ..errors import OutputError
from . import demo_steps


def register(sub) -> None:
    p = sub.add_parser(
        "demo", help="run every capability on the bundled fixtures",
        description="Run every capability of bumpkit on the bundled fixtures and list what was written.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("out_dir", metavar="OUT_DIR", type=Path, help="directory to write into (created if missing)")
    p.add_argument("-f", "--force", action="store_true", help="overwrite files from an earlier demo run")
    p.set_defaults(func=run)


def run(args) -> int:

    out: Path = args.out_dir
    fixtures = fixtures_dir()
    if out.exists() and not out.is_dir():
        raise OutputError(f"{out}: exists and is not a directory")
    if not args.force:
        existing = [name for name in demo_steps.OUTPUTS if (out / name).exists()]
        if existing:
            raise OutputError(f"{out / existing[0]}: output exists"
                              f"{f' (and {len(existing) - 1} more demo outputs)' if len(existing) > 1 else ''}"
                              "; use --force to overwrite")
    out.mkdir(parents=True, exist_ok=True)
    written: list[tuple[str, Path]] = []
    for title, step in demo_steps.STEPS:
        t0 = time.perf_counter()
        files = step(fixtures, out, args.force)
        dt = time.perf_counter() - t0
        print(f"{title} ({dt:.1f} s)", file=sys.stderr)
        written.extend((title, f) for f in files)
    print(f"bumpkit demo wrote {len(written)} files to {out}/:")
    for _, f in written:
        print(f"  {f}")
    return 0
