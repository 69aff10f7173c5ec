"""Offscreen framebuffers and read-back to numpy.

moderngl's dtype names are a trap: ``'u1'``/``'u2'`` are *integer* formats a
normal fragment shader cannot write. Colour targets here use ``'f1'`` (RGBA8,
normalised), ``'nu2'`` (RGBA16, normalised), ``'f2'`` / ``'f4'`` (float).

Read-back returns images with row 0 = the top of the picture (GL's row 0 is
the bottom), the layout bumpkit stores every image in.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, RenderError
from .defaults import MAX_TARGET_SIZE
from .textures import GL_NEAREST

#: target format name -> (moderngl dtype, numpy dtype of the read-back)
FORMATS = {
    "rgba8": ("f1", np.uint8),
    "rgba16": ("nu2", np.uint16),
    "rgba16f": ("f2", np.float16),
    "rgba32f": ("f4", np.float32),
}


def parse_size(text: str) -> tuple[int, int]:
    """``"512"`` -> (512, 512); ``"640x480"`` -> (640, 480)."""
    parts = text.lower().split("x")
    try:
        values = [int(p) for p in parts]
    except ValueError:
        raise InputError(f"size {text!r}: expected W or WxH in pixels") from None
    if len(values) == 1:
        values = values * 2
    if len(values) != 2:
        raise InputError(f"size {text!r}: expected W or WxH in pixels")
    return check_size(tuple(values))


def check_size(size) -> tuple[int, int]:
    w, h = (int(v) for v in size)
    if not (1 <= w <= MAX_TARGET_SIZE and 1 <= h <= MAX_TARGET_SIZE):
        raise InputError(f"render size {w}x{h}: each side must be in [1, {MAX_TARGET_SIZE}]")
    return w, h


class RenderTarget:
    """A colour + depth framebuffer, optionally multisampled, with read-back.

    Parameters
    ----------
    ctx : moderngl.Context
    size : (width, height)
    fmt : {"rgba8", "rgba16", "rgba16f", "rgba32f"}
    samples : int
        0 or 1 for none, else the MSAA sample count (clamped to ``ctx.max_samples``).
        A multisampled target is resolved into a single-sample one on read.
    """

    def __init__(self, ctx, size, fmt: str = "rgba8", *, samples: int = 0):
        if fmt not in FORMATS:
            raise InputError(f"render target format {fmt!r}: expected one of {sorted(FORMATS)}")
        self.ctx = ctx
        self.size = check_size(size)
        self.fmt = fmt
        gl_dtype, self.np_dtype = FORMATS[fmt]
        samples = int(samples or 0)
        if samples < 0:
            raise InputError(f"MSAA samples {samples}: must be >= 0")
        self.samples = min(samples, ctx.max_samples) if samples > 1 else 0
        limit = min(int(ctx.info.get("GL_MAX_TEXTURE_SIZE", MAX_TARGET_SIZE)),
                    int(ctx.info.get("GL_MAX_RENDERBUFFER_SIZE", MAX_TARGET_SIZE)))
        what = f"render size {self.size[0]}x{self.size[1]} ({fmt}{f', MSAA {self.samples}' if self.samples else ''})"
        if max(self.size) > limit:
            raise RenderError(f"{what}: this OpenGL driver allows at most {limit} pixels a side")
        import moderngl

        self._objects = []
        try:
            self.texture = self._keep(ctx.texture(self.size, 4, dtype=gl_dtype))
            self.texture.filter = (GL_NEAREST, GL_NEAREST)  # read-back, never sampled smoothly
            self._depth = self._keep(ctx.depth_renderbuffer(self.size))
            self.resolved = self._keep(ctx.framebuffer(color_attachments=[self.texture],
                                                       depth_attachment=self._depth))
            if self.samples:
                self._ms_color = self._keep(ctx.renderbuffer(self.size, 4, samples=self.samples,
                                                             dtype=gl_dtype))
                self._ms_depth = self._keep(ctx.depth_renderbuffer(self.size, samples=self.samples))
                self.fbo = self._keep(ctx.framebuffer(color_attachments=[self._ms_color],
                                                      depth_attachment=self._ms_depth))
            else:
                self.fbo = self.resolved
        except moderngl.Error as exc:
            # the driver could not allocate it (memory, or a size the driver cannot attach)
            self.release()
            raise RenderError(f"{what}: the OpenGL driver cannot allocate this framebuffer ({exc}); "
                              "render it smaller or with fewer MSAA samples") from None

    def _keep(self, obj):
        self._objects.append(obj)
        return obj

    def use(self, clear=(0.0, 0.0, 0.0, 0.0)) -> None:
        """Bind for drawing and clear colour (``clear``) and depth."""
        self.fbo.use()
        self.ctx.viewport = (0, 0, *self.size)
        if clear is not None:
            self.fbo.clear(*clear, depth=1.0)

    def resolve(self):
        """Resolve MSAA samples into :attr:`texture`; returns the texture."""
        if self.samples:
            self.ctx.copy_framebuffer(self.resolved, self.fbo)
        return self.texture

    def read(self) -> np.ndarray:
        """(H, W, 4) image, row 0 = top; uint8, uint16, float16 or float32 by format."""
        self.resolve()
        w, h = self.size
        data = self.resolved.read(components=4, dtype=FORMATS[self.fmt][0])
        image = np.frombuffer(data, dtype=self.np_dtype).reshape(h, w, 4)
        return np.ascontiguousarray(image[::-1])

    def read_depth(self) -> np.ndarray:
        """(H, W) float32 window-space depth in [0, 1] (1 = cleared), row 0 = top.

        Single-sample targets only (a multisampled depth buffer has no one value per pixel).
        """
        if self.samples:
            raise ValueError("read_depth needs a target without MSAA")
        w, h = self.size
        data = self.resolved.read(components=1, attachment=-1, dtype="f4")
        return np.ascontiguousarray(np.frombuffer(data, np.float32).reshape(h, w)[::-1])

    def release(self) -> None:
        """Free the GL objects, framebuffers before their attachments, each exactly once."""
        import moderngl

        # moderngl re-binds "the current framebuffer" after creating the next one; if that
        # is one of these (deleted) ones, core GL raises INVALID_OPERATION, so bind 0
        ours = {o.glo for o in self._objects if isinstance(o, moderngl.Framebuffer)}
        if self.ctx.fbo is not None and self.ctx.fbo.glo in ours:
            self.ctx.detect_framebuffer(0).use()
        while self._objects:
            self._objects.pop().release()
