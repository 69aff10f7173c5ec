"""Compare the pbr look with a Khronos sample model's own reference screenshot (a reference-comparison tool).

NormalTangentTest (Khronos glTF-Sample-Models ``2.0/NormalTangentTest``: the GLB and
``screenshot/screenshot.png``, CC-BY 4.0, Analytical Graphics, Inc., Ed Mackey; see
fixtures/PROVENANCE.md) is 15 pairs of tiles: in each pair a sphere of real geometry on
the left and a flat tile whose normal map paints the same sphere on the right, so a
renderer whose tangent space is right draws each pair alike. The screenshot is the
sample viewer's picture of it from the front (the asset defines no camera; the viewer's
default looks along -Z, as bumpkit's "front").

What is compared, and why these bounds:

- The environments differ (the screenshot's is a photographic sky we do not have; ours is
  bumpkit's studio sky), so the pictures cannot match pixel for pixel. Both are cropped
  to the model and laid over each other; the SSIM of their luminance (Wang et al. 2004,
  Gaussian window sigma 1.5) was measured at 0.67, against 0.58 for our picture mirrored
  left-right and 0.27 upside down: the bound 0.62 tells the right layout from those.
- Colour: the median CIE76 Delta-E between our tiles and the screenshot's, tile by tile,
  was 11.7 (the dielectric plates about 11-12, the gold ones 28-37, whose reflections
  show the two environments): bound 16.
- The asset's own test: each pair's tiles correlate (luminance, tile to tile). The
  reference renderer's pairs agree to 0.96-0.99 (dielectric) and 0.53-0.68 (gold, sharp
  reflections of a photo); ours to 0.85-0.98. Every pair of ours must reach 0.8 and their
  mean the screenshot's mean; with the normal map's green read the wrong way round
  (DirectX) ours fall to -0.7.

The asset is third-party data kept outside the repository's history (CC-BY 4.0; fetch the Khronos
glTF sample models and give the folder holding ``NormalTangentTest.glb`` and ``screenshot.png``).
Prints each figure beside its bound; exit status 1 when one is out of bounds.

Usage: python tools/compare_khronos.py DIR
"""

from __future__ import annotations

from pathlib import Path

import argparse
import sys

import numpy as np
from scipy import ndimage

from bumpkit.io.images import read_image
from bumpkit.io.meshio import load_mesh
from bumpkit.maps.colour import srgb_to_linear
from bumpkit.render.pbr_render import render_pbr
from bumpkit.render.prepare import prepare_file

#: Rec. 601 luma weights (on the sRGB values, as the metric is taken on what is seen)
LUMA = np.array([0.299, 0.587, 0.114])
#: the screenshot's background is a dark blurred sky: rows and columns of the model are brighter
BACKGROUND_LEVEL = 45 / 255


def _span(profile: np.ndarray) -> slice:
    idx = np.nonzero(profile > BACKGROUND_LEVEL)[0]
    return slice(int(idx.min()), int(idx.max()) + 1)


def ssim(a: np.ndarray, b: np.ndarray, sigma: float = 1.5) -> np.ndarray:
    """Per-pixel SSIM of two gray images in [0, 1] (Wang et al. 2004, Gaussian window)."""
    c1, c2 = 0.01 ** 2, 0.03 ** 2

    def mean(x):
        return ndimage.gaussian_filter(x, sigma)

    ma, mb = mean(a), mean(b)
    va, vb, cov = mean(a * a) - ma * ma, mean(b * b) - mb * mb, mean(a * b) - ma * mb
    return ((2 * ma * mb + c1) * (2 * cov + c2)) / ((ma * ma + mb * mb + c1) * (va + vb + c2))


def lab(rgb: np.ndarray) -> np.ndarray:
    """sRGB values in [0, 1] (..., 3) -> CIE L*a*b* (D65)."""
    xyz = srgb_to_linear(rgb) @ np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722],
                                          [0.0193, 0.1192, 0.9505]]).T / np.array([0.9505, 1.0, 1.089])
    f = np.where(xyz > (6 / 29) ** 3, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], -1)


def tiles(coverage: np.ndarray) -> list:
    """The square tiles of the model (the label under them is not square): slices, row by row."""
    labels, _ = ndimage.label(coverage)
    boxes = [b for b in ndimage.find_objects(labels)
             if b[0].stop - b[0].start > 15 and abs((b[0].stop - b[0].start) - (b[1].stop - b[1].start)) < 4]
    return sorted(boxes, key=lambda b: (round(b[0].start / 10), b[1].start))


def pair_agreement(gray: np.ndarray, boxes: list, size: int = 24) -> np.ndarray:
    """Correlation of each pair's left and right tile (each resampled to size², border dropped)."""
    rows: dict = {}
    for b in boxes:
        rows.setdefault(round(b[0].start / 10), []).append(b)
    out = []
    for row in rows.values():
        for left, right in zip(row[0::2], row[1::2]):
            a, b = (ndimage.zoom(gray[s], (size / (s[0].stop - s[0].start), size / (s[1].stop - s[1].start)),
                                 order=1)[3:-3, 3:-3] for s in (left, right))
            out.append(np.corrcoef(a.ravel(), b.ravel())[0, 1])
    return np.array(out)


def load_asset(place: Path):
    scene = prepare_file(load_mesh(place / "NormalTangentTest.glb"))
    reference = read_image(place / "screenshot.png").astype(np.float64) / 255.0
    luma = reference[..., :3] @ LUMA
    crop = reference[_span(luma.mean(axis=1)), _span(luma.mean(axis=0)), :3]
    return scene, crop


def _render(scene, size, **changes):
    materials = [m.with_(**changes) for m in scene.materials]
    result = render_pbr(scene.meshes, materials, instances=scene.instances, views=["front"], size=size,
                        exposure=0.0, tonemap="neutral")
    return result.images[0].astype(np.float64) / 255.0


def _aligned(image: np.ndarray, shape) -> np.ndarray:
    """Our picture cropped to what it covers and resampled onto the screenshot's crop of the model."""
    ys, xs = np.nonzero(image[..., 3] > 0)
    crop = image[ys.min():ys.max() + 1, xs.min():xs.max() + 1]
    return ndimage.zoom(crop, (shape[0] / crop.shape[0], shape[1] / crop.shape[1], 1), order=1)[:shape[0], :shape[1]]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("asset", type=Path, help="folder with NormalTangentTest.glb and screenshot.png")
    args = ap.parse_args(argv)
    scene, reference = load_asset(args.asset)
    h, w = reference.shape[:2]
    ours = _render(scene, (2 * w, 2 * h))  # twice the screenshot's size, then resampled onto it
    small = _aligned(ours, (h, w))
    alpha = small[..., 3:]
    laid = small[..., :3] * alpha + reference * (1.0 - alpha)  # the screenshot's background between tiles
    checks = []
    value = float(ssim(laid @ LUMA, reference @ LUMA).mean())
    checks.append(("luminance SSIM (bound > 0.62)", value, value > 0.62))
    covered = alpha[..., 0] > 0.5
    boxes = tiles(covered)
    inner = ndimage.binary_erosion(alpha[..., 0] > 0.99)
    delta_e = []
    for box in boxes:
        mask = np.zeros(covered.shape, bool)
        mask[box] = True
        mask &= inner
        delta_e.append(np.linalg.norm(lab(np.median(laid[mask], 0)) - lab(np.median(reference[mask], 0))))
    value = float(np.median(delta_e)) if delta_e else float("nan")
    checks.append((f"median tile Delta-E over {len(boxes)} tiles (30 expected; bound < 16)", value,
                   len(boxes) == 30 and value < 16.0))
    # each normal-mapped tile looks like the real sphere beside it, as in the screenshot
    theirs = pair_agreement(reference @ LUMA, boxes)
    agreement = pair_agreement(ours[..., :3] @ LUMA, tiles(ours[..., 3] > 0.5), size=48)
    ok = len(agreement) == len(theirs) == 15 and agreement.min() > 0.8 and agreement.mean() >= theirs.mean()
    checks.append((f"pair agreement, min / mean (bound >= 0.8 / the screenshot's {theirs.mean():.2f})",
                   float(agreement.min()), ok))
    wrong = _render(scene, (218, 212), normal_convention="directx")
    wrong_agreement = pair_agreement(wrong[..., :3] @ LUMA, tiles(wrong[..., 3] > 0.5))
    checks.append(("pair agreement min with the green read as DirectX (must fall below 0)",
                   float(wrong_agreement.min()), len(wrong_agreement) == 15 and wrong_agreement.min() < 0.0))
    for name, value, passed in checks:
        print(f"{'ok  ' if passed else 'FAIL'} {name}: {value:.3f}")
    return 0 if all(p for _, _, p in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
