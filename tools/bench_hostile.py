"""Time bumpkit on small files built to trigger quadratic work, beside benign files of the same size.

Two hostile inputs, each beside a benign one of the same size measured in the same run:

- ``obj``: an OBJ of ``--faces`` faces ``f 1/i/1 2/i/1 3/i/1`` (three positions, one
  UV per face: every position is shared by ``--faces`` distinct vertices), read
  with the compiled OBJ reader; benign: the same number of faces on their own
  positions.
- ``fan``: ``--faces`` triangles (0, 1, i + 2) that all run along the edge 0 -> 1 the
  same way round (no pair of them can be neighbours), through ``compute_tangents``
  (MikkTSpace); benign: a height field with as many triangles.

    python tools/bench_hostile.py [--faces 100000] [--repeat 3] [--timeout 120]

Each case runs in a child process (a quadratic case can take minutes) and is stopped
after ``--timeout`` seconds; the target is <= 2 s for every hostile case at 100k faces.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

CHILD = {
    "obj": """
        from pathlib import Path
        import numpy as np
        from benchlib import best_of
        from bumpkit.io.obj import read_obj_fast
        k, hostile, path = {faces}, {hostile}, Path({path!r})
        if hostile:
            text = "v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nvn 0 0 1\\n"
            text += "".join(f"vt {{i / k:.6f}} 0.5\\n" for i in range(k))
            text += "".join(f"f 1/{{i}}/1 2/{{i}}/1 3/{{i}}/1\\n" for i in range(1, k + 1))
        else:
            text = "".join(f"v {{i}} 0 0\\nv {{i}} 1 0\\nv {{i}} 0 1\\n" for i in range(k))
            text += "vn 0 0 1\\n" + "".join(f"vt {{i / k:.6f}} 0.5\\n" for i in range(k))
            text += "".join(f"f {{3 * i + 1}}/{{i + 1}}/1 {{3 * i + 2}}/{{i + 1}}/1 {{3 * i + 3}}/{{i + 1}}/1\\n"
                            for i in range(k))
        path.write_text(text)
        prim = read_obj_fast(path, chunks=1).primitives[0]
        assert prim.n_triangles == k and prim.n_vertices == 3 * k
        print(best_of(lambda: read_obj_fast(path, chunks=1), {repeat}), path.stat().st_size)
        """,
    "fan": """
        import numpy as np
        from benchlib import best_of
        from bumpkit.mesh import meshgen
        from bumpkit.mesh.tangents.compute import compute_tangents
        k, hostile = {faces}, {hostile}
        if hostile:
            i = np.arange(k)
            a = 2 * np.pi * i / k
            p = np.concatenate([[[0, 0, 0], [1, 0, 0]],
                                np.stack([0.5 + 0 * a, np.cos(a), np.sin(a)], 1)]).astype(np.float32)
            n = np.tile(np.float32([0, 0, 1]), (k + 2, 1))
            uv = np.concatenate([[[0, 0], [1, 0]], np.stack([0.5 + 0 * a, 0.1 + i / k], 1)]).astype(np.float32)
            tri = np.stack([0 * i, 0 * i + 1, i + 2], 1)
        else:
            side = int(round((k / 2) ** 0.5))
            p, n, uv, tri = meshgen.height_field(side + 1, side + 1)
        r = compute_tangents(p, n, uv, tri)
        assert np.isfinite(r.tangents).all()
        print(best_of(lambda: compute_tangents(p, n, uv, tri), {repeat}), len(tri))
        """,
}


def run_case(case: str, hostile: bool, args, work: Path):
    code = textwrap.dedent(CHILD[case]).format(faces=args.faces, hostile=hostile, repeat=args.repeat,
                                               path=str(work / f"{case}_{int(hostile)}.obj"))
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parent))
    try:
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=args.timeout, env=env)
    except subprocess.TimeoutExpired:
        return None, f"> {args.timeout} s (stopped)"
    if done.returncode != 0:
        return None, "failed: " + done.stderr.strip().splitlines()[-1]
    secs, size = done.stdout.split()
    return float(secs), size


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--faces", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=120.0)
    args = ap.parse_args(argv)
    print(f"{args.faces:,} faces; best of {args.repeat}; {os.cpu_count()} CPUs, "
          f"load average {os.getloadavg()[0]:.2f}")
    labels = {"obj": ("read_obj_fast, OBJ with one position shared by every face", "bytes"),
              "fan": ("compute_tangents, triangles along one edge the same way", "triangles")}
    with tempfile.TemporaryDirectory(prefix="bench_hostile_") as tmp:
        for case in ("obj", "fan"):
            bad, bad_size = run_case(case, True, args, Path(tmp))
            good, good_size = run_case(case, False, args, Path(tmp))
            what, unit = labels[case]
            fmt = lambda t, s: f"{t:7.3f} s ({s} {unit})" if t is not None else s  # noqa: E731
            ratio = f"{bad / good:6.1f}x" if bad is not None and good else "   n/a"
            verdict = "ok" if bad is not None and bad <= 2.0 else "over 2 s"
            print(f"{what}: hostile {fmt(bad, bad_size)}, benign {fmt(good, good_size)}, "
                  f"hostile/benign {ratio} [{verdict}]")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
