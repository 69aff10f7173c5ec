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
