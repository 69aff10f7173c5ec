"""GPU post-process passes: the course's colour conversions and 3x3 filters on a rendered frame.

The same ops as :func:`bumpkit.maps.filters.apply_filters`, with the same weights and
constants (passed to the shaders as uniforms from :mod:`bumpkit.maps.filters` and
:mod:`bumpkit.maps.colour`), so a frame filtered on the GPU equals the CPU result
within 1/255 on 8-bit images (``tests/test_post.py``).

Each pass reads a texture with ``texelFetch`` (exact texel values, no filtering)
and writes an RGBA32F texture, so a chain keeps float precision between passes;
with ``clamp=True`` (the default for display frames) colour is clamped to [0, 1]
after every pass, as storing each pass in an 8-bit frame would, and as the CPU
pipeline does for integer images.
"""

from __future__ import annotations

from typing import Iterable

import numpy as np

from ..maps.colour import HEAT_COLOURS, HEAT_STOPS, SEPIA_TINT
from ..conventions import LUMA_WEIGHTS
from ..errors import InputError
from ..maps.filters import EDGE_MODES, GRADIENT_KERNELS, KERNELS, parse_ops
from .shaders import load_program
from .context import get_context

#: post ops use clamp-to-edge borders by default: a rendered frame does not tile
DEFAULT_POST_EDGE = "clamp"

_FILTER_MODE = {"blur": 0, "sharpen": 0, "laplacian": 0, "dilate": 1, "erode": 2, "sobel": 3, "prewitt": 3}
_COLOUR_MODE = {"gray": 0, "sepia": 1, "heat": 2}


def fullscreen_vao(ctx, program):
    cache = ctx.extra.setdefault("post_vaos", {}) if isinstance(getattr(ctx, "extra", None), dict) else {}
    vao = cache.get(program.glo)
    if vao is None:
        vao = ctx.vertex_array(program, [])
        cache[program.glo] = vao
    return vao


def park_framebuffer(ctx):
    """A 1x1 framebuffer kept for the context's life, bound when nothing else should be."""
    extra = ctx.extra if isinstance(getattr(ctx, "extra", None), dict) else {}
    fbo = extra.get("parking_fbo")
    if fbo is None:
        fbo = ctx.framebuffer(color_attachments=[ctx.texture((1, 1), 4)])
        extra["parking_fbo"] = fbo
    return fbo


def _set_array(program, name: str, values) -> None:
    member = program.get(name, None)
    if member is not None:
        member.write(np.ascontiguousarray(values, dtype=np.float32).tobytes())


def _program_for(ctx, op: str, edge: str):
    if isinstance(op, tuple):  # frame <-> display conversion
        _, mode, flatten = op
        return load_program(ctx, "post_frame", {"FRAME_MODE": mode, "FLATTEN": bool(flatten)})
    if op in _COLOUR_MODE:
        program = load_program(ctx, "post_colour", {"COLOUR_MODE": _COLOUR_MODE[op]})
        if "u_luma" in program:
            program["u_luma"].value = tuple(float(x) for x in LUMA_WEIGHTS)
        if "u_tint" in program:
            program["u_tint"].value = tuple(float(x) for x in SEPIA_TINT)
        if "u_heat_count" in program:
            program["u_heat_count"].value = len(HEAT_STOPS)
            _set_array(program, "u_heat_stops", np.pad(HEAT_STOPS, (0, 16 - len(HEAT_STOPS))))
            _set_array(program, "u_heat_colours",
                       np.pad(HEAT_COLOURS, ((0, 16 - len(HEAT_STOPS)), (0, 0))))
        return program
    program = load_program(ctx, "post_filter", {"FILTER_MODE": _FILTER_MODE[op],
                                                "EDGE_MODE": EDGE_MODES.index(edge)})
    if op in KERNELS:
        _set_array(program, "u_weights", KERNELS[op].ravel())
        _set_array(program, "u_weights_y", np.zeros(9))
    elif op in GRADIENT_KERNELS:
        kx, ky = GRADIENT_KERNELS[op]
        _set_array(program, "u_weights", kx.ravel())
        _set_array(program, "u_weights_y", ky.ravel())
    return program


def apply_post(ctx, texture, ops: str | Iterable[str], *, iterations: int = 1,
               edge: str = DEFAULT_POST_EDGE, clamp: bool = True, frame: bool = True):
    """Run a chain of post-process ops over a texture on the GPU.

    Parameters
    ----------
    ctx : moderngl.Context
    texture : moderngl.Texture
        RGBA source (any colour format; read with ``texelFetch`` at mip level 0).
        Left untouched.
    ops : ``"sobel,heat"`` or a sequence of names from :data:`bumpkit.maps.filters.OPS`.
    iterations : each 3x3 filter runs this many times; colour conversions once
        (as :func:`bumpkit.maps.filters.apply_filters`).
    edge : border handling, one of ``wrap``, ``clamp`` (default), ``mirror``, ``reflect``.
    clamp : clamp colour to [0, 1] after every pass.
    frame : the texture is a bumpkit frame (linear colour premultiplied by coverage,
        what :mod:`bumpkit.render.pipeline` renders), and the ops see it as it is
        displayed, sRGB-encoded, as the course filters the frame buffer and as
        ``bumpkit filter`` sees the saved PNG; the result is converted back to a
        frame. Colour conversions keep the coverage; a chain with a 3x3 filter
        first flattens the frame over black and returns it opaque (a filter needs
        the colour of transparent neighbours too). ``False``: the texture's
        values are filtered as they are.

    Returns
    -------
    moderngl.Texture
        A new RGBA32F texture of the same size (the caller releases it).
    """
    names = parse_ops(ops)
    if edge not in EDGE_MODES:
        raise InputError(f"unknown edge mode {edge!r}; choose from {', '.join(EDGE_MODES)}")
    if isinstance(iterations, bool) or not isinstance(iterations, (int, np.integer)) or iterations < 1:
        raise InputError(f"iterations must be a positive integer, got {iterations!r}")
    passes = []
    for op in names:
        passes.extend([op] * (1 if op in _COLOUR_MODE else int(iterations)))
    if frame:
        flatten = any(op not in _COLOUR_MODE for op in names)
        passes = [("frame", 0, flatten), *passes, ("frame", 1, False)]
    size = texture.size
    targets = [ctx.texture(size, 4, dtype="f4") for _ in range(min(2, len(passes)))]
    fbos = [ctx.framebuffer(color_attachments=[t]) for t in targets]
    # rebound before our framebuffers are released: moderngl re-binds ctx.fbo after creating any
    # framebuffer, and a freed one there makes the next ctx.framebuffer() raise GL_INVALID_OPERATION
    previous_fbo = ctx.fbo if ctx.fbo is not None else park_framebuffer(ctx)
    source = texture
    try:
        ctx.disable(ctx.DEPTH_TEST | ctx.BLEND | ctx.CULL_FACE)
        for i, op in enumerate(passes):
            program = _program_for(ctx, op, edge)
            if "u_clamp" in program:
                program["u_clamp"].value = bool(clamp)
            if "u_source" in program:
                program["u_source"].value = 0
            fbo = fbos[i % 2]
            fbo.use()
            ctx.viewport = (0, 0, *size)
            source.use(location=0)
            fullscreen_vao(ctx, program).render(vertices=3)
            source = targets[i % 2]
        result = source
    finally:
        previous_fbo.use()
        for fbo in fbos:
            fbo.release()
    for t in targets:
        if t is not result:
            t.release()
    return result


def post_process_image(image: np.ndarray, ops: str | Iterable[str], *, iterations: int = 1,
                       edge: str = DEFAULT_POST_EDGE, ctx=None) -> np.ndarray:
    """GPU twin of :func:`bumpkit.maps.filters.apply_filters` for a numpy image.

    Parameters
    ----------
    image : (H, W, C) uint8, uint16 or float, C in 1..4 (row 0 = top).
    ops, iterations, edge : as :func:`apply_post`.
    ctx : moderngl.Context, optional (default: :func:`bumpkit.render.context.get_context`).

    Returns
    -------
    (H, W, C) array of the input's dtype (float32 for float input); integer
    images are clamped after every pass and rounded at the end.
    """

    ctx = ctx or get_context()
    arr = np.asarray(image)
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.ndim != 3 or not 1 <= arr.shape[2] <= 4 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise InputError(f"image: expected (H, W) or (H, W, 1..4), got shape {np.shape(image)}")
    integer = arr.dtype in (np.uint8, np.uint16)
    if integer:
        f = arr.astype(np.float32) / np.float32(np.iinfo(arr.dtype).max)
    elif arr.dtype.kind == "f":
        f = arr.astype(np.float32)
        if not np.isfinite(f).all():
            raise InputError("image: contains NaN or Inf")
    else:
        raise InputError(f"image: unsupported dtype {arr.dtype}")
    h, w, c = f.shape
    rgba = np.ones((h, w, 4), np.float32)
    if c in (1, 2):
        rgba[..., :3] = f[..., :1]
        if c == 2:
            rgba[..., 3] = f[..., 1]
    else:
        rgba[..., :c] = f
    src = ctx.texture((w, h), 4, np.ascontiguousarray(rgba[::-1]).tobytes(), dtype="f4")
    try:
        out_tex = apply_post(ctx, src, ops, iterations=iterations, edge=edge, clamp=integer, frame=False)
        data = np.frombuffer(out_tex.read(), np.float32).reshape(h, w, 4)[::-1]
        out_tex.release()
    finally:
        src.release()
    names = parse_ops(ops)
    colour_grows = c in (1, 2) and any(op in ("sepia", "heat") for op in names)
    if c in (1, 2) and not colour_grows:
        out = data[..., :1] if c == 1 else data[..., [0, 3]]
    elif c in (1, 2):
        out = data[..., :3] if c == 1 else data
    else:
        out = data[..., :c]
    if integer:
        scale = np.float32(np.iinfo(arr.dtype).max)
        out = np.rint(np.clip(out, 0.0, 1.0) * scale).astype(arr.dtype)
    else:
        out = out.astype(np.float32)
    if np.ndim(image) == 2 and out.shape[2] == 1:
        out = out[:, :, 0]
    return np.ascontiguousarray(out)
