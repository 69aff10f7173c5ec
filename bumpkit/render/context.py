"""The one OpenGL context bumpkit renders with.

A standalone (window-less) context through EGL works on a headless machine:
Mesa's llvmpipe renders on the CPU (OpenGL 4.5 core), a GPU driver's EGL on a
machine with one. The context is created on first use and cached for the
process, so ``import bumpkit`` never creates one.
"""

from __future__ import annotations

import os

from ..errors import RenderError

#: Lowest OpenGL version the programs need (``#version 410 core``; tessellation).
REQUIRED_GL_VERSION = 410

#: Environment variable that picks the glcontext backend ("egl" unless set).
BACKEND_ENV = "BUMPKIT_GL_BACKEND"

_INSTALL_HINT = (
    "headless rendering needs an EGL + OpenGL driver: on Debian/Ubuntu "
    "`apt-get install libegl1 libgl1-mesa-dri` (Mesa llvmpipe renders on the CPU), "
    "or the GPU vendor's EGL driver; the Python side needs `pip install moderngl glcontext`"
)

_context = None


def get_context():
    """Return the process-wide standalone OpenGL context, creating it on first call.

    Returns
    -------
    moderngl.Context
        An OpenGL >= 4.1 core context (4.5 on Mesa llvmpipe).

    Raises
    ------
    RenderError
        When moderngl is missing or no context can be created; the message says
        what is missing and how to install it.
    """
    global _context
    if _context is not None:
        return _context
    try:
        import moderngl
    except ImportError as exc:  # pragma: no cover - moderngl is a dependency
        raise RenderError(f"cannot render: moderngl is not importable ({exc}); {_INSTALL_HINT}") from None
    backend = os.environ.get(BACKEND_ENV, "egl") or None
    try:
        ctx = moderngl.create_standalone_context(require=REQUIRED_GL_VERSION, backend=backend)
    except Exception as exc:  # glcontext raises plain Exception subclasses
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise RenderError(
            f"cannot create an OpenGL {REQUIRED_GL_VERSION // 100}.{REQUIRED_GL_VERSION // 10 % 10} "
            f"context (backend {backend!r}): {detail}; {_INSTALL_HINT}"
        ) from None
    ctx.extra = {"programs": {}}
    _context = ctx
    return ctx
