"""argparse ``type=`` parsers shared by every command, and the usage-error type.

Each parser raises ``argparse.ArgumentTypeError`` with the text it was given, so a
bad value becomes one ``bumpkit: error: argument --flag: ...`` line and exit
status 2, before any file is read. NaN and infinity are refused everywhere: no
option has a use for them. Parsers of values the library parses again (views,
sizes, vectors) return the text unchanged once it is known to be good.

A contradiction between flags that argparse cannot see (``--bands`` without
``--shading cel``) is raised as :class:`UsageError` from the command's run
function; :func:`bumpkit.cli.main` reports it exactly as argparse reports a bad
value.
"""

from __future__ import annotations

import argparse
import math

from ..io.images import DEFAULT_MAX_PIXELS
from ..mesh.scene import DEFAULT_MAX_TRIANGLES
from ..render.defaults import MAX_TARGET_SIZE, NAMED_VIEWS


class UsageError(Exception):
    """Flags that contradict each other: exit status 2, ``argument OPTION: message``.

    Parameters
    ----------
    option : the option string to blame (``"--bands"``), as the user would type it.
    message : what is wrong and what to do instead.
    """

    def __init__(self, option: str, message: str):
        super().__init__(f"argument {option}: {message}")
        self.option = option


def finite_float(text: str) -> float:
    """A finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"must be finite: {text!r}")
    return value


def nonzero_float(text: str) -> float:
    """A finite, non-zero float (for scales where 0 would erase the result, e.g. a strength)."""
    value = finite_float(text)
    if value == 0:
        raise argparse.ArgumentTypeError("0 makes every normal +Z (a flat map, whatever the height); "
                                         "give a non-zero value")
    return value


def positive_float(text: str) -> float:
    """A finite float > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not 0.0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a positive number: {text!r}")
    return value


#: The distances a flag may give (scene units): beyond them float32 geometry cannot use them
#: (1e-300 underflows to 0, 1e300 to infinity once offset from a float32 point).
MIN_DISTANCE, MAX_DISTANCE = 1e-12, 1e12


def distance(text: str) -> float:
    """A distance in scene units: finite and within [MIN_DISTANCE, MAX_DISTANCE]."""
    value = positive_float(text)
    if not MIN_DISTANCE <= value <= MAX_DISTANCE:
        raise argparse.ArgumentTypeError(f"must be a distance from {MIN_DISTANCE:g} to {MAX_DISTANCE:g}: {text!r}")
    return value


def nonneg_float(text: str) -> float:
    """A finite float >= 0."""
    value = finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0: {text!r}")
    return value


def unit_float(text: str) -> float:
    """A float in [0, 1]."""
    value = finite_float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1]: {text!r}")
    return value


def int_in(lo: int, hi: int | None = None):
    """A parser for integers in [lo, hi] (no upper bound when ``hi`` is None)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if hi is None and value < lo:
            raise argparse.ArgumentTypeError(f"must be >= {lo}: {text!r}")
        if hi is not None and not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be in [{lo}, {hi}]: {text!r}")
        return value
    return parse


def _numbers(text: str, what: str) -> list[float]:
    try:
        values = [float(p) for p in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"must be finite: {text!r}")
    return values


def vector3(*, lo: float | None = None, hi: float | None = None, nonzero: bool = False):
    """A parser for ``X,Y,Z`` (three finite numbers, each in [lo, hi]; not all zero
    when ``nonzero``). Returns the text."""
    def parse(text: str) -> str:
        values = _numbers(text, "X,Y,Z")
        if len(values) != 3:
            raise argparse.ArgumentTypeError(f"expected three numbers X,Y,Z, got {text!r}")
        if (lo is not None and min(values) < lo) or (hi is not None and max(values) > hi):
            bounds = f"in [{lo:g}, {hi:g}]" if lo is not None and hi is not None else (
                f">= {lo:g}" if lo is not None else f"<= {hi:g}")
            raise argparse.ArgumentTypeError(f"each component must be {bounds}: {text!r}")
        if nonzero and not any(values):
            raise argparse.ArgumentTypeError(f"must not be zero (it is a direction): {text!r}")
        return text
    return parse


def camera_view(text: str) -> str:
    """A camera view: a name of :data:`~bumpkit.render.defaults.NAMED_VIEWS` or
    ``AZ,EL`` in degrees with the elevation in [-90, 90]. Returns the text."""
    if text.strip().lower() in NAMED_VIEWS:
        return text
    values = _numbers(text, f"one of {', '.join(NAMED_VIEWS)} or AZ,EL in degrees")
    if len(values) != 2:
        raise argparse.ArgumentTypeError(
            f"expected one of {', '.join(NAMED_VIEWS)} or AZ,EL in degrees, got {text!r}")
    if not -90.0 <= values[1] <= 90.0:
        raise argparse.ArgumentTypeError(f"elevation must be in [-90, 90] degrees: {text!r}")
    return text


def image_size(text: str) -> str:
    """``W`` or ``WxH`` in pixels, each side in [1, MAX_TARGET_SIZE]. Returns the text."""
    parts = text.lower().split("x")
    try:
        values = [int(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected W or WxH in pixels, got {text!r}") from None
    if len(values) not in (1, 2):
        raise argparse.ArgumentTypeError(f"expected W or WxH in pixels, got {text!r}")
    if not all(1 <= v <= MAX_TARGET_SIZE for v in values):
        raise argparse.ArgumentTypeError(f"each side must be in [1, {MAX_TARGET_SIZE}] pixels: {text!r}")
    return text


#: MSAA sample counts a framebuffer can have (GL drivers take powers of two; 0 = off).
MSAA_COUNTS = (0, 1, 2, 4, 8, 16, 32, 64)


def msaa_samples(text: str) -> int:
    """An MSAA sample count from :data:`MSAA_COUNTS`."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value not in MSAA_COUNTS:
        raise argparse.ArgumentTypeError(
            f"must be 0 (off) or a power of two up to {MSAA_COUNTS[-1]}: {text!r}")
    return value


def percentile_tilt(text: str) -> tuple[float, float]:
    """``P,DEG``: a percentile in (0, 100] and a tilt in (0, 90) degrees."""
    values = _numbers(text, "P,DEG (a percentile of the slopes and a tilt in degrees, e.g. 99,25)")
    if len(values) != 2:
        raise argparse.ArgumentTypeError(
            f"expected P,DEG (a percentile of the slopes and a tilt in degrees, e.g. 99,25), got {text!r}")
    p, deg = values
    if not 0.0 < p <= 100.0:
        raise argparse.ArgumentTypeError(f"the percentile must be in (0, 100]: {text!r}")
    if not 0.0 < deg < 90.0:
        raise argparse.ArgumentTypeError(f"the tilt must be in (0, 90) degrees: {text!r}")
    return p, deg


def op_list(choices, what: str = "filter op"):
    """A parser for ``OP[,OP...]``, each one of ``choices`` (case and spaces ignored).
    Returns the list of names."""
    def parse(text: str) -> list[str]:
        ops = [op.strip().lower() for op in text.split(",") if op.strip()]
        bad = [op for op in ops if op not in choices]
        if not ops or bad:
            raise argparse.ArgumentTypeError(
                f"unknown {what} {', '.join(map(repr, bad)) or repr(text)}; choose from {', '.join(choices)}")
        return ops
    return parse


def _count(what: str):
    """A parser of a count >= 1 of ``what`` (``1e9`` is accepted), for the limit flags."""
    def parse(text: str) -> int:
        try:
            value = int(float(text))
        except (ValueError, OverflowError):  # OverflowError: "inf"
            raise argparse.ArgumentTypeError(f"not a {what}: {text!r}") from None
        if value < 1:
            raise argparse.ArgumentTypeError(f"must be at least 1: {text!r}")
        return value
    return parse


pixel_count = _count("pixel count")
triangle_count = _count("triangle count")


def add_max_triangles(parser) -> None:
    """The ``--max-triangles`` option of every command that draws or flattens a whole scene."""
    parser.add_argument("--max-triangles", type=triangle_count, default=DEFAULT_MAX_TRIANGLES, metavar="N",
                        help="refuse a scene that places more triangles, every instance counted "
                             f"(default {DEFAULT_MAX_TRIANGLES:.0e})")


def add_max_pixels(parser) -> None:
    """The ``--max-pixels`` option of every command that decodes images."""
    parser.add_argument("--max-pixels", type=pixel_count, default=DEFAULT_MAX_PIXELS, metavar="N",
                        help="refuse any image (textures included) with more pixels, checked from "
                             "its header before decoding; also raises Pillow's own cap")
