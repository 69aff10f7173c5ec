"""Generate bumpkit's default environment, ``bumpkit/envs/studio.hdr`` (a procedural studio sky).

No photograph: a sky gradient over a dim ground, a large soft key light above right of
the front (+Z) and a weaker fill on the left behind, so glossy and metal surfaces show a
highlight and a horizon. Equirectangular, 256x128, in bumpkit's mapping
(:mod:`bumpkit.render.ibl`: the image centre looks along -Z, row 0 is +Y). The file is
bumpkit's own (MIT, as the project); rerun this script to regenerate it::

    python tools/make_default_env.py [-o bumpkit/envs/studio.hdr]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bumpkit.io.hdr import encode_radiance
from bumpkit.io.outputs import write_bytes_atomic
from bumpkit.render.ibl import equirect_directions

WIDTH, HEIGHT = 256, 128
#: (direction towards the light, linear RGB radiance, angular radius in degrees)
LIGHTS = [((0.5, 0.6, 0.7), (14.0, 13.5, 12.5), 14.0),
          ((-0.8, 0.35, -0.5), (3.0, 3.2, 3.6), 20.0)]


def studio(height: int = HEIGHT, width: int = WIDTH) -> np.ndarray:
    d, _ = equirect_directions(height, width)
    y = d[..., 1:2]
    horizon = np.array([1.0, 0.97, 0.92], np.float32)
    zenith = np.array([0.40, 0.55, 0.85], np.float32)
    ground = np.array([0.22, 0.20, 0.18], np.float32)
    sky = horizon + (zenith - horizon) * np.sqrt(np.clip(y, 0.0, 1.0))
    blend = np.clip((y + 0.03) / 0.06, 0.0, 1.0)
    env = ground + (sky - ground) * blend * blend * (3.0 - 2.0 * blend)
    for toward, color, radius in LIGHTS:
        t = np.asarray(toward, np.float32) / np.linalg.norm(toward)
        angle = np.degrees(np.arccos(np.clip(d @ t, -1.0, 1.0)))[..., None]
        env = env + np.asarray(color, np.float32) * np.exp(-0.5 * (angle / (radius / 2.0)) ** 4)
    return env.astype(np.float32)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", default=str(Path(__file__).resolve().parent.parent
                                                      / "bumpkit/envs/studio.hdr"))
    args = parser.parse_args()
    data = encode_radiance(studio())
    write_bytes_atomic(args.output, data, force=True)
    print(f"{args.output}: {WIDTH}x{HEIGHT}, {len(data)} bytes")


if __name__ == "__main__":
    main()
