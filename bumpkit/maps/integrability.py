"""Which green convention a normal map was made in, from integrability alone.

A tangent-space normal map made from a height h holds the gradient g = (dh/dx, dh/dy)
as slopes (-nx/nz, -ny/nz) (:func:`bumpkit.maps.integrate.normal_slopes`). A gradient
field has no curl: dgy/dx - dgx/dy = 0. Read with the wrong green sign, gy becomes -gy
and the curl is -2 d2h/dxdy, as large as the relief's second derivatives. So the RMS
curl, as a share of the field's first derivatives (sqrt(curl^2 + divergence^2), RMS: the
ratio does not depend on the map's strength), is near 0 for the right reading and of
order 1 for the wrong one (0.11 vs 0.74 on SheetMetal002 here) (REFERENCE.md section 10:
SheetMetal002's GL map 0.15 vs 6.7 on the raw curl; a synthetic fBm 0.21 vs 4.8).

Relief whose every feature runs along one texture axis (h(x) or h(y) alone) has
d2h/dxdy = 0: both readings are integrable and the map cannot tell. A map whose two
readings both have curl mixes conventions (glTF-Sample-Assets#59: DamagedHelmet).
"""

from __future__ import annotations

import numpy as np

from ..conventions import GREEN_SIGN
from ..errors import InputError
from .integrate import normal_slopes

#: a reading is integrable when its curl ratio is below this
INTEGRABLE = 0.35
#: the other reading must have at least this many times the curl for a verdict
MIN_CONTRAST = 2.5
#: regions (connected parts of the mask) smaller than this many texels are not judged alone
MIN_REGION_TEXELS = 1024
#: texels left out along mask borders (the differences there straddle a chart edge)
BORDER_TEXELS = 2
VERDICTS = ("opengl", "directx", "cannot tell", "mixed")


def _region_mask(shape, mask):
    from scipy import ndimage

    if mask is None:
        return np.ones(shape, bool)
    mask = np.asarray(mask, bool)
    if mask.shape != tuple(shape):
        raise InputError(f"mask of shape {mask.shape}: expected {tuple(shape)}, the map's")
    return ndimage.binary_erosion(mask, iterations=BORDER_TEXELS)


def _curl_div(normals, convention):
    sx, sy = normal_slopes(normals, convention=convention)
    # central differences with wrap; rows run down the image, so d/dy (up) = -d/drow
    def ddx(a):
        return (np.roll(a, -1, 1) - np.roll(a, 1, 1)) * 0.5

    def ddy(a):
        return -(np.roll(a, -1, 0) - np.roll(a, 1, 0)) * 0.5

    gy = -sy  # normal_slopes gives d/drow; the gradient's y points up the image
    return ddx(gy) - ddy(sx), ddx(sx) + ddy(gy)


def curl_rms(normals, convention: str, mask=None) -> float:
    """RMS curl of the map's gradient field, read in ``convention``, as a share in [0, 1] of
    sqrt(RMS curl^2 + RMS divergence^2).

    Parameters
    ----------
    normals : (H, W, 3) encoded normal map (uint8/uint16) or float unit vectors
    convention : "opengl" or "directx"
    mask : (H, W) bool, optional
        Texels to measure (e.g. the charts of a UV layout, away from stretch); eroded by
        :data:`BORDER_TEXELS` so no difference straddles a border. Default: all (wrap edges).

    Returns
    -------
    float : near 0 for a map read in the convention it was made in; NaN where no texel
    survives or the map is flat.
    """
    if convention not in GREEN_SIGN:
        raise InputError(f"convention={convention!r}: expected one of {', '.join(GREEN_SIGN)}")
    curl, div = _curl_div(normals, convention)
    m = _region_mask(curl.shape, mask)
    return _share(curl[m], div[m])


def _share(curl, div) -> float:
    if curl.size == 0:
        return float("nan")
    c2, d2 = float(np.mean(curl * curl)), float(np.mean(div * div))
    return float(np.sqrt(c2 / (c2 + d2))) if c2 + d2 > 0 else float("nan")


def _verdict(gl: float, dx: float) -> str:
    if not (np.isfinite(gl) and np.isfinite(dx)):
        return "cannot tell"
    if gl < INTEGRABLE and dx >= MIN_CONTRAST * gl and dx >= INTEGRABLE:
        return "opengl"
    if dx < INTEGRABLE and gl >= MIN_CONTRAST * dx and gl >= INTEGRABLE:
        return "directx"
    return "cannot tell"


def detect_convention(normals, mask=None) -> tuple[str, dict]:
    """(verdict, evidence): the green convention a normal map's integrability points to.

    The verdict is "opengl" or "directx" when that reading is integrable and the other
    has :data:`MIN_CONTRAST` times its curl; "mixed" when parts of the map (connected
    regions of ``mask`` of at least :data:`MIN_REGION_TEXELS`, or the left and right
    halves and top and bottom halves without one) give opposite verdicts or neither
    reading is integrable anywhere; "cannot tell" otherwise (e.g. relief along one axis).

    Evidence: ``curl_opengl``, ``curl_directx`` (:func:`curl_rms`), ``regions``: a list of
    ``{"texels", "curl_opengl", "curl_directx", "verdict"}``, and ``reason`` (one line).
    """
    from scipy import ndimage

    n = np.asarray(normals)
    if n.ndim != 3 or n.shape[2] < 3:
        raise InputError(f"normal map of shape {n.shape}: expected (H, W, 3)")
    h, w = n.shape[:2]
    curls = {c: _curl_div(n, c) for c in ("opengl", "directx")}
    full = _region_mask((h, w), mask)

    def ratio(conv, m):
        curl, div = curls[conv]
        return _share(curl[m], div[m])

    if mask is not None:
        labels, count = ndimage.label(full)
        parts = [labels == i for i in range(1, count + 1)]
    else:
        rows, cols = np.arange(h)[:, None], np.arange(w)[None, :]
        parts = [np.broadcast_to(cols < w // 2, (h, w)), np.broadcast_to(cols >= w // 2, (h, w)),
                 np.broadcast_to(rows < h // 2, (h, w)), np.broadcast_to(rows >= h // 2, (h, w))]
    regions = []
    for part in parts:
        m = part & full
        if int(m.sum()) < MIN_REGION_TEXELS:
            continue
        gl, dx = ratio("opengl", m), ratio("directx", m)
        regions.append({"texels": int(m.sum()), "curl_opengl": gl, "curl_directx": dx, "verdict": _verdict(gl, dx)})
    gl, dx = ratio("opengl", full), ratio("directx", full)
    verdict = _verdict(gl, dx)
    told = {r["verdict"] for r in regions} - {"cannot tell"}
    evidence = {"curl_opengl": gl, "curl_directx": dx, "regions": regions}
    if len(told) > 1:
        verdict, reason = "mixed", "parts of the map read integrable only as opengl, others only as directx"
    elif verdict == "cannot tell" and min(gl, dx) >= INTEGRABLE:
        verdict, reason = "mixed", (f"neither reading is integrable (curl {gl:.2f} as opengl, {dx:.2f} as directx): "
                                    "the map mixes conventions or is not a normal map of a height")
    elif verdict == "cannot tell":
        reason = (f"both readings are about as integrable (curl {gl:.2f} as opengl, {dx:.2f} as directx): "
                  "relief along one texture axis gives no sign")
    else:
        reason = f"integrable only as {verdict} (curl {gl:.2f} as opengl, {dx:.2f} as directx)"
    evidence["reason"] = reason
    return verdict, evidence
