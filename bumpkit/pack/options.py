"""The options of ``bumpkit pack``: one field each, their defaults and their checks.

:class:`PackOptions` is what :func:`bumpkit.pack.pack_gltf`, ``bumpkit pack`` and batch recipes
take; :data:`DEFAULTS` is the one set of defaults they share (the smallest output a current glTF
viewer loads correctly: KTX2 textures under ``KHR_texture_basisu``, meshopt-compressed quantised
geometry); :func:`check_options` refuses what packing cannot do, naming the field.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from ..maps.mips import DEFAULT_FILTER, FILTERS

TEXTURE_MODES = ("ktx2", "png", "keep")
NORMAL_CODECS = ("uastc", "bc5")
COLOUR_CODECS = ("uastc", "etc1s")
GEOMETRY_MODES = ("meshopt", "quantize", "float")
#: largest texture side ``max_size`` may ask for (the largest side bumpkit reads)
MAX_TEXTURE_SIZE = 16384


@dataclass(frozen=True)
class PackOptions:
    """Options of :func:`bumpkit.pack.pack_gltf`; one field each.

    Attributes
    ----------
    textures : "ktx2" (Basis Universal in KTX2, ``KHR_texture_basisu``), "png" (re-encoded PNG with
        the same mip-aware resizing) or "keep" (images untouched)
    normal_codec : "uastc" (the glTF normal texture) or "bc5" (a separate two-channel BC5 KTX2 for
        engines that rebuild z; never inside a standard glTF)
    colour_codec : "etc1s" (smallest) or "uastc" (best quality) for baseColor and emissive
    data_codec : "etc1s" (smallest) or "uastc" (best quality) for occlusion and metallicRoughness
        (linear data; normal maps are always UASTC or BC5)
    uastc_level : UASTC encoder level, 0 (fastest) .. 4 (slowest, best); default 1 (figures at
        :data:`QUALITY_LEVELS`; level 0 exceeds the 0.5 deg mean error allowed on the steep 256^2 test map)
    uastc_rdo : UASTC rate-distortion lambda; None: no RDO (exact-as-possible blocks)
    etc1s_quality : ETC1S quality, 1 .. 255
    geometry : "meshopt" (``EXT_meshopt_compression`` over ``KHR_mesh_quantization``),
        "quantize" (``KHR_mesh_quantization`` only) or "float" (attributes untouched)
    position_bits, normal_bits, tangent_bits, texcoord_bits : quantisation precision of each attribute
    max_size : largest texture side after packing (textures above it are reduced; normal maps on
        their unit vectors); None: sizes kept
    roughness_filter : widen the roughness of each mip level by the spread of the normal map's
        averaged normals (:func:`bumpkit.maps.mips.roughness_mip_chain`)
    mip_filter : the normal-map mip filter, from :data:`bumpkit.maps.mips.FILTERS`
    fallback : keep uncompressed buffers and PNG images beside the compressed ones for loaders
        without the extensions (the extensions are then used, not required)
    """

    textures: str = "ktx2"
    normal_codec: str = "uastc"
    colour_codec: str = "etc1s"
    data_codec: str = "etc1s"
    uastc_level: int = 1
    uastc_rdo: float | None = None
    etc1s_quality: int = 128
    geometry: str = "meshopt"
    position_bits: int = 14
    normal_bits: int = 8
    tangent_bits: int = 8
    texcoord_bits: int = 12
    max_size: int | None = None
    roughness_filter: bool = True
    mip_filter: str = DEFAULT_FILTER
    fallback: bool = False


DEFAULTS = PackOptions()

#: ``--quality`` 0..4 -> (uastc_level, etc1s_quality): the UASTC encoder level itself, and an ETC1S
#: quality rising with it; the names are levels 0, 1 (the defaults) and 2. Measured on a smooth
#: 1024^2 normal map (tools/bench_pack_textures.py): UASTC level 0 0.11 deg mean / 0.64 deg p99 error,
#: level 1 0.03 / 0.45 at about 3.5x the time, level 2 0.01 / 0.45 at 3x level 1's
QUALITY_LEVELS = {0: (0, 64), 1: (1, 128), 2: (2, 192), 3: (3, 255), 4: (4, 255)}
QUALITY_NAMES = {"low": 0, "medium": 1, "high": 2}


def with_quality(quality, options: PackOptions = DEFAULTS) -> PackOptions:
    """``options`` with the codec levels of ``quality``: "low", "medium", "high" or 0..4
    (:data:`QUALITY_LEVELS`); an :class:`InputError` otherwise."""
    level = QUALITY_NAMES.get(quality, quality) if isinstance(quality, str) else quality
    if isinstance(level, str) and level.strip().isdigit():
        level = int(level)
    if isinstance(level, bool) or level not in QUALITY_LEVELS:
        raise InputError(f"pack quality {quality!r}: choose {', '.join(QUALITY_NAMES)} or a level 0..4")
    uastc, etc1s = QUALITY_LEVELS[level]
    return replace(options, uastc_level=uastc, etc1s_quality=etc1s)


def check_options(o: PackOptions) -> PackOptions:
    """``o`` when packing can do it, else an :class:`InputError` naming the field."""

    def choice(name, value, allowed):
        if value not in allowed:
            raise InputError(f"pack {name} {value!r}: choose from {', '.join(allowed)}")

    def integer(name, value, lo, hi):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
            raise InputError(f"pack {name} {value!r}: must be an integer in [{lo}, {hi}]")

    choice("textures", o.textures, TEXTURE_MODES)
    choice("normal_codec", o.normal_codec, NORMAL_CODECS)
    choice("colour_codec", o.colour_codec, COLOUR_CODECS)
    choice("data_codec", o.data_codec, COLOUR_CODECS)
    choice("geometry", o.geometry, GEOMETRY_MODES)
    choice("mip_filter", o.mip_filter, FILTERS)
    integer("uastc_level", o.uastc_level, 0, 4)
    integer("etc1s_quality", o.etc1s_quality, 1, 255)
    integer("position_bits", o.position_bits, 8, 16)
    integer("normal_bits", o.normal_bits, 8, 16)
    integer("tangent_bits", o.tangent_bits, 8, 16)
    integer("texcoord_bits", o.texcoord_bits, 8, 16)
    if o.max_size is not None:
        integer("max_size", o.max_size, 4, MAX_TEXTURE_SIZE)
    if o.uastc_rdo is not None and not (np.isfinite(o.uastc_rdo) and 0 < o.uastc_rdo <= 10):
        raise InputError(f"pack uastc_rdo {o.uastc_rdo!r}: must be a lambda in (0, 10], or None for no RDO")
    return o
