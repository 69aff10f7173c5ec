"""Fixed-seed runs of tools/fuzz_bake.py (random meshes and options into bake_maps: finite maps
in range, or one InputError) and tools/fuzz_recipes.py (random paths and placeholders into a
batch plan: refused at RECIPE:LINE, or every output inside the output root)."""

import subprocess
import sys
from pathlib import Path

import pytest

TOOLS = Path(__file__).resolve().parent.parent / "tools"


@pytest.mark.parametrize("tool, seed, iterations", [("fuzz_bake.py", 7, 300), ("fuzz_recipes.py", 7, 300)])
def test_a_short_fuzz_run_finds_nothing(tool, seed, iterations):
    try:
        done = subprocess.run([sys.executable, str(TOOLS / tool), "--seed", str(seed), "--iterations", str(iterations)],
                              capture_output=True, text=True, timeout=240)
    except subprocess.TimeoutExpired:
        pytest.fail(f"{tool} did not finish {iterations} cases within 240 s: a case that hangs")
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-3000:]
    assert f"{iterations} " in done.stdout and "0 failures" in done.stdout, done.stdout[-2000:]
