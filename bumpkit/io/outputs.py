"""Safe output writing shared by every command.

Outputs are written to a temporary file beside the target and published in one
step, so a failure never leaves a partial file, an existing output is never
replaced unless ``force`` is set, and an input is never the output.

Guarantees, also under concurrency:

- Without ``force`` the publish is exclusive: ``renameat2(RENAME_NOREPLACE)``
  (Linux), or a hard link of the temporary file to the target, both of which fail
  when the target exists. Of two writers racing for the same new path exactly one
  wins; the other gets :class:`OutputError` and its temporary file is removed. An
  existence check alone (then :func:`os.replace`) would let both "succeed".
- Anything at the target counts as existing, a dangling symbolic link included.
- Temporary files are named ``.bumpkit-HOST-PID-RANDOM.NAME`` (HOST a short hash
  of the host name, PID the writer's process id, NAME the target's name, so its
  suffix is kept for codecs that look at it). A writer killed outright (SIGKILL,
  power loss) cannot remove its own; the next write to the same folder removes
  those whose owner is a dead process of this host, or that are older than
  :data:`STALE_AGE_S` (any host).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import hashlib
import os
import re
import secrets
import shutil
import socket
import time
from pathlib import Path
from typing import Iterable, Iterator

from ..errors import OutputError

#: A temporary file of ours older than this is stale whoever made it (seconds).
STALE_AGE_S = 24 * 3600

_TMP_PREFIX = ".bumpkit-"
_TMP_NAME = re.compile(r"^\.bumpkit-([0-9a-f]{8})-(\d+)-[0-9a-f]{12}\.")


def _host_tag() -> str:
    return hashlib.sha1(socket.gethostname().encode("utf-8", "replace")).hexdigest()[:8]


_HOST = _host_tag()


def _exists(path: Path) -> bool:
    """True when anything is at ``path``, a dangling symbolic link included."""
    return os.path.lexists(path)


def check_output(path: str | os.PathLike, *, force: bool = False,
                 inputs: Iterable[str | os.PathLike] = ()) -> Path:
    """Validate that ``path`` may be written; return it as a :class:`Path`.

    Raises :class:`OutputError` when the output is one of ``inputs``, when it
    exists (a dangling symbolic link counts) and ``force`` is false, when it is a
    directory, or when its parent directory does not exist or is not writable.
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
    parent = _parent(out)
    if not parent.is_dir():
        raise OutputError(f"{out}: output directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{out}: output directory {parent} is not writable")
    if _exists(out) and not force:
        raise OutputError(f"{out}: output exists", option="force", advice="to overwrite")
    return out


def _parent(out: Path) -> Path:
    return out.parent if str(out.parent) else Path(".")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return True  # exists (another user's) or not a pid we can judge: keep the file
    return True


def remove_stale_temporaries(folder: str | os.PathLike, *, now: float | None = None) -> list[Path]:
    """Remove this module's temporary files in ``folder`` that no writer owns any more.

    A file is stale when its name says this host and a process id that is not
    running, or when it is older than :data:`STALE_AGE_S`. Only names of our own
    pattern are considered; errors (a file removed meanwhile, no permission) are
    ignored. Returns the paths removed.
    """
    now = time.time() if now is None else now
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        if not entry.name.startswith(_TMP_PREFIX):
            continue
        m = _TMP_NAME.match(entry.name)
        if m is None:
            continue
        try:
            st = entry.stat(follow_symlinks=False)
            folder = entry.is_dir(follow_symlinks=False)  # an OutputSet's staging folder
            if not (entry.is_file(follow_symlinks=False) or folder):
                continue
            dead = m.group(1) == _HOST and int(m.group(2)) != os.getpid() \
                and not _pid_alive(int(m.group(2)))
            if dead or now - st.st_mtime > STALE_AGE_S:
                if folder:
                    shutil.rmtree(entry.path)
                else:
                    os.unlink(entry.path)
                removed.append(Path(entry.path))
        except OSError:
            continue
    return removed


_RENAME_NOREPLACE = 1
_AT_FDCWD = -100


def _load_renameat2():
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = (ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint)
    fn.restype = ctypes.c_int
    return fn


_renameat2 = _load_renameat2()
#: errors of writing the temporary file that are the output's problem, not a bug
_WRITE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EROFS}
# errors that mean "this filesystem or kernel cannot do it", not "the target exists"
_UNSUPPORTED = {errno.EINVAL, errno.ENOSYS, errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP,
                errno.EMLINK, errno.EXDEV}


def _publish_exclusive(tmp: Path, out: Path) -> None:
    """Move ``tmp`` to ``out`` atomically, failing with FileExistsError if ``out`` exists."""
    if _renameat2 is not None:
        rc = _renameat2(_AT_FDCWD, os.fsencode(tmp), _AT_FDCWD, os.fsencode(out), _RENAME_NOREPLACE)
        if rc == 0:
            return
        err = ctypes.get_errno()
        if err == errno.EEXIST:
            raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(out))
        if err not in _UNSUPPORTED:
            raise OSError(err, os.strerror(err), str(out))
    try:
        os.link(tmp, out, follow_symlinks=False)  # fails if out exists, whatever it is
    except OSError as exc:
        if exc.errno in _UNSUPPORTED and not isinstance(exc, FileExistsError):
            raise OutputError(f"{out}: the filesystem supports neither an exclusive rename nor hard "
                              "links, so the output cannot be published without replacing",
                              option="force", advice="to replace") from None
        raise
    with contextlib.suppress(FileNotFoundError):
        os.unlink(tmp)


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, *, force: bool = False,
                  inputs: Iterable[str | os.PathLike] = ()) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; publish it there on success.

    On any exception (KeyboardInterrupt included) the temporary file is removed
    and ``path`` is untouched. Without ``force`` the publish fails with
    :class:`OutputError` if ``path`` came into existence meanwhile (see the module
    notes). Stale temporary files of earlier killed writers in the same folder are
    removed first.
    """
    out = check_output(path, force=force, inputs=inputs)
    folder = _parent(out)
    remove_stale_temporaries(folder)
    tmp = folder / _temporary_name(out.name)
    created = False
    try:
        # created inside the try: a signal that lands just after the file exists still removes it
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
        except OSError as exc:
            raise OutputError(f"{out}: cannot create a file in {folder}: {exc.strerror}") from None
        created = True
        os.close(fd)  # 0o666 & ~umask: the permissions a plain open() would give
        yield tmp
        try:
            if force:
                os.replace(tmp, out)
            else:
                _publish_exclusive(tmp, out)
        except FileExistsError:
            raise OutputError(f"{out}: output exists", option="force", advice="to overwrite") from None
        except OSError as exc:
            raise OutputError(f"{out}: cannot write: {exc.strerror}") from None
    except BaseException as exc:
        if created or not isinstance(exc, OutputError):  # our name (a random token): nobody else's file
            with contextlib.suppress(OSError):
                tmp.unlink()
        if isinstance(exc, OSError) and exc.errno in _WRITE_ERRNOS:  # disk full, quota, I/O error
            raise OutputError(f"{out}: cannot write: {exc.strerror or os.strerror(exc.errno)}") from None
        raise


def write_files_atomic(files, *, force: bool = False,
                       inputs: Iterable[str | os.PathLike] = ()) -> list[Path]:
    """Write several files that belong together (a .gltf, its .bin and images) or none.

    ``files`` maps each path to its bytes (or a list of byte chunks). Every target is
    checked (see :func:`check_output`) before anything is written; all are written into
    an :class:`OutputSet` and published together, so a failure leaves no partial set.
    """
    paths = [Path(p) for p in files]
    if len({p.resolve() for p in paths}) != len(paths):
        raise OutputError(f"{paths[0]}: two of the files to write have the same name")
    for path in paths:
        check_output(path, force=force, inputs=inputs)
    with OutputSet(force=force, inputs=inputs) as outputs:
        for path, data in zip(paths, files.values()):
            with open(outputs.stage(path), "wb") as fh:
                fh.writelines([data] if isinstance(data, (bytes, bytearray, memoryview)) else data)
    return paths


def _temporary_name(suffix: str) -> str:
    return f"{_TMP_PREFIX}{_HOST}-{os.getpid()}-{secrets.token_hex(6)}.{suffix}"


def _existing_folder(path: Path) -> Path:
    """The nearest folder above ``path`` that exists."""
    folder = _parent(path)
    while not folder.is_dir():
        if folder == _parent(folder):
            break
        folder = _parent(folder)
    return folder


class OutputSet:
    """Files that belong together (a bake's maps, its GLB and bake.json), published together
    at the end or not at all.

    :meth:`stage` gives the path a writer writes a target to: the target's path inside a staging
    folder (``.bumpkit-HOST-PID-RANDOM.stage``) made in the nearest existing folder above it,
    so the writer's own atomic write (and a .gltf's .bin and images, named after it) lands there.
    Leaving the ``with`` block normally publishes every file in the staging folders: folders
    that do not exist yet are made, then each file is moved to its place exclusively (replacing
    only with ``force``). When one move fails, or the block is left by an exception (Ctrl-C,
    SIGTERM), nothing stays published: files already moved are removed again (a file replaced
    under ``force`` is put back), the folders made are removed, and so are the staging folders.
    A writer killed outright leaves its staging folder, which :func:`remove_stale_temporaries`
    removes as it removes temporary files.
    """

    def __init__(self, *, force: bool = False, inputs: Iterable[str | os.PathLike] = ()):
        self.force = force
        self.inputs = list(inputs)
        self._stages: dict[Path, Path] = {}  # existing folder -> its staging folder

    def __enter__(self) -> "OutputSet":
        return self

    def stage(self, target: str | os.PathLike) -> Path:
        """The path to write ``target`` to (checked as :func:`check_output` checks, where its
        folder exists); its folders inside the staging folder are made."""
        target = Path(target)
        if _parent(target).is_dir():
            check_output(target, force=self.force, inputs=self.inputs)
        else:
            for src in self.inputs:
                if target.resolve() == Path(src).resolve():
                    raise OutputError(f"{target}: output would overwrite the input; choose another name with -o")
        base = _existing_folder(target)
        staging = self._stages.get(base)
        if staging is None:
            remove_stale_temporaries(base)
            staging = base / _temporary_name("stage")
            try:
                staging.mkdir(mode=0o700)
            except OSError as exc:
                raise OutputError(f"{target}: cannot create a folder in {base}: {exc.strerror}") from None
            self._stages[base] = staging
        path = staging / os.path.relpath(target, base)
        path.parent.mkdir(parents=True, exist_ok=True)
        return path

    def __exit__(self, kind, exc, tb) -> None:
        try:
            if exc is None:
                self._publish()
        finally:
            for staging in self._stages.values():
                shutil.rmtree(staging, ignore_errors=True)
        if isinstance(exc, OSError) and exc.errno in _WRITE_ERRNOS:  # disk full, quota, I/O error
            raise OutputError(f"{exc.filename or 'output'}: cannot write: "
                              f"{exc.strerror or os.strerror(exc.errno)}") from None

    def _publish(self) -> None:
        published: list[tuple[Path, Path | None]] = []  # (target, what it replaced, kept aside)
        made: list[Path] = []
        try:
            for base, staging in self._stages.items():
                for staged in sorted(p for p in staging.rglob("*") if p.is_file() and not p.is_symlink()):
                    target = base / staged.relative_to(staging)
                    for folder in reversed(target.relative_to(base).parents[:-1]):
                        if not (base / folder).is_dir():
                            (base / folder).mkdir()
                            made.append(base / folder)
                    published.append((target, self._move(staged, target)))
        except BaseException as exc:
            for target, kept in reversed(published):
                with contextlib.suppress(OSError):
                    if kept is not None:
                        os.replace(kept, target)
                    else:
                        os.unlink(target)
            for folder in reversed(made):
                with contextlib.suppress(OSError):
                    folder.rmdir()
            if isinstance(exc, FileExistsError):
                raise OutputError(f"{exc.filename}: output exists", option="force", advice="to overwrite") from None
            if isinstance(exc, OSError) and not isinstance(exc, OutputError):
                raise OutputError(f"{exc.filename}: cannot write: {exc.strerror}") from None
            raise
        for _, kept in published:
            if kept is not None:
                with contextlib.suppress(OSError):
                    os.unlink(kept)

    def _move(self, staged: Path, target: Path) -> Path | None:
        """Move ``staged`` to ``target``; with ``force``, what was there is kept aside (returned)."""
        if not self.force:
            _publish_exclusive(staged, target)
            return None
        if target.is_dir() and not target.is_symlink():
            raise OutputError(f"{target}: output is a directory")
        kept = None
        if os.path.lexists(target):
            kept = _parent(target) / _temporary_name("old." + target.name)
            try:
                os.link(target, kept, follow_symlinks=False)
            except OSError:
                kept = None  # no hard links here: the replaced file cannot be put back
        os.replace(staged, target)
        return kept


def write_bytes_atomic(path: str | os.PathLike, data: bytes, *, force: bool = False,
                       inputs: Iterable[str | os.PathLike] = ()) -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_output`)."""
    with atomic_output(path, force=force, inputs=inputs) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
    return Path(path)
