"""The high-poly bake's options: one field each, their defaults and their checks.

:class:`BakeOptions` is what :func:`bumpkit.bake.highpoly.bake_maps`, ``bumpkit bake LOW
--high HIGH`` and batch recipes take; :data:`DEFAULTS` is the one set of defaults the library
and the CLI share; :func:`check_options` refuses what the bake cannot do, naming the field.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..conventions import DEFAULT_CONVENTION, GREEN_SIGN
from ..errors import InputError
from .ao import DEFAULT_AO_RAYS, MAX_AO_RAYS
from .groups import MATCH_MODES
from .padding import FILL_ALL, MAX_PADDING
from .projection import MAX_CAGE_SHARE, PROJECTIONS

MAPS = ("normal", "ao", "height", "object-normal", "curvature", "thickness", "position", "bent-normal", "id",
        "vertex-color", "base-color")
TANGENT_METHODS = ("mikktspace", "lengyel", "file")
MAX_SIZE = 8192
MAX_SAMPLES = 64
#: default ray distances: this share of the low-poly's bounding-box diagonal at least ...
RAY_DIAGONAL_SHARE = 0.04
#: ... and this multiple of how far the two bounding boxes' corners differ
RAY_BOX_FACTOR = 2.0
#: default AO distance as a share of the high-poly's bounding-box diagonal
AO_DIAGONAL_SHARE = 0.25
#: image rows between progress reports of a bake (the C kernel reports them as its bands finish)
TRACE_ROWS = 256


@dataclass(frozen=True)
class BakeOptions:
    """Options of :func:`bake_maps` (and ``bumpkit bake LOW --high HIGH``); one field each.

    Attributes
    ----------
    maps : which maps to bake, from :data:`MAPS`
    size : width and height of every map in texels
    samples : rays per texel (sub-texel positions, averaged: anti-aliasing)
    ray_front : how far rays look outwards from the low surface; None: from the bounding boxes
    ray_back : how far rays look inwards (or past the low surface, with a cage); None: as ray_front
    padding : texels filled past every chart, or -1 to fill the whole image
    convention : normal-map green direction, "opengl" (glTF) or "directx"
    bits : 8, 16 or 32 (float) per channel when the maps are written
    ao_rays : hemisphere rays per texel for ``ao`` (shared among its samples)
    ao_distance : how far AO rays look for occluders; None: a quarter of HIGH's diagonal
    tangents : the low-poly frame: "mikktspace" (what ``bumpkit tangents`` writes), "lengyel",
        or "file" (the tangents LOW carries)
    unwrap : give a LOW without UVs an xatlas unwrap instead of refusing it
    miss_warning : warn when more than this share of rays miss the high-poly
    seed : AO rotation seed
    projection : where rays go: "averaged" (along LOW's normals averaged over coincident
        positions, :mod:`bumpkit.bake.projection`; the maps are still encoded in LOW's own
        normals) or "mesh-normals" (along LOW's own, split, normals)
    cage_offset : an automatic cage: LOW pushed out this far along the projection directions
        (rays start on it, towards LOW); None: no automatic cage
    cage_share : the same as a share of each bake group's LOW bounding-box diagonal (one of the two)
    match : bake groups (:mod:`bumpkit.bake.groups`): "names" (each LOW part from the HIGH part of
        its name), "none" (every LOW from all of HIGH), "auto" ("names" when both hold more than
        one named part)
    low_suffix, high_suffix : the name suffixes groups strip (None: _low/_lo and _high/_hi)
    group_rays : ((base name, front, back or None), ...): ray distances of single groups
    curvature_distance : ``curvature`` maps mean curvature H to 0.5 + 0.5 clip(H d, -1, 1) with this d
        (a sphere of radius d is white); None: CURVATURE_DIAGONAL_SHARE of HIGH's diagonal
    thickness_distance : ``thickness`` rays' length, the map's 1; None: the AO distance
    ao_include_low : with several bake groups, AO and bent-normal rays see every group's HIGH
        (occlusion by the other parts, Marmoset's "ignore groups" off); default: their own only
    """

    maps: tuple = ("normal",)
    size: int = 2048
    samples: int = 4
    ray_front: float | None = None
    ray_back: float | None = None
    padding: int = 16
    convention: str = DEFAULT_CONVENTION
    bits: int = 8
    ao_rays: int = DEFAULT_AO_RAYS
    ao_distance: float | None = None
    tangents: str = "mikktspace"
    unwrap: bool = False
    miss_warning: float = 0.02
    seed: int = 0
    projection: str = "averaged"
    cage_offset: float | None = None
    cage_share: float | None = None
    match: str = "auto"
    low_suffix: str | None = None
    high_suffix: str | None = None
    group_rays: tuple = ()
    curvature_distance: float | None = None
    thickness_distance: float | None = None
    ao_include_low: bool = False


DEFAULTS = BakeOptions()


def check_options(o: BakeOptions) -> BakeOptions:
    def integer(name, value, lo, hi):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
            raise InputError(f"bake {name} {value!r}: must be an integer in [{lo}, {hi}]")

    maps = (o.maps,) if isinstance(o.maps, str) else tuple(o.maps)
    bad = [m for m in maps if m not in MAPS]
    if bad or not maps:
        raise InputError(f"bake maps {', '.join(bad) or '(none)'}: choose from {', '.join(MAPS)}")
    integer("size", o.size, 1, MAX_SIZE)
    integer("samples", o.samples, 1, MAX_SAMPLES)
    if o.padding != FILL_ALL:
        integer("padding", o.padding, 0, MAX_PADDING)
    integer("ao_rays", o.ao_rays, 1, MAX_AO_RAYS)
    if o.bits not in (8, 16, 32):
        raise InputError(f"bake bits {o.bits!r}: must be 8, 16 or 32")
    if o.convention not in GREEN_SIGN:
        raise InputError(f"normal-map convention {o.convention!r}: choose from {', '.join(GREEN_SIGN)}")
    if o.tangents not in TANGENT_METHODS:
        raise InputError(f"tangent method {o.tangents!r}: choose from {', '.join(TANGENT_METHODS)}")
    for name in ("ray_front", "ray_back", "ao_distance", "curvature_distance", "thickness_distance"):
        value = getattr(o, name)
        if value is not None and not (np.isfinite(value) and value > 0):
            raise InputError(f"bake {name} {value!r}: must be a finite distance > 0")
    if not 0 <= o.miss_warning <= 1:
        raise InputError(f"bake miss_warning {o.miss_warning!r}: must be a share in [0, 1]")
    if o.projection not in PROJECTIONS:
        raise InputError(f"bake projection {o.projection!r}: choose from {', '.join(PROJECTIONS)}")
    if o.match not in MATCH_MODES:
        raise InputError(f"bake match {o.match!r}: choose from {', '.join(MATCH_MODES)}")
    if o.cage_offset is not None and o.cage_share is not None:
        raise InputError("bake cage_offset and cage_share: give one (a distance or a share of the diagonal)")
    if o.cage_offset is not None and not (np.isfinite(o.cage_offset) and o.cage_offset > 0):
        raise InputError(f"bake cage_offset {o.cage_offset!r}: must be a finite distance > 0")
    if o.cage_share is not None and not (np.isfinite(o.cage_share) and 0 < o.cage_share <= MAX_CAGE_SHARE):
        raise InputError(f"bake cage_share {o.cage_share!r}: must be a share in (0, {MAX_CAGE_SHARE:g}] "
                         "of the bounding-box diagonal")
    for entry in o.group_rays:
        name, front, back = (tuple(entry) + (None,))[:3]
        for value in (front, back):
            if value is not None and not (np.isfinite(value) and value > 0):
                raise InputError(f"bake group_rays {name!r}: distance {value!r} must be a finite distance > 0")
    return dataclasses.replace(o, maps=tuple(dict.fromkeys(maps)))
