"""The pbr look's speed (figures printed; not a timed test).

1. DamagedHelmet at 1024x1024 with image-based lighting (the default environment), MSAA 4:
   the once-per-environment prefilter (split sum, CPU) on its own, then the render without
   it (the environment's textures kept on the context: target <= 2 s on llvmpipe) and the
   standard look of the same helmet, each timed in a fresh child process per tree (this
   tree and ``--baseline``, a checkout of main's previous commit), alternated, wall and CPU
   (process time: llvmpipe's threads included), so load on a shared machine hits both alike.
2. The existing verification (``bumpkit verify`` on Spot + SheetMetal002, 1024x1024, 6
   views) in fresh processes with this tree and with the baseline tree, alternated, so the
   pbr changes are seen not to slow it.

    python tools/bench_render_pbr.py [--helmet /work/assets/DamagedHelmet.glb]
                                     [--baseline /work/main [--baseline TREE ...]] [--repeat N]
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchlib import run_child

ROOT = Path(__file__).resolve().parent.parent
TEX = ROOT / "fixtures/textures/SheetMetal002"
SPOT = ROOT / "fixtures/meshes/spot_triangulated.obj"
SIZE = (1024, 1024)


def timed(fn) -> tuple[float, float]:
    """(wall, CPU) seconds of one call of ``fn``."""
    wall, cpu = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - wall, time.process_time() - cpu


def child(helmet: str, look: str) -> int:
    """One look's render of the helmet in this process, after a warm-up render; prints JSON."""
    from bumpkit.io.meshio import load_mesh
    from bumpkit.render.pipeline import render_mesh
    from bumpkit.render.prepare import prepare_file

    scene = prepare_file(load_mesh(helmet))
    kwargs = dict(size=SIZE, views=["front"], instances=scene.instances)
    if look == "pbr":
        from bumpkit.render.environment import default_environment
        from bumpkit.render.pbr_render import render_pbr

        env = default_environment()

        def draw():
            render_pbr(scene.meshes, scene.materials, environment=env, **kwargs)
    else:
        def draw():
            render_mesh(scene.meshes, scene.materials, **kwargs)
    first = timed(draw)  # shader compile (and for pbr the prefilter and its upload)
    wall, cpu = timed(draw)
    import bumpkit

    print(json.dumps({"first": first[0], "wall": wall, "cpu": cpu, "package": bumpkit.__file__}))
    return 0


def render_in(tree: Path, helmet: str, look: str) -> dict:
    env = dict(os.environ, PYTHONPATH=f"{tree}{os.pathsep}{ROOT / 'tools'}")
    run = subprocess.run([sys.executable, __file__, "--child", look, "--helmet", helmet], env=env,
                         capture_output=True, text=True, cwd=tree)
    if run.returncode != 0:
        raise SystemExit(f"{look} render with {tree} failed: {run.stderr[-600:]}")
    result = json.loads(run.stdout.strip().splitlines()[-1])
    if not Path(result["package"]).resolve().is_relative_to(Path(tree).resolve()):
        raise SystemExit(f"the child for {tree} imported {result['package']}")
    return result


def summary(runs: list) -> str:
    wall = statistics.median(r["wall"] for r in runs)
    cpu = statistics.median(r["cpu"] for r in runs)
    walls = ", ".join(f"{r['wall']:.2f}" for r in runs)
    first = statistics.median(r["first"] for r in runs)
    return f"median {wall:.3f} s wall, {cpu:.3f} s CPU (walls {walls}; first render {first:.2f} s)"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--helmet", default="/work/assets/DamagedHelmet.glb")
    parser.add_argument("--baseline", action="append", metavar="TREE",
                        help="a checkout to compare with (repeatable; default /work/main)")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--child", choices=("pbr", "standard"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        return child(args.helmet, args.child)

    from bumpkit.render import ibl
    from bumpkit.render.environment import default_environment

    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    env = default_environment()
    wall, cpu = timed(lambda: ibl.prefilter(env.radiance))
    print(f"prefilter of the default environment: {wall:.3f} s wall, {cpu:.3f} s CPU (once per "
          "environment; kept on disk by bumpkit render)")
    trees = [ROOT, *(Path(b) for b in args.baseline or ["/work/main"])]
    looks = {tree: ("pbr", "standard") if (tree / "bumpkit/render/pbr_render.py").is_file() else ("standard",)
             for tree in trees}
    renders = {(tree, look): [] for tree in trees for look in looks[tree]}
    for _ in range(args.repeat):
        for tree in trees:
            for look in looks[tree]:
                renders[tree, look].append(render_in(tree, args.helmet, look))
    for (tree, look), runs in renders.items():
        print(f"DamagedHelmet 1024x1024 {look} look, tree {tree}: {summary(runs)}")
    print(f"load average {os.getloadavg()[0]:.1f}")

    with tempfile.TemporaryDirectory() as tmp:
        def verify(tree):
            env_vars = dict(os.environ, PYTHONPATH=str(tree))
            cmd = [sys.executable, "-m", "bumpkit", "verify", str(SPOT), "--height",
                   str(TEX / "SheetMetal002_1K-PNG_Displacement.png"), "--size", "1024", "--views", "6",
                   "-o", str(Path(tmp) / f"report-{Path(tree).name}"), "-f"]
            run = run_child(cmd, env=env_vars)
            if run.returncode != 0:
                raise SystemExit(f"verify with {tree} failed: {run.stderr_tail}")
            return run

        runs = {tree: [] for tree in trees}
        for _ in range(args.repeat):
            for tree in runs:
                runs[tree].append(verify(tree))
        for tree, done in runs.items():
            walls = ", ".join(f"{r.wall:.2f}" for r in done)
            print(f"bumpkit verify (Spot, 1024x1024, 6 views), tree {tree}: median "
                  f"{statistics.median(r.wall for r in done):.2f} s wall of {walls}, "
                  f"{statistics.median(r.cpu for r in done):.2f} s CPU")
    return 0


if __name__ == "__main__":
    sys.exit(main())
