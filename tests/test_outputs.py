"""Atomic output writing: no partial files, no silent overwrite, input never the output."""

import pytest

from bumpkit.errors import OutputError
from bumpkit.io.outputs import atomic_output, write_bytes_atomic


def test_refuses_existing_without_force(tmp_path):
    out = tmp_path / "a.bin"
    out.write_bytes(b"old")
    with pytest.raises(OutputError, match="--force"):
        write_bytes_atomic(out, b"new")
    assert out.read_bytes() == b"old"
    write_bytes_atomic(out, b"new", force=True)
    assert out.read_bytes() == b"new"


def test_refuses_input_as_output(tmp_path):
    src = tmp_path / "in.png"
    src.write_bytes(b"x")
    with pytest.raises(OutputError, match="input"):
        write_bytes_atomic(src, b"y", force=True, inputs=[src])
    assert src.read_bytes() == b"x"


def test_missing_directory(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        write_bytes_atomic(tmp_path / "nope" / "a.bin", b"x")


def test_failure_leaves_nothing(tmp_path):
    out = tmp_path / "a.bin"
    with pytest.raises(RuntimeError):
        with atomic_output(out) as tmp:
            tmp.write_bytes(b"partial")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_output_gets_ordinary_permissions(tmp_path):
    import os
    umask = os.umask(0o022)
    try:
        out = write_bytes_atomic(tmp_path / "a.bin", b"x")
    finally:
        os.umask(umask)
    assert (out.stat().st_mode & 0o777) == 0o644
