"""The options a height field becomes a normal map with, their checks, and their record.

One definition each (:mod:`bumpkit.maps.normalmap` re-exports them):

- :class:`NormalMapOptions` and its defaults, read by the library, the CLI's
  ``bumpkit normals`` and batch recipes;
- the slope those options stand for (:func:`slope_scale`,
  :meth:`NormalMapOptions.slope_per_texel`);
- the 99th-percentile / 25 degree rule of ``--normalize`` (:data:`DEFAULT_NORMALIZE_PERCENTILE`);
- the *record* stored in a normal map's file (:data:`RECORD_FIELDS`,
  :meth:`NormalMapOptions.to_record`, :meth:`NormalMapOptions.from_record`,
  :func:`check_record`): the options plus what the file adds (height channel,
  pre-filters, alpha, the texture's size). :mod:`bumpkit.io.mapmeta` stores it as JSON.

Every field of a record read back is range-checked with the same rules the
computation applies, so a crafted record is refused as a whole (InputError), never
half used.
"""

from __future__ import annotations

import dataclasses
import math

from ..conventions import DEFAULT_CONVENTION, GREEN_SIGN
from ..errors import InputError

KERNELS = ("central", "central4", "sobel", "scharr", "prewitt", "spectral")
EDGES = ("wrap", "clamp", "reflect")
BITS = (8, 16, 32)
#: height sources in RGB(A) images: BT.601 luma, or one channel
CHANNELS = ("luma", "r", "g", "b", "a")
DEFAULT_CHANNEL = "luma"
#: the course's 3x3 filters that may run on a height before its normals (bumpkit.maps.filters)
PREFILTER_OPS = ("blur", "dilate", "erode")
#: what the alpha channel of a normal map may hold
ALPHA_CONTENTS = ("none", "height")

#: largest ``strength * height_range / texel_size`` accepted (see normalmap._height_to_output)
MAX_SLOPE_SCALE = 1e15
#: Largest Gaussian pre-blur sigma, in texels (a wider one flattens any map it is useful on).
MAX_BLUR = 256.0

#: :func:`bumpkit.maps.normalmap.normalizing_strength`'s default: the strength that tilts the
#: normals of the 99th percentile of the slopes by 25 degrees (the rule verification uses for
#: its default displacement, so the two describe the same relief).
DEFAULT_NORMALIZE_PERCENTILE = 99.0
DEFAULT_NORMALIZE_TILT_DEG = 25.0

#: the version written into records; a record of another version is not read
RECORD_VERSION = 1
#: largest image side a record may state (PNG's limit, 2^31 - 1)
MAX_SIDE = 2 ** 31 - 1


def check_choice(name: str, value, choices) -> str:
    """``value`` if it is one of ``choices``, else InputError naming ``name``."""
    if value not in choices:
        raise InputError(f"{name}={value!r}: expected one of {', '.join(map(str, choices))}")
    return value


def check_blur(blur) -> float:
    """A Gaussian pre-blur sigma in [0, :data:`MAX_BLUR`] texels, else InputError."""
    if not (blur >= 0 and math.isfinite(blur)):
        raise InputError(f"blur={blur}: must be a non-negative number of texels")
    if not blur <= MAX_BLUR:
        # the work grows with the Gaussian's 8-sigma support, and 1e308 overflows its radius
        raise InputError(f"blur={blur:g}: must be at most {MAX_BLUR:g} texels")
    return float(blur)


def slope_scale(width: int, *, height_range: float = 1.0, texel_size: float | None = None,
                texture_size: float | None = None, strength: float = 1.0) -> float:
    """World slope per unit of per-texel height derivative (heights in [0, 1] units).

    ``strength * height_range / texel_size``; ``texel_size`` defaults to
    ``texture_size / width`` when a texture size is given, else 1.
    """
    if texel_size is not None and texture_size is not None:
        raise InputError("give texel_size or texture_size, not both")
    if texture_size is not None:
        if not texture_size > 0 or not math.isfinite(texture_size):
            raise InputError(f"texture_size={texture_size}: must be a positive number")
        texel_size = texture_size / width
    if texel_size is None:
        texel_size = 1.0
    if not texel_size > 0 or not math.isfinite(texel_size):
        raise InputError(f"texel_size={texel_size}: must be a positive number")
    for name, value in (("height_range", height_range), ("strength", strength)):
        if not math.isfinite(value):
            raise InputError(f"{name}={value}: must be finite")
        if value == 0:
            raise InputError(f"{name}=0 makes every normal +Z (a flat map, the same for any height); "
                             "give a non-zero value")
    return float(strength) * float(height_range) / float(texel_size)


@dataclasses.dataclass(frozen=True)
class NormalMapOptions:
    """How a height field becomes normals: the one definition of these options and their
    defaults, read by :func:`~bumpkit.maps.normalmap.height_to_normal`,
    :func:`~bumpkit.maps.normalmap.height_to_normal_map`, the CLI's ``bumpkit normals``
    and batch recipes.

    Attributes
    ----------
    kernel : one of :data:`KERNELS`
        Derivative kernel, every one with unit gain (see :mod:`bumpkit.maps.normalmap`).
    height_range : float
        World-space height spanned by the full height range (see :func:`slope_scale`).
    texel_size, texture_size : float or None
        World size of one texel, or of the texture's width (at most one of them).
    strength : float
        Artist multiplier on the slope.
    edge : one of :data:`EDGES`
        Border handling: wrap (tiling), clamp, reflect (half-sample mirror).
    convention : ``"opengl"`` or ``"directx"``
        Green channel direction (:mod:`bumpkit.conventions`).
    invert : bool
        The map is depth (high values are low).
    blur : float
        Gaussian pre-blur sigma in texels (0: none), with the edge mode's boundary.
    """

    kernel: str = "central"
    height_range: float = 1.0
    texel_size: float | None = None
    texture_size: float | None = None
    strength: float = 1.0
    edge: str = "wrap"
    convention: str = DEFAULT_CONVENTION
    invert: bool = False
    blur: float = 0.0

    @classmethod
    def of(cls, options: NormalMapOptions | None, overrides: dict, where: str) -> NormalMapOptions:
        """``options`` (default: the defaults) with ``overrides`` replacing fields; unknown names are InputError."""
        base = cls() if options is None else options
        if not isinstance(base, cls):
            raise InputError(f"{where}: options must be a NormalMapOptions, not {type(base).__name__}")
        unknown = sorted(set(overrides) - {f.name for f in dataclasses.fields(cls)})
        if unknown:
            raise InputError(f"{where}: unknown option {', '.join(map(repr, unknown))} (options: "
                             f"{', '.join(f.name for f in dataclasses.fields(cls))})")
        return dataclasses.replace(base, **overrides)

    def check(self, width: int | None = None) -> NormalMapOptions:
        """These options if every field is in range, else InputError. The slope scale is
        checked for a map ``width`` texels wide, or, without a width, when it does not
        depend on one (no ``texture_size``)."""
        check_choice("kernel", self.kernel, KERNELS)
        check_choice("edge", self.edge, EDGES)
        check_choice("convention", self.convention, GREEN_SIGN)
        if self.kernel == "spectral" and self.edge == "clamp":
            raise InputError("kernel='spectral' needs edge='wrap' or 'reflect' (clamped edges are not periodic)")
        check_blur(self.blur)
        k = self.slope_per_texel(1 if width is None else width)
        if (width is not None or self.texture_size is None) and not abs(k) <= MAX_SLOPE_SCALE:
            # the float32 kernels square the slope: far beyond this it overflows into NaN or zero
            # normals, and already at it every sloped texel is horizontal to 1e-15 rad
            raise InputError(f"slope scale strength * height_range / texel_size = {abs(k):.3g}: "
                             f"must be at most {MAX_SLOPE_SCALE:g}")
        return self

    def slope_per_texel(self, width: int) -> float:
        """World slope per unit of [0, 1] height per texel, for a map ``width`` texels wide:
        ``strength * height_range / texel_size`` (:func:`slope_scale`)."""
        return slope_scale(width, height_range=self.height_range, texel_size=self.texel_size,
                           texture_size=self.texture_size, strength=self.strength)

    def to_record(self, *, width: int | None = None, height: int | None = None, channel: str | None = None,
                  prefilter=None, alpha: str | None = None) -> dict:
        """The record of a normal map made with these options (see :data:`RECORD_FIELDS`).

        ``width``, ``height`` (the map's size), ``channel`` (which channel of the height
        image was read), ``prefilter`` (names of the pre-filters, in order) and ``alpha``
        (what the alpha channel holds) describe the file and are stored when given.
        Fields that are None are left out; the dict is plain JSON data.
        """
        record = {
            "kernel": self.kernel, "height_range": float(self.height_range),
            "texel_size": None if self.texel_size is None else float(self.texel_size),
            "texture_size": None if self.texture_size is None else float(self.texture_size),
            "strength": float(self.strength), "convention": self.convention, "edge": self.edge,
            "channel": channel, "invert": bool(self.invert), "blur": float(self.blur),
            "prefilter": ",".join(prefilter) if prefilter else None, "alpha": alpha,
            "width": None if width is None else int(width), "height": None if height is None else int(height),
            "version": RECORD_VERSION}
        return {k: v for k, v in record.items() if v is not None}

    @classmethod
    def from_record(cls, record: dict, where: str = "normal map") -> NormalMapOptions:
        """The options a record (:meth:`to_record`, as read back from a file) was made with.

        Every field is range-checked (:func:`check_record`); a bad record raises
        InputError naming ``where``. Fields the record lacks take the defaults.
        """
        checked = check_record(record, where)
        return cls(**{f.name: checked[f.name] for f in dataclasses.fields(cls) if f.name in checked})


#: the defaults, as glTF-Transform's DEFAULTS: ``NORMAL_MAP_DEFAULTS.kernel`` ...
NORMAL_MAP_DEFAULTS = NormalMapOptions()
DEFAULT_KERNEL = NORMAL_MAP_DEFAULTS.kernel
DEFAULT_EDGE = NORMAL_MAP_DEFAULTS.edge
DEFAULT_HEIGHT_RANGE = NORMAL_MAP_DEFAULTS.height_range
DEFAULT_STRENGTH = NORMAL_MAP_DEFAULTS.strength
DEFAULT_BLUR = NORMAL_MAP_DEFAULTS.blur
DEFAULT_BITS = 8


# --------------------------------------------------------------------------- the record

def _number(value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError("not a number")
    try:
        value = float(value)  # a 4000-digit integer overflows here
    except OverflowError:
        raise ValueError("out of range") from None
    if not math.isfinite(value):
        raise ValueError("not finite")
    return value


def _positive(value) -> float:
    value = _number(value)
    if not value > 0:
        raise ValueError("not positive")
    return value


def _nonzero(value) -> float:
    value = _number(value)
    if value == 0:
        raise ValueError("zero")
    return value


def _side(value) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_SIDE:
        raise ValueError(f"not a size in 1..{MAX_SIDE}")
    return value


def _flag(value) -> bool:
    if not isinstance(value, bool):
        raise TypeError("not true or false")
    return value


def _one_of(choices):
    def check(value) -> str:
        if not isinstance(value, str) or value not in choices:
            raise ValueError(f"not one of {', '.join(choices)}")
        return value
    return check


def _prefilters(value) -> str:
    if not isinstance(value, str) or not all(op in PREFILTER_OPS for op in value.split(",")):
        raise ValueError(f"not a list of {', '.join(PREFILTER_OPS)}")
    return value


def _version(value) -> int:
    if isinstance(value, bool) or value != RECORD_VERSION:
        raise ValueError(f"not {RECORD_VERSION} (made by another version of bumpkit)")
    return int(value)


#: what made the map: a height map (``bumpkit normals``; the default when a record does not say)
#: or a bake (``bumpkit bake``: its convention and size only, no strength, which a bake has none of)
RECORD_SOURCES = ("height", "bake")


def recorded_strength(record: dict | None) -> bool:
    """True when a record tells the strength its map was made with (a height's map, not a bake)."""
    return record is not None and record.get("source", "height") == "height"


#: the record's fields and the check each value passes on read; unknown fields are dropped
RECORD_FIELDS = {
    "kernel": _one_of(KERNELS), "height_range": _nonzero, "texel_size": _positive, "texture_size": _positive,
    "strength": _nonzero, "convention": _one_of(tuple(GREEN_SIGN)), "edge": _one_of(EDGES),
    "channel": _one_of(CHANNELS), "invert": _flag, "blur": lambda v: check_blur(_number(v)),
    "prefilter": _prefilters, "alpha": _one_of(ALPHA_CONTENTS), "width": _side, "height": _side,
    "version": _version, "source": _one_of(RECORD_SOURCES),
}


def check_record(record, where: str = "normal map") -> dict:
    """A record's fields, each range-checked, with unknown and None fields dropped.

    Raises
    ------
    InputError
        ``where: corrupt bumpkit:normals record: ...``, naming the first bad field; also
        when the fields together are inconsistent (both texel and texture size, a
        spectral kernel with clamped edges, a slope scale over :data:`MAX_SLOPE_SCALE`).
    """
    what = f"{where}: corrupt bumpkit:normals record"
    if not isinstance(record, dict):
        raise InputError(f"{what} (not an object)")
    out = {}
    for name, check in RECORD_FIELDS.items():
        value = record.get(name)
        if value is None:
            continue
        try:
            out[name] = check(value)
        except InputError as exc:  # the computation's own rule, with its own message
            raise InputError(f"{what}: {exc}") from None
        except (TypeError, ValueError) as exc:
            shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:37] + "..."
            raise InputError(f"{what}: field {name!r} = {shown}: {exc}") from None
    options = {f.name: out[f.name] for f in dataclasses.fields(NormalMapOptions) if f.name in out}
    try:
        NormalMapOptions(**options).check(out.get("width"))
    except InputError as exc:
        raise InputError(f"{what}: {exc}") from None
    return out
