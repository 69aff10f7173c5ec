"""bumpkit.maps.integrability: a normal map read in its own convention is a gradient field (no
curl); read with the wrong green sign it is not. Checked on a real pair of maps (ambientCG
SheetMetal002, made GL and DX by its author), on synthetic fBm maps of both conventions, on
relief along one axis (no signal: "cannot tell") and on a map whose halves disagree ("mixed")."""

import numpy as np
import pytest

from bumpkit.errors import InputError
from height_helpers import fbm

from bumpkit.io.images import read_image
from bumpkit.maps.integrability import INTEGRABLE, curl_rms, detect_convention
from bumpkit.maps.normalmap import height_to_normal


def normal_map(h, convention, height_range=20.0):
    return height_to_normal(h, height_range=height_range, texel_size=1.0, edge="wrap", convention=convention)


@pytest.mark.parametrize("name, convention", [("NormalGL", "opengl"), ("NormalDX", "directx")])
def test_sheetmetal_maps_are_integrable_only_in_their_own_convention(fixtures_dir, name, convention):
    n = read_image(fixtures_dir / f"textures/SheetMetal002/SheetMetal002_1K-PNG_{name}.png")
    other = "directx" if convention == "opengl" else "opengl"
    right, wrong = curl_rms(n, convention), curl_rms(n, other)
    assert right < 0.15 and wrong > 0.6 and wrong > 5 * right  # measured 0.109 vs 0.737
    verdict, evidence = detect_convention(n)
    assert verdict == convention, evidence["reason"]
    assert all(r["verdict"] == convention for r in evidence["regions"])


@pytest.mark.parametrize("convention", ["opengl", "directx"])
def test_fbm_maps_of_both_conventions(convention):
    n = normal_map(fbm(), convention)
    verdict, evidence = detect_convention(n)
    assert verdict == convention
    other = "directx" if convention == "opengl" else "opengl"
    # central differences commute: the right reading has no curl at all
    assert evidence[f"curl_{convention}"] < 1e-4 and evidence[f"curl_{other}"] > 0.7
    # the ratio does not depend on the strength the map was made with
    assert curl_rms(normal_map(fbm(), convention, 2.0), other) == pytest.approx(evidence[f"curl_{other}"], rel=0.2)


def test_relief_along_one_axis_cannot_tell_but_a_diagonal_ridge_can():
    x = np.arange(256)
    for ridge in (np.broadcast_to(0.5 + 0.5 * np.sin(2 * np.pi * x / 32)[None, :], (256, 256)),
                  np.broadcast_to(0.5 + 0.5 * np.sin(2 * np.pi * x / 32)[:, None], (256, 256))):
        verdict, evidence = detect_convention(normal_map(np.ascontiguousarray(ridge, np.float32), "opengl", 5.0))
        assert verdict == "cannot tell" and "one texture axis" in evidence["reason"]
    diagonal = (0.5 + 0.5 * np.sin(2 * np.pi * (x[None, :] + x[:, None]) / 32)).astype(np.float32)
    assert detect_convention(normal_map(diagonal, "directx", 5.0))[0] == "directx"


def test_a_map_whose_parts_disagree_is_mixed_not_either():
    h = fbm()
    n = normal_map(h, "opengl")
    n[:, 128:] = normal_map(h, "directx")[:, 128:]
    verdict, evidence = detect_convention(n)
    assert verdict == "mixed" and "others only as" in evidence["reason"]
    # with a mask of charts: each half a chart, the same verdict
    mask = np.zeros((256, 256), bool)
    mask[8:248, 8:120] = mask[8:248, 136:248] = True
    verdict, evidence = detect_convention(n, mask)
    assert verdict == "mixed" and sorted(r["verdict"] for r in evidence["regions"]) == ["directx", "opengl"]
    # one chart alone is told
    left = mask.copy()
    left[:, 128:] = False
    assert detect_convention(n, left)[0] == "opengl" and curl_rms(n, "opengl", left) < INTEGRABLE


def test_bad_arguments():
    with pytest.raises(InputError, match="convention"):
        curl_rms(np.zeros((8, 8, 3), np.float32), "vulkan")
    with pytest.raises(InputError, match="mask of shape"):
        curl_rms(np.zeros((8, 8, 3), np.float32), "opengl", np.ones((4, 4), bool))
