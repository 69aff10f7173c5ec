"""Hostile OBJ files: every parse terminates, one grammar whatever the file's size."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from bumpkit.errors import InputError
from bumpkit.io.meshio import load_mesh

TRIANGLE = b"v 0 0 0\nv 1 0 0\nv 0 1 0\n"


def run_python(code: str, timeout: float = 60.0) -> str:
    """Run code in a fresh interpreter; a hang fails the test instead of hanging the suite."""
    try:
        done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                              text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        pytest.fail(f"did not finish within {timeout} s (a parser loop that does not advance)")
    assert done.returncode == 0, done.stderr
    return done.stdout


@pytest.mark.parametrize("byte", [0x00, 0x01, 0x0B, 0x0C, 0x1F])
def test_face_line_ending_in_a_control_byte_terminates(byte):
    # the counting pass used to stop advancing on a corner token that starts with a
    # control byte; a hang here would never return
    out = run_python(f"""
        import numpy as np
        from bumpkit.io.objparse import parse_obj
        data = {TRIANGLE!r} + b"f 1 2 3" + bytes([{byte}]) + b"\\n" + b"f 3 2 1\\n"
        for chunks in (1, 2, 7):
            print(parse_obj(np.frombuffer(data, np.uint8), chunks)[0])
        """, timeout=30)
    statuses = {int(s) for s in out.split()}
    assert len(statuses) == 1 and statuses <= {0, 1}


def test_latin1_obj_reads(tmp_path):
    # a non-UTF-8 byte in a comment and an object name; trimesh decodes such text
    # with charset_normalizer, which must be installed with bumpkit
    text = b"# caf\xe9 cr\xe8me\no caf\xe9\n" + TRIANGLE + b"vt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"
    plain = tmp_path / "latin1.obj"
    plain.write_bytes(text)
    (tmp_path / "m.mtl").write_bytes(b"# mat\xe9riau\nnewmtl rouge\nKd 1 0 0\n")
    with_mtl = tmp_path / "latin1_mtl.obj"
    with_mtl.write_bytes(b"mtllib m.mtl\nusemtl rouge\n" + text)
    for path in (plain, with_mtl):
        (prim,) = load_mesh(path).primitives
        assert prim.n_triangles == 1
        np.testing.assert_array_equal(prim.uvs[prim.triangles[0]], [[0, 0], [1, 0], [0, 1]])
    import charset_normalizer  # noqa: F401  (declared: trimesh needs it for such text)
