"""The pbr look's speed (figures printed; not a timed test).

1. DamagedHelmet at 1024x1024 with image-based lighting (the default environment), MSAA 4,
   in one process: the once-per-environment prefilter (split sum, CPU) on its own, the
   render without it (median of --repeat, the environment's textures kept on the context:
   target <= 2 s on llvmpipe), and the first render including it; the standard look of
   the same helmet in the same run for comparison.
2. The existing verification (``bumpkit verify`` on Spot + SheetMetal002, 1024x1024, 6
   views) in fresh processes with this tree and with a baseline tree (``--baseline``, a
   worktree of main), alternated, so the pbr changes are seen not to slow it.

    python tools/bench_render_pbr.py [--helmet /work/assets/DamagedHelmet.glb]
                                     [--baseline /work/main] [--repeat N]
"""

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from benchlib import run_child

ROOT = Path(__file__).resolve().parent.parent
TEX = ROOT / "fixtures/textures/SheetMetal002"
SPOT = ROOT / "fixtures/meshes/spot_triangulated.obj"
SIZE = (1024, 1024)


def median_time(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--helmet", default="/work/assets/DamagedHelmet.glb")
    parser.add_argument("--baseline", default="/work/main", help="a checkout of main to compare verify with")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    from bumpkit.io.meshio import load_mesh
    from bumpkit.render import ibl
    from bumpkit.render.context import get_context
    from bumpkit.render.environment import default_environment
    from bumpkit.render.pbr_render import render_pbr
    from bumpkit.render.pipeline import render_mesh
    from bumpkit.render.prepare import prepare_file

    ctx = get_context()
    print(f"renderer: {ctx.info['GL_RENDERER']}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    scene = prepare_file(load_mesh(args.helmet))
    env = default_environment()
    kwargs = dict(size=SIZE, views=["front"], instances=scene.instances)

    t = time.perf_counter()
    ibl.prefilter(env.radiance)
    prefilter_s = time.perf_counter() - t
    ctx.extra.pop("ibl", None)
    t = time.perf_counter()
    render_pbr(scene.meshes, scene.materials, environment=env, **kwargs)
    first_s = time.perf_counter() - t  # prefilter + upload + shader compile + render
    pbr_s = median_time(lambda: render_pbr(scene.meshes, scene.materials, environment=env, **kwargs), args.repeat)
    render_mesh(scene.meshes, scene.materials, **kwargs)  # compile the standard program
    std_s = median_time(lambda: render_mesh(scene.meshes, scene.materials, **kwargs), args.repeat)
    print(f"DamagedHelmet 1024x1024 pbr + IBL: {pbr_s:.3f} s (environment prefiltered), first render "
          f"{first_s:.3f} s including the prefilter of {prefilter_s:.3f} s; standard look {std_s:.3f} s")

    with tempfile.TemporaryDirectory() as tmp:
        def verify(tree):
            env_vars = dict(os.environ, PYTHONPATH=str(tree))
            cmd = [sys.executable, "-m", "bumpkit", "verify", str(SPOT), "--height",
                   str(TEX / "SheetMetal002_1K-PNG_Displacement.png"), "--size", "1024", "--views", "6",
                   "-o", str(Path(tmp) / f"report-{Path(tree).name}"), "-f"]
            run = run_child(cmd, env=env_vars)
            if run.returncode != 0:
                raise SystemExit(f"verify with {tree} failed: {run.stderr_tail}")
            return run.wall

        walls = {ROOT: [], Path(args.baseline): []}
        for _ in range(args.repeat):
            for tree in walls:
                walls[tree].append(verify(tree))
        for tree, times in walls.items():
            print(f"bumpkit verify (Spot, 1024x1024, 6 views), tree {tree}: median {statistics.median(times):.2f} s "
                  f"of {', '.join(f'{x:.2f}' for x in times)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
