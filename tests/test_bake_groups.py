"""Bake groups by name: two parts placed touching (a displaced ball and a rounded box) bake in
place as each bakes alone; with one group for all (match none) the other part's high-poly
bleeds into the map near the contact; names that match nothing are warned about."""

import dataclasses

import numpy as np
import pytest

from bumpkit.bake.groups import base_name, match_groups
from bumpkit.bake.highpoly import BakeOptions, bake_maps
from bumpkit.errors import InputError

from bake_fixtures import hard_low_cube, mirrored_sphere, rounded_cube, subdivide_displace

SIZE = 128
OPTS = BakeOptions(maps=("normal", "height"), size=SIZE, samples=1, padding=2)


def _moved(prim, *, shift=(0.0, 0.0, 0.0), u=(1.0, 0.0), name=""):
    """``prim`` translated by ``shift``, its UVs' u mapped to u[0] * u + u[1], renamed."""
    uvs = None
    if prim.uvs is not None:
        uvs = prim.uvs.copy()
        uvs[:, 0] = u[0] * uvs[:, 0] + u[1]
    return dataclasses.replace(prim, positions=(prim.positions + np.float32(shift)).astype(np.float32), uvs=uvs,
                               name=name)


@pytest.fixture(scope="module")
def parts():
    """Ball (radius 1 +- 0.06, at the origin) and box ([1, 3] x [-1, 1]^2): they touch at x = 1;
    the ball's charts in the left half of the atlas, the box's in the right half."""
    sphere = mirrored_sphere()
    ball_low = _moved(sphere, u=(0.5, 0.0), name="Ball_low")
    ball_high = _moved(subdivide_displace(sphere, 6), name="Ball_high")
    box_low = _moved(hard_low_cube(), shift=(2.0, 0, 0), u=(0.5, 0.5), name="Box_lo")
    box_high = _moved(rounded_cube(0.18), shift=(2.0, 0, 0), name="box_HI")
    return [ball_low, box_low], [ball_high, box_high]


def _angles(a, b):
    return np.degrees(np.arccos(np.clip((a.astype(np.float64) * b).sum(-1), -1.0, 1.0)))


def test_touching_parts_bake_as_each_alone(parts):
    lows, highs = parts
    together = bake_maps(lows, highs, OPTS)
    assert [g["name"] for g in together.groups] == ["ball", "box"]
    assert [g["missed_texels"] for g in together.groups] == [0, 0]
    apart = bake_maps(lows, highs, dataclasses.replace(OPTS, match="none"))
    crosstalk = []
    for low, high in zip(lows, highs):
        alone = bake_maps(low, high, OPTS)
        mask = alone.baked
        err = _angles(together.normal[mask], alone.normal[mask])
        assert err.max() <= 0.05 and err.mean() <= 0.05, (low.name, err.mean(), err.max())
        assert np.abs(together.height[mask] - alone.height[mask]).max() < 1e-6
        crosstalk.append(_angles(apart.normal[mask], alone.normal[mask]))
    # one group for all: near the contact the ball's rays land on the box's flat face (the box's own
    # face lies at distance 0 from its low, so its rays keep it: 0 texels off there)
    ball, box = crosstalk
    assert (ball > 5.0).sum() > 20 and ball.max() > 20.0, ((ball > 5).sum(), ball.max())
    assert box.max() < 0.05


def test_auto_matches_by_names_only_with_several_named_parts(parts):
    lows, highs = parts
    one = bake_maps(lows[:1], highs, OPTS)  # one LOW part: every HIGH part, as before
    assert one.groups == []
    assert match_groups(["a_low", "b_low"], ["a_high", "b_high"]).groups[1].high == (1,)
    assert len(match_groups(["a_low", "b_low"], ["a_high"], "none").groups) == 1


def test_names_without_partners_warn_and_two_highs_bake_together(parts):
    lows, highs = parts
    stray = _moved(highs[1], name="Nut_high")
    r = bake_maps(lows + [_moved(lows[1], u=(1.0, 0.0), shift=(0, 5, 0), name="Bolt_low")], highs + [stray],
                  dataclasses.replace(OPTS, match="names"))
    assert any("'Bolt_low'" in w and "not baked" in w for w in r.warnings)
    assert any("'Nut_high'" in w and "nothing bakes from it" in w for w in r.warnings)
    twice = bake_maps(lows, highs + [_moved(highs[0], name="BALL_hi")], dataclasses.replace(OPTS, match="names"))
    assert any("group 'ball': baked from 2 HIGH parts" in n for n in twice.notes)
    with pytest.raises(InputError, match="no LOW part matches a HIGH part"):
        bake_maps(lows, [_moved(h, name="other") for h in highs] + [highs[0]], dataclasses.replace(
            OPTS, match="names", low_suffix="_x"))


def test_custom_suffixes_and_group_rays(parts):
    lows, highs = parts
    assert base_name("Bolt_LOW", ("_low",)) == "bolt" and base_name("_low", ("_low",)) == "_low"
    named = [_moved(lows[0], name="ball.L"), _moved(lows[1], name="box.L")]
    r = bake_maps(named, [_moved(highs[0], name="ball.H"), _moved(highs[1], name="box.H")],
                  dataclasses.replace(OPTS, match="names", low_suffix=".l", high_suffix=".h",
                                      group_rays=(("box", 0.5, 0.25),)))
    assert [(g["name"], g["ray_front"], g["ray_back"]) for g in r.groups][1] == ("box", 0.5, 0.25)
    with pytest.raises(InputError, match="no bake group is named 'nut'"):
        bake_maps(named, highs, dataclasses.replace(OPTS, match="names", low_suffix=".l",
                                                    group_rays=(("nut", 0.5),)))


def test_ao_sees_the_other_groups_only_when_asked(parts):
    lows, highs = parts
    opts = dataclasses.replace(OPTS, maps=("ao",), ao_rays=16)
    own = bake_maps(lows, highs, opts)
    every = bake_maps(lows, highs, dataclasses.replace(opts, ao_include_low=True))
    alone = bake_maps(lows[0], highs[0], opts)
    mask = alone.baked
    # by default the ball's AO is the ball's alone; with the box included, the ball darkens at the contact
    assert np.abs(own.ao[mask] - alone.ao[mask]).max() < 1e-6
    darker = alone.ao[mask] - every.ao[mask]
    assert darker.min() > -1e-6 and (darker > 0.2).sum() > 20, ((darker > 0.2).sum(), darker.max())


def test_cli_bakes_named_parts_of_two_glbs(parts, tmp_path, capsys):
    import json

    from bumpkit.cli import main
    from bumpkit.io.gltf_write import write_glb

    lows, highs = parts
    write_glb(tmp_path / "low.glb", lows)
    write_glb(tmp_path / "high.glb", highs + [dataclasses.replace(highs[0], name="Nut_high")])
    out = tmp_path / "maps"
    assert main([str(a) for a in ["bake", tmp_path / "low.glb", "--high", tmp_path / "high.glb", "--size", 64,
                                  "--samples", 1, "-o", out]]) == 0
    err = capsys.readouterr().err
    assert "bumpkit: group 'ball' (Ball_low <- Ball_high): " in err and "bumpkit: group 'box' (Box_lo <- box_HI)" in err
    assert "warning: HIGH 'Nut_high': no LOW part matches it by name" in err
    report = json.loads((out / "bake.json").read_text())
    assert [g["name"] for g in report["groups"]] == ["ball", "box"]
    assert all(g["missed_texels"] == 0 for g in report["groups"])
