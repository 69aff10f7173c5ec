"""Hostile OBJ files: every parse terminates, one grammar whatever the file's size."""

import subprocess
import sys
import textwrap
from pathlib import Path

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


# ------------------------------------------------- one grammar, whatever the size

CORPUS = Path(__file__).resolve().parent / "corpus" / "obj"
CORPUS_FILES = sorted(p.name for p in CORPUS.glob("*.obj"))

#: Files the compiled reader leaves to trimesh (it reads them whatever their size):
#: materials, lines and points (after checking every face), and what its grammar
#: does not cover.
LEFT_TO_TRIMESH = {
    "missing_vt_with_material.obj": None,  # checked first: the bad index is the answer
    "line_and_point.obj": "l and p statements",
    "mixed_formats.obj": "faces with and without UVs",
    "homogeneous.obj": "v x y z w",
    "trailing_slash.obj": "a corner '1/'",
    "two_corners.obj": "a face of two corners",
    "bad_word.obj": "a word where a number belongs",
    "long_number.obj": "a number of 600 digits",
    "control_nul.obj": "a NUL byte",
    "control_soh.obj": "a control byte",
    "control_us.obj": "a control byte",
    "garbage.obj": "not OBJ",
    "point_cloud.obj": "no faces",
}

#: Files where trimesh's own answer is wrong; bumpkit gives the compiled reader's
#: (an error, or a mesh where trimesh finds none).
TRIMESH_IS_WRONG = {
    "zero_index.obj": ("error", "trimesh reads index 0 as -1, the last vertex"),
    "missing_vt.obj": ("error", "trimesh drops UV indices that point at no vt"),
    "missing_vn.obj": ("error", "trimesh drops normal indices that point at no vn"),
    "missing_vt_with_material.obj": ("error", "trimesh drops UV indices that point at no vt"),
    "indented_face.obj": ("mesh", "trimesh ignores a face line that starts with blanks"),
    "face_comment.obj": ("mesh", "trimesh reads a comment after a face as an index"),
}


def _outcome(read, path):
    """The primitives a reader gives (validated), 'error: ...' or None (not its job)."""
    from bumpkit.mesh.model import validate_primitive

    try:
        mesh = read(path)
        if mesh is not None:
            for prim in mesh.primitives:
                validate_primitive(prim, where=str(path))
    except InputError as exc:
        return f"error: {exc}"
    return mesh


def test_corpus_lists_are_current():
    assert set(LEFT_TO_TRIMESH) <= set(CORPUS_FILES) and set(TRIMESH_IS_WRONG) <= set(CORPUS_FILES)


@pytest.mark.parametrize("name", CORPUS_FILES)
def test_compiled_reader_and_trimesh_on_the_corpus(name):
    """The differential test: where the compiled reader answers, trimesh gives the
    same corners or the same verdict, except where trimesh is known to be wrong."""
    import warnings

    from bumpkit.io.meshio import _load_trimesh
    from bumpkit.io.obj import read_obj_fast
    from test_meshio import corner_table

    path = CORPUS / name
    fast = _outcome(read_obj_fast, path)
    if name in LEFT_TO_TRIMESH and LEFT_TO_TRIMESH[name] is not None:
        assert fast is None, f"{name}: expected to be left to trimesh ({LEFT_TO_TRIMESH[name]})"
        return
    assert fast is not None, f"{name}: left to trimesh unexpectedly"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        slow = _outcome(lambda p: _load_trimesh(p, "obj"), path)
    if name in TRIMESH_IS_WRONG:
        ours, why = TRIMESH_IS_WRONG[name]
        assert isinstance(fast, str) == (ours == "error") != isinstance(slow, str), why
        return
    if isinstance(fast, str) or isinstance(slow, str):
        assert isinstance(fast, str) and isinstance(slow, str), (fast, slow)
        return
    assert len(fast.primitives) == len(slow.primitives) == 1
    np.testing.assert_array_equal(corner_table(fast.primitives[0]), corner_table(slow.primitives[0]))


@pytest.mark.parametrize("name", CORPUS_FILES)
def test_same_file_same_answer_whatever_its_size(tmp_path, name):
    # the same content padded past 4 MiB with a comment: parsed in several pieces
    data = (CORPUS / name).read_bytes()
    small, big = tmp_path / "small" / name, tmp_path / "big" / name
    for path, body in ((small, data), (big, data + b"\n#" + b"x" * (4 << 20) + b"\n")):
        path.parent.mkdir()
        path.write_bytes(body)
    answers = []
    for path in (small, big):
        try:
            prims = load_mesh(path).primitives
            answers.append([(p.positions.tobytes(), p.triangles.tobytes(),
                             None if p.uvs is None else p.uvs.tobytes(),
                             None if p.normals is None else p.normals.tobytes()) for p in prims])
        except InputError as exc:
            answers.append(str(exc).replace(str(path), "FILE"))
    assert answers[0] == answers[1]


@pytest.mark.parametrize("text,message", [
    (TRIANGLE + b"f 1 2 18446744073709551615\n", "out of range"),
    (TRIANGLE + b"f 1 2 -9223372036854775809\n", "out of range"),
    (TRIANGLE + b"f 0 1 2\n", "face index 0"),
    (TRIANGLE + b"f 1/1 2/1 3/1\n", "out of range"),
    (b"mtllib none.mtl\nusemtl x\n" + TRIANGLE + b"f 1/1 2/1 3/1\n", "out of range"),
    (b"v 1e18446744073709551617 0 0\n" + TRIANGLE + b"f 1 2 3\n", "NaN or Inf positions"),
    (b"v 1e39 0 0\n" + TRIANGLE + b"f 1 2 3\n", "NaN or Inf positions"),
])
def test_hostile_numbers_and_indices_are_one_clear_error(tmp_path, text, message):
    path = tmp_path / "x.obj"
    path.write_bytes(text)
    with pytest.raises(InputError) as info:
        load_mesh(path)
    assert str(path) in str(info.value) and message in str(info.value) and "\n" not in str(info.value)


def test_numbers_read_as_python_reads_them(tmp_path):
    values = ["0e99999", "-0e-99999", "1e-400", "3.4028235e38",
              "0.1000000000000000055511151231257827021181583404541015625",
              "123456789012345678901234567890", "1.00000005960464477539062500001", "7e-46", "+.5", "5.",
              "1.17549435e-38", "2.5"]
    text = "".join(f"v {a} {b} {c}\n" for a, b, c in zip(values[0::3], values[1::3], values[2::3]))
    path = tmp_path / "numbers.obj"
    n = len(values) // 3
    path.write_text(text + "".join(f"f {i + 1} {i + 1} {i + 1}\n" for i in range(n)))
    prim = load_mesh(path).primitives[0]
    expected = np.array([float(v) for v in values], np.float64).astype(np.float32).reshape(-1, 3)
    np.testing.assert_array_equal(prim.positions[prim.triangles[:, 0]], expected)  # face i: vertex i


@pytest.mark.slow
def test_short_fuzz_run():
    """A fixed-seed run of tools/fuzz_obj.py: no hang (the timeout), no exception other
    than InputError, the same result in any number of pieces."""
    script = Path(__file__).resolve().parent.parent / "tools" / "fuzz_obj.py"
    try:
        done = subprocess.run([sys.executable, str(script), "--seed", "20", "--iterations", "300"],
                              capture_output=True, text=True, timeout=180)
    except subprocess.TimeoutExpired:
        pytest.fail("the fuzz run did not finish within 180 s: a parser loop that does not advance")
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "0 failures" in done.stdout
