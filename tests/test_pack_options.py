"""bumpkit.pack.options: the defaults are the smallest standard output, and every bad field is refused by name."""

import dataclasses

import pytest

from bumpkit.errors import InputError
from bumpkit.pack.options import DEFAULTS, check_options


def test_defaults_are_the_compressed_standard_output():
    assert check_options(DEFAULTS) is DEFAULTS
    assert (DEFAULTS.textures, DEFAULTS.normal_codec, DEFAULTS.geometry) == ("ktx2", "uastc", "meshopt")
    # the roughness filter is on and nothing uncompressed is kept unless asked
    assert DEFAULTS.roughness_filter and not DEFAULTS.fallback
    assert DEFAULTS.uastc_rdo is None  # no RDO unless asked: normal maps keep their precision


@pytest.mark.parametrize("field, value", [
    ("textures", "webp"), ("normal_codec", "bc7"), ("colour_codec", "png"), ("geometry", "draco"),
    ("mip_filter", "lanczos"), ("uastc_level", 5), ("uastc_level", True), ("etc1s_quality", 0),
    ("position_bits", 17), ("normal_bits", 7), ("tangent_bits", 2.5), ("texcoord_bits", 40),
    ("max_size", 3), ("max_size", 1 << 20), ("uastc_rdo", float("nan")), ("uastc_rdo", 0.0),
])
def test_bad_fields_are_refused_by_name(field, value):
    with pytest.raises(InputError, match=f"pack {field}"):
        check_options(dataclasses.replace(DEFAULTS, **{field: value}))


def test_quality_names_and_numbers_map_to_the_codec_levels():
    from bumpkit.pack.options import QUALITY_LEVELS, with_quality

    assert (with_quality("medium").uastc_level, with_quality("medium").etc1s_quality) == (
        DEFAULTS.uastc_level, DEFAULTS.etc1s_quality)  # medium is the default
    assert [with_quality(n).uastc_level for n in ("low", "medium", "high")] == [0, 1, 2]
    assert all(with_quality(k).uastc_level == k and with_quality(str(k)).uastc_level == k for k in QUALITY_LEVELS)
    etc1s = [with_quality(k).etc1s_quality for k in sorted(QUALITY_LEVELS)]
    assert etc1s == sorted(etc1s) and check_options(with_quality(4))  # rises with the level, all valid
    for bad in ("ultra", 5, -1, True, 1.5, None):
        with pytest.raises(InputError, match="pack quality"):
            with_quality(bad)


def test_cli_quality_with_the_detailed_flags_over_it(capsys):
    from bumpkit.cli import build_parser, main
    from bumpkit.cli.pack import pack_options

    def options(*argv):
        argv = ["pack", "in.glb", "-o", "out.glb", *argv]
        return pack_options(build_parser(argv).parse_args(argv))

    assert options() == DEFAULTS
    assert (options("--quality", "high").uastc_level, options("--quality", "high").etc1s_quality) == (2, 192)
    assert options("--quality", "high", "--uastc-level", "0").uastc_level == 0
    assert options("--quality", "low", "--etc1s-quality", "200").etc1s_quality == 200
    assert options("--quality", "3", "--no-roughness-filter").roughness_filter is False
    with pytest.raises(SystemExit) as exit_:
        main(["pack", "in.glb", "-o", "out.glb", "--quality", "ultra"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "--quality" in err and "Traceback" not in err
