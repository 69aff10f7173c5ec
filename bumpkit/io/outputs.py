"""Safe output writing shared by every command.

Outputs are written to a temporary file beside the target and moved into place
with :func:`os.replace`, so a failure never leaves a partial file, an existing
output is never replaced unless ``force`` is set, and an input is never the
output.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterable, Iterator

from ..errors import OutputError


def check_output(path: str | os.PathLike, *, force: bool = False,
                 inputs: Iterable[str | os.PathLike] = ()) -> Path:
    """Validate that ``path`` may be written; return it as a :class:`Path`.

    Raises :class:`OutputError` when the output is one of ``inputs``, when it
    exists and ``force`` is false, when it is a directory, or when its parent
    directory does not exist.
    """
    out = Path(path)
    for src in inputs:
        src = Path(src)
        try:
            same = out.resolve() == src.resolve() or (out.exists() and os.path.samefile(out, src))
        except OSError:
            same = False
        if same:
            raise OutputError(f"{out}: output would overwrite the input; choose another name with -o")
    if out.is_dir():
        raise OutputError(f"{out}: output is a directory")
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(f"{out}: output directory {parent} does not exist")
    if out.exists() and not force:
        raise OutputError(f"{out}: output exists; use --force to overwrite")
    return out


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, *, force: bool = False,
                  inputs: Iterable[str | os.PathLike] = ()) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; move it into place on success.

    On any exception the temporary file is removed and ``path`` is untouched.
    The temporary name keeps the target's suffix so codecs that pick a format
    from the extension see the right one.
    """
    out = check_output(path, force=force, inputs=inputs)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{out.stem}.", suffix=out.suffix or ".tmp",
                                    dir=out.parent if str(out.parent) else ".")
    os.close(fd)
    tmp = Path(tmp_name)
    # mkstemp creates 0600; give the output the permissions a plain open() would.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield tmp
        if out.exists() and not force:  # appeared while we worked
            raise OutputError(f"{out}: output exists; use --force to overwrite")
        os.replace(tmp, out)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_bytes_atomic(path: str | os.PathLike, data: bytes, *, force: bool = False,
                       inputs: Iterable[str | os.PathLike] = ()) -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_output`)."""
    with atomic_output(path, force=force, inputs=inputs) as tmp:
        tmp.write_bytes(data)
    return Path(path)
