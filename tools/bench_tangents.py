"""Benchmark bumpkit's MikkTSpace tangents against meshoptimizer and the references.

On the two 1M-triangle meshes of issue 21 (``meshgen.height_field(708, 708,
mirrored_uv=True)`` and ``meshgen.scan_like()``: irregular valence, degenerate and
zero-UV-area triangles), in one process, alternating round by round so that load
on a shared machine hits every column alike:

* bumpkit ``corner_tangents`` on 1 and on 2 threads (``BUMPKIT_THREADS``), with the
  time of each of the six MikkTSpace stages (``corner_frames(stage_seconds=...)``)
  and of the rest (validation, frame repair);
* meshoptimizer's ``meshopt_generateTangents(..., meshopt_TangentCompatible)``,
  compiled here with ``-O3`` from a meshoptimizer source tree (``--meshopt-src``);
* the native reference ``mikktspace.c`` (``--mikktspace-src``, driven by
  tools/peers/mikk_ref_driver.c), run once per mesh: its output is compared with
  bumpkit's raw frames bit for bit, and it is timed on that run (it takes minutes on
  the scan-like mesh);
* the npm ``mikktspace`` WASM build (tools/node), run once per mesh.

    python tools/bench_tangents.py --meshopt-src ~/src/meshoptimizer \\
        --mikktspace-src ~/src/MikkTSpace [--mesh both] [--repeat 5]

The peers are built into build/peers/ (ignored by git); their sources are never part
of bumpkit. Times are the best of ``--repeat`` rounds after a warm-up call; the
ratio column is meshoptimizer's time over the row's, on the same thread count
(meshoptimizer is single-threaded), so >= 1.0 means at least as fast.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BUILD = ROOT / "build" / "peers"
sys.path.insert(0, str(ROOT / "tests"))

_c = ctypes.c_void_p


def _source(root: Path, name: str) -> Path:
    for cand in (root / name, root / "src" / name):
        if cand.is_file():
            return cand
    raise SystemExit(f"bench_tangents: {name} not found in {root} or {root / 'src'}")


def _build(out: Path, compiler: str, sources: list[Path], includes: list[Path]) -> Path:
    """Compile the sources into a shared library (once: rebuilt when a source is newer)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    if not out.exists() or any(s.stat().st_mtime > out.stat().st_mtime for s in sources):
        cmd = [compiler, "-O3", "-shared", "-fPIC", *(f"-I{i}" for i in includes),
               "-o", str(out), *map(str, sources), "-lm"]
        subprocess.run(cmd, check=True)
    return out


class Meshopt:
    """meshopt_generateTangents from a meshoptimizer source tree."""

    def __init__(self, src: Path):
        t = _source(src, "tangentspace.cpp")
        lib = _build(BUILD / "libmeshopt_tangents.so", "g++",
                     [t, _source(src, "allocator.cpp")], [t.parent])
        self.lib = ctypes.CDLL(str(lib))
        header = (t.parent / "meshoptimizer.h").read_text()
        self.version = next((ln.split()[2] for ln in header.splitlines()
                             if ln.startswith("#define MESHOPTIMIZER_VERSION ")), "?")

    def __call__(self, p, n, uv, tri):
        idx = np.ascontiguousarray(tri, np.uint32)
        out = np.empty((len(tri), 3, 4), np.float32)
        size = ctypes.c_size_t
        self.lib.meshopt_generateTangents(
            _c(out.ctypes.data), _c(idx.ctypes.data), size(idx.size), _c(p.ctypes.data),
            size(len(p)), size(12), _c(n.ctypes.data), size(12), _c(uv.ctypes.data), size(8),
            ctypes.c_uint(1))                       # meshopt_TangentCompatible
        return out


class NativeReference:
    """genTangSpaceDefault of mikktspace.c on the corner list (tools/peers)."""

    def __init__(self, src: Path):
        c = _source(src, "mikktspace.c")
        driver = ROOT / "tools" / "peers" / "mikk_ref_driver.c"
        self.lib = ctypes.CDLL(str(_build(BUILD / "libmikk_ref.so", "gcc", [c, driver],
                                          [c.parent])))

    def __call__(self, p, n, uv, tri):
        idx = np.ascontiguousarray(tri, np.int32)
        out = np.empty((len(tri), 3, 4), np.float32)
        ok = self.lib.mikk_ref_corners(_c(p.ctypes.data), _c(n.ctypes.data), _c(uv.ctypes.data),
                                       _c(idx.ctypes.data), ctypes.c_int(len(tri)),
                                       _c(out.ctypes.data))
        if ok != 1:
            raise RuntimeError("native mikktspace.c: genTangSpaceDefault failed")
        return out


def _mesh(kind: str):
    from bumpkit.mesh import meshgen

    if kind == "scan_like":
        return meshgen.scan_like()                             # ~1,000,000 triangles
    return meshgen.height_field(708, 708, mirrored_uv=True)    # 1,002,528 triangles


def _angle_deg(a, b):
    a = a.reshape(-1, 4)[:, :3].astype(np.float64)
    b = b.reshape(-1, 4)[:, :3].astype(np.float64)
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.sum(a * b, axis=1)))


def _with_threads(k, fn):
    def run():
        old = os.environ.get("BUMPKIT_THREADS")
        os.environ["BUMPKIT_THREADS"] = str(k)
        try:
            return fn()
        finally:
            if old is None:
                del os.environ["BUMPKIT_THREADS"]
            else:
                os.environ["BUMPKIT_THREADS"] = old
    return run


def bench_mesh(kind, args, meshopt, native):
    from bumpkit.mesh.tangents.compute import corner_tangents
    from bumpkit.mesh.tangents.mikktspace import STAGES, corner_frames

    mesh = _mesh(kind)
    p, n, uv, tri = mesh
    print(f"\n== {kind}: {len(tri):,} triangles, {len(p):,} vertices")

    # the timed columns, alternating round by round
    columns = {f"bumpkit corner_tangents, {k} thread{'s' * (k > 1)}":
               _with_threads(k, lambda: corner_tangents(*mesh)) for k in (1, 2)}
    if meshopt is not None:
        columns[f"meshoptimizer {meshopt.version} generateTangents (Compatible)"] = \
            lambda: meshopt(*mesh)
    stage_runs = {k: [] for k in (1, 2)}
    for k in (1, 2):
        stage_runs[k].append(np.zeros(6))
        _with_threads(k, lambda: corner_frames(*mesh, stage_seconds=stage_runs[k][-1]))()
    for fn in columns.values():                              # warm-up
        fn()
    times = {name: [] for name in columns}
    for _ in range(args.repeat):
        for name, fn in columns.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
        for k in (1, 2):
            sec = np.zeros(6)
            _with_threads(k, lambda: corner_frames(*mesh, stage_seconds=sec))()
            stage_runs[k].append(sec)
    best = {name: min(t) for name, t in times.items()}
    mo_name = next((name for name in best if name.startswith("meshoptimizer")), None)
    width = 52

    def row(name, secs, note=""):
        ratio = f"{best[mo_name] / secs:12.2f}" if mo_name else ""
        print(f"{name:{width}}  {secs:7.3f}  {ratio}{note}", flush=True)

    print(f"{'':{width}}  seconds  meshopt/this")
    for name, secs in best.items():
        row(name, secs)
    for k in (1, 2):
        st = np.min(np.array(stage_runs[k]), axis=0)
        total = best[f"bumpkit corner_tangents, {k} thread{'s' * (k > 1)}"]
        parts = "  ".join(f"{s} {v * 1000:.0f}" for s, v in zip(STAGES, st))
        print(f"stages, {k} thread{'s' * (k > 1)} (ms, best of {len(stage_runs[k])}): {parts}  "
              f"| rest {max(total - st.sum(), 0) * 1000:.0f}", flush=True)

    # the references, once each (the reference's DegenEpilogue searches every
    # triangle for each degenerate one: minutes on the scan-like mesh)
    raw = corner_frames(*mesh)
    exact = None
    if native is not None:
        t0 = time.perf_counter()
        ref = native(*mesh)
        row("native mikktspace.c genTangSpaceDefault (1 run)", time.perf_counter() - t0)
        exact = (np.array_equal(raw.tangent, ref[..., :3]),
                 np.array_equal(np.where(raw.orient, 1.0, -1.0), ref[..., 3]))
        print(f"bumpkit raw frames == native mikktspace.c: tangent {exact[0]}, w {exact[1]}")
        if meshopt is not None:
            mo = meshopt(*mesh)
            reached = raw.reached.reshape(-1)
            dev = _angle_deg(mo, ref)[reached]
            print(f"meshoptimizer vs native reference (reached corners): max {dev.max():.3g} deg, "
                  f"w differs on {int((mo[..., 3] != ref[..., 3]).reshape(-1)[reached].sum()):,}",
                  flush=True)
    if not args.no_npm:
        from mikktspace_ref import available, reference_corner_tangents

        why = available()
        if why:
            print(f"npm reference skipped: {why}")
        else:
            try:
                npm, ms = reference_corner_tangents(*mesh, timeout=args.npm_timeout)
            except subprocess.TimeoutExpired:
                print(f"npm mikktspace (WASM): not done after {args.npm_timeout:.0f} s")
            else:
                row("npm mikktspace (WASM) generateTangents (1 run)", ms / 1000.0)
                print(f"bumpkit raw frames == npm reference: tangent "
                      f"{np.array_equal(raw.tangent, npm[..., :3])}, w "
                      f"{np.array_equal(np.where(raw.orient, 1.0, -1.0), npm[..., 3])}")
    return exact is None or all(exact)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--mesh", choices=("height_field", "scan_like", "both"), default="both")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--meshopt-src", type=Path, help="meshoptimizer source tree (or its src/)")
    ap.add_argument("--mikktspace-src", type=Path, help="folder holding mikktspace.c/.h")
    ap.add_argument("--no-npm", action="store_true", help="skip the npm WASM reference")
    ap.add_argument("--npm-timeout", type=float, default=900.0,
                    help="seconds the npm reference may take per mesh")
    args = ap.parse_args(argv)

    meshopt = Meshopt(args.meshopt_src) if args.meshopt_src else None
    native = NativeReference(args.mikktspace_src) if args.mikktspace_src else None
    print(f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}"
          + ("" if meshopt else "; meshoptimizer column skipped (--meshopt-src)")
          + ("" if native else "; native reference skipped (--mikktspace-src)"))
    ok = True
    for kind in (("height_field", "scan_like") if args.mesh == "both" else (args.mesh,)):
        ok &= bench_mesh(kind, args, meshopt, native)
    print(f"\nload average at the end {os.getloadavg()[0]:.2f}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
