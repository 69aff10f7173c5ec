"""Regenerate fixtures/golden/render_*.png (the golden images of tests/test_render_golden.py).

Run after an intended change to a program, check the new images by eye, commit them:

    python tools/make_golden_render.py [-f]
"""

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from test_render_golden import GOLDEN, SCENES, render_golden_scene  # noqa: E402

from bumpkit.io.images import write_image  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-f", "--force", action="store_true", help="overwrite existing goldens")
    args = parser.parse_args()
    GOLDEN.mkdir(parents=True, exist_ok=True)
    for name in sorted(SCENES):
        image = render_golden_scene(name)
        path = GOLDEN / f"render_{name}.png"
        write_image(path, image, force=args.force)
        print(f"{path.relative_to(ROOT)}: {image.shape[1]}x{image.shape[0]}, "
              f"{(image[..., 3] > 0).mean():.0%} covered")
    return 0


if __name__ == "__main__":
    sys.exit(main())
