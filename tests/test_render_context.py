"""The GL context factory, the .glsl program loader, the GPU mesh helper and read-back.

Properties: one cached context; programs compile from package data and report compile
errors with the .glsl file and line; a quad drawn through the standard attribute names
reads back with the expected normal and coverage; no GL context -> one RenderError that
says how to install a driver.
"""

import numpy as np
import pytest

import bumpkit.render.context as context_mod
from bumpkit.errors import RenderError
from bumpkit.render import shaders
from bumpkit.render.camera import orthographic, set_uniform
from bumpkit.render.context import get_context
from bumpkit.render.gpumesh import GpuMesh
from bumpkit.render.shaders import load_program
from bumpkit.render.targets import RenderTarget


def quad_arrays():
    positions = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float32)
    normals = np.tile(np.array([0, 0, 1], np.float32), (4, 1))
    uvs = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32)
    triangles = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    return positions, normals, uvs, triangles


def test_context_is_cached_and_modern(ctx):
    assert get_context() is ctx
    assert ctx.version_code >= 410


def test_program_cached_per_defines(ctx):
    a = load_program(ctx, "surface", {"OUTPUT_NORMAL": 1})
    assert load_program(ctx, "surface", {"OUTPUT_NORMAL": 1}) is a
    assert load_program(ctx, "surface", {"OUTPUT_DIFFUSE": 1}) is not a


def test_quad_normal_readback_float_and_8bit(ctx):
    positions, normals, uvs, triangles = quad_arrays()
    mesh = GpuMesh(ctx, positions, triangles, normals=normals, uvs=uvs)
    program = load_program(ctx, "surface", {"OUTPUT_NORMAL": 1})
    # the quad covers the left half of the frame only: x in [-1, 1] of a [-1, 3] window
    set_uniform(program, "u_model", np.eye(4))
    set_uniform(program, "u_view", np.eye(4))
    set_uniform(program, "u_proj", orthographic(-1, 3, -1, 1, -1, 1))
    set_uniform(program, "u_normal_matrix", np.eye(3))
    for fmt, scale in (("rgba32f", 1.0), ("rgba8", 255.0), ("rgba16", 65535.0)):
        target = RenderTarget(ctx, (64, 32), fmt)
        target.use()
        mesh.draw(program)
        image = target.read().astype(np.float64) / scale
        assert image.shape == (32, 64, 4)
        left, right = image[:, :32], image[:, 32:]
        np.testing.assert_allclose(left[..., :3], np.broadcast_to([0, 0, 1], left[..., :3].shape), atol=1e-6)
        assert (left[..., 3] == 1).all() and (right == 0).all()
        target.release()
    mesh.release()


def test_msaa_target_resolves_partial_coverage(ctx):
    # a triangle edge across the frame: MSAA gives intermediate coverage, no MSAA only 0/1
    positions = np.array([[-1, -1, 0], [1, -1, 0], [-1, 1, 0]], np.float32)
    normals = np.tile(np.array([0, 0, 1], np.float32), (3, 1))
    mesh = GpuMesh(ctx, positions, np.array([[0, 1, 2]]), normals=normals)
    program = load_program(ctx, "surface", {"OUTPUT_NORMAL": 1})
    for name, m in (("u_model", np.eye(4)), ("u_view", np.eye(4)), ("u_proj", np.eye(4)),
                    ("u_normal_matrix", np.eye(3))):
        set_uniform(program, name, m)
    levels = {}
    for samples in (0, 4):
        target = RenderTarget(ctx, (32, 32), "rgba32f", samples=samples)
        target.use()
        mesh.draw(program)
        alpha = target.read()[..., 3]
        levels[samples] = np.unique(np.round(alpha, 3))
        # about half the frame is covered either way
        assert abs(alpha.mean() - 0.5) < 0.05
        target.release()
    assert set(levels[0]) <= {0.0, 1.0}
    assert len(levels[4]) > 2
    mesh.release()


def test_no_gl_context_is_one_clear_error(monkeypatch):
    import moderngl

    def fail(**kwargs):
        raise Exception("eglGetDisplay failed")

    monkeypatch.setattr(context_mod, "_context", None)
    monkeypatch.setattr(moderngl, "create_standalone_context", fail)
    with pytest.raises(RenderError) as info:
        get_context()
    message = str(info.value)
    assert "eglGetDisplay failed" in message and "apt-get install" in message and "\n" not in message


def test_compile_error_names_file_and_line(ctx, monkeypatch):
    files = {
        "broken.glsl": '#include "lib_bad.glsl"\n#if defined VERTEX_SHADER\nvoid main() { gl_Position = vec4(0); }\n'
                       "#elif defined FRAGMENT_SHADER\nout vec4 f;\nvoid main() { f = undefined_thing; }\n#endif\n",
        "lib_bad.glsl": "// a library\nfloat ok() { return 1.0; }\n",
    }
    monkeypatch.setattr(shaders, "read_shader_source", lambda n: files[n if n.endswith(".glsl") else n + ".glsl"])
    with pytest.raises(RenderError) as info:
        load_program(ctx, "broken")
    assert "broken.glsl:6" in str(info.value)
    files["lib_bad.glsl"] = "// a library\nfloat bad() { return nope; }\n"
    files["broken.glsl"] = files["broken.glsl"].replace("undefined_thing", "vec4(1)")
    with pytest.raises(RenderError) as info:
        load_program(ctx, "broken", {"X": 2})
    assert "lib_bad.glsl:2" in str(info.value)


def test_unknown_program_and_missing_attribute(ctx):
    with pytest.raises(RenderError, match="no shader program"):
        load_program(ctx, "no_such_program")
    positions, normals, uvs, triangles = quad_arrays()
    mesh = GpuMesh(ctx, positions, triangles, normals=normals, uvs=uvs)
    program = load_program(ctx, "surface", {"HAS_NORMAL_MAP": 1, "OUTPUT_NORMAL": 1})
    with pytest.raises(RenderError, match="in_tangent"):
        mesh.vertex_array(program)
    mesh.release()


def test_import_bumpkit_creates_no_context():
    import subprocess
    import sys

    code = ("import sys, bumpkit; bumpkit.render_mesh; bumpkit.verify_mesh; bumpkit.get_context; "
            "import bumpkit.render.pipeline, bumpkit.cli.render; "
            "assert 'moderngl' not in sys.modules and 'glcontext' not in sys.modules, 'GL imported'")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


class _RefusingContext:
    """The real context, except that the driver refuses to attach a framebuffer."""

    def __init__(self, ctx, info=None):
        self._ctx, self._info = ctx, info

    def __getattr__(self, name):
        return getattr(self._ctx, name)

    @property
    def info(self):
        return self._info if self._info is not None else self._ctx.info

    def framebuffer(self, *args, **kwargs):
        import moderngl

        raise moderngl.Error("the framebuffer is not complete (INCOMPLETE_ATTACHMENT)")


def test_target_the_driver_cannot_allocate_is_one_render_error(ctx):
    with pytest.raises(RenderError, match=r"render size 64x64 .*render it smaller"):
        RenderTarget(_RefusingContext(ctx), (64, 64), "rgba32f", samples=4)
    assert ctx.error == "GL_NO_ERROR"  # what was allocated before the refusal is released


def test_target_beyond_the_driver_limit_is_refused_before_allocating(ctx):
    info = dict(ctx.info, GL_MAX_TEXTURE_SIZE=256)
    with pytest.raises(RenderError, match="at most 256 pixels a side"):
        RenderTarget(_RefusingContext(ctx, info), (512, 128))
