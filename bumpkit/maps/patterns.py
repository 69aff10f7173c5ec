"""The course's four procedural textures, evaluated in numpy.

Each pattern is a function of the object-space position V (any length; it is
normalised first, as the course's shaders do) returning an RGB colour. These
functions transcribe the course's GLSL line by line, in float32, with GLSL's
``step``, ``mod``, ``smoothstep`` and ``mix``; ``bumpkit/shaders/
procedural_pattern.glsl`` is the GPU twin that renders and bakes them. Keep
the two in step: the tests compare them pixel by pixel.

Patterns (constants exactly as in the course)
---------------------------------------------
bands
    Example #1: ``step(1, mod((z + 1) * 8 / 2, 2))``: 8 white and black bands
    along z over the sphere.
checker
    Example #2: the same on x, y and z, combined by a 3-way xor:
    ``step(0.5, mod(x + y + z, 2))``.
beachball
    Example #3: the ball is mirrored across x and z (``NV.xz *= sign(x)``),
    then red, green, yellow (red + green) and blue gores from the half-spaces
    north (0, 0, 1), north-east (0.707, 0, 0.707) and north-west
    (-0.707, 0, 0.707), white caps where ``|y| > 1 - 0.03``; every edge is a
    ``smoothstep`` over 0.005.
star
    Example #4: a red star (0.6, 0, 0) on yellow (0.6, 0.5, 0) from five
    half-spaces offset by the star size 0.2, inside when all five agree
    (``clamp(-3 + sum, 0, 1)``), with a blue (0, 0.3, 0.6) stripe where
    ``|z| < 0.4``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError

PATTERNS = ("bands", "checker", "beachball", "star")
DEFAULT_PATTERN = "star"

NUM_SQUARES_PER_SIDE = 8
ON_COLOUR = np.array([1.0, 1.0, 1.0], np.float32)
OFF_COLOUR = np.array([0.0, 0.0, 0.0], np.float32)

BALL_RED = np.array([1.0, 0.0, 0.0], np.float32)
BALL_GREEN = np.array([0.0, 1.0, 0.0], np.float32)
BALL_BLUE = np.array([0.0, 0.0, 1.0], np.float32)
BALL_WHITE = np.array([1.0, 1.0, 1.0], np.float32)
BALL_BLACK = np.array([0.0, 0.0, 0.0], np.float32)
NORTH_HALF_SPACE = np.array([0.0, 0.0, 1.0], np.float32)
NORTHEAST_HALF_SPACE = np.array([0.707, 0.0, 0.707], np.float32)
NORTHWEST_HALF_SPACE = np.array([-0.707, 0.0, 0.707], np.float32)
CAP_SIZE = np.float32(0.03)
SMOOTH_EDGE_TOL = np.float32(0.005)

STAR_RED = np.array([0.6, 0.0, 0.0], np.float32)
STAR_YELLOW = np.array([0.6, 0.5, 0.0], np.float32)
STAR_BLUE = np.array([0.0, 0.3, 0.6], np.float32)
STAR_HALF_SPACES = np.array([
    [0.31, 0.95, 0.0],
    [-0.81, 0.59, 0.0],
    [-0.81, -0.59, 0.0],
    [0.31, -0.95, 0.0],
    [1.0, 0.0, 0.0],
], np.float32)
STRIPE_THICKNESS = np.float32(0.4)
STAR_SIZE = np.float32(0.2)


# --- GLSL built-ins, float32 -------------------------------------------------------------------
def glsl_step(edge, x):
    return np.where(np.asarray(x) < edge, np.float32(0.0), np.float32(1.0)).astype(np.float32)


def glsl_mod(x, y):
    """GLSL ``mod``: x - y * floor(x / y) (not C's fmod)."""
    x = np.asarray(x, np.float32)
    y = np.float32(y)
    return (x - y * np.floor(x / y)).astype(np.float32)


def glsl_smoothstep(e0, e1, x):
    t = np.clip((np.asarray(x, np.float32) - np.float32(e0)) / (np.float32(e1) - np.float32(e0)), 0.0, 1.0)
    return (t * t * (np.float32(3.0) - np.float32(2.0) * t)).astype(np.float32)


def glsl_mix(a, b, t):
    t = np.asarray(t, np.float32)[..., None]
    return (a * (np.float32(1.0) - t) + b * t).astype(np.float32)


def _normalize(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return (v / n).astype(np.float32)


# --- the four patterns -------------------------------------------------------------------------
def bands(nv: np.ndarray) -> np.ndarray:
    on_or_off = ((nv[..., 2] + np.float32(1.0)) * np.float32(NUM_SQUARES_PER_SIDE)) / np.float32(2.0)
    on_or_off = glsl_step(1.0, glsl_mod(on_or_off, 2.0))
    return glsl_mix(OFF_COLOUR, ON_COLOUR, on_or_off)


def checker(nv: np.ndarray) -> np.ndarray:
    on_or_off = ((nv + np.float32(1.0)) * np.float32(NUM_SQUARES_PER_SIDE)) / np.float32(2.0)
    on_or_off = glsl_step(1.0, glsl_mod(on_or_off, 2.0))
    x = glsl_step(0.5, glsl_mod(on_or_off[..., 0] + on_or_off[..., 1] + on_or_off[..., 2], 2.0))
    return glsl_mix(OFF_COLOUR, ON_COLOUR, x)


def beachball(nv: np.ndarray) -> np.ndarray:
    nv = nv.copy()
    mirror = np.where(nv[..., 0] >= 0.0, np.float32(1.0), np.float32(-1.0))
    nv[..., 0] *= mirror
    nv[..., 2] *= mirror
    dx = nv @ NORTH_HALF_SPACE
    dy = nv @ NORTHEAST_HALF_SPACE
    dz = nv @ NORTHWEST_HALF_SPACE
    dw = np.abs(nv[..., 1]) - np.float32(1.0) + CAP_SIZE
    dx, dy, dz, dw = (glsl_smoothstep(0.0, SMOOTH_EDGE_TOL, d) for d in (dx, dy, dz, dw))
    surf = glsl_mix(BALL_BLACK, BALL_RED, dx)
    surf = surf + glsl_mix(BALL_BLACK, BALL_GREEN, dy * (np.float32(1.0) - dz))
    surf = glsl_mix(surf, BALL_BLUE, np.float32(1.0) - dy)
    return glsl_mix(surf, BALL_WHITE, dw)


def star(nv: np.ndarray) -> np.ndarray:
    in_out = np.float32(-3.0)
    dist = nv @ STAR_HALF_SPACES.T + STAR_SIZE          # (..., 5): 4 "vector" + 1 "scalar" dots
    dist = glsl_smoothstep(0.0, SMOOTH_EDGE_TOL, dist)
    in_out = np.clip(in_out + dist.sum(axis=-1, dtype=np.float32), 0.0, 1.0)
    surf = glsl_mix(STAR_YELLOW, STAR_RED, in_out)
    in_out = glsl_smoothstep(0.0, SMOOTH_EDGE_TOL, np.abs(nv[..., 2]) - STRIPE_THICKNESS)
    return glsl_mix(STAR_BLUE, surf, in_out)


_FUNCTIONS = {"bands": bands, "checker": checker, "beachball": beachball, "star": star}


def check_pattern(pattern: str) -> str:
    name = str(pattern).strip().lower()
    if name not in _FUNCTIONS:
        raise InputError(f"unknown procedural pattern {pattern!r}; choose from {', '.join(PATTERNS)}")
    return name


def evaluate(pattern: str, positions: np.ndarray) -> np.ndarray:
    """Evaluate a procedural pattern at object-space positions.

    Parameters
    ----------
    pattern : one of :data:`PATTERNS`.
    positions : (..., 3) float array, object-space positions V (normalised
        inside, as in the course; a zero vector gives NaN, as in GLSL it is
        undefined).

    Returns
    -------
    (..., 3) float32 RGB in [0, 1].
    """
    fn = _FUNCTIONS[check_pattern(pattern)]
    v = np.asarray(positions, dtype=np.float32)
    if v.shape[-1:] != (3,):
        raise InputError(f"positions: expected shape (..., 3), got {v.shape}")
    return fn(_normalize(v))
