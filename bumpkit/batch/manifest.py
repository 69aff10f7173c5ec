"""The manifest: what each task last made, so a second run redoes only what changed.

A JSON file beside the outputs (``OUTPUT_ROOT/.bumpkit-manifest.json``) maps each task (its
primary output, relative to the output root) to the task's key and its outputs' sizes, times and
SHA-256 hashes. A task's key is the SHA-256 of its operation, its effective options (defaults
included), the bytes of every file it reads and bumpkit's version: any of them changing makes a
new key and the task runs again.

Hashing every input on every run would cost more than the no-change run is allowed, so, as make
and git do, a file whose size and modification time (ns) equal the recorded ones keeps its
recorded hash; anything else is hashed again. An edit that keeps both size and time exactly is
not seen.

Two batches may run at once (two terminals, two farm jobs): the manifest is only the batch
coordinator's, every update takes an exclusive ``fcntl`` lock on ``MANIFEST.lock``, re-reads the
file, merges its own entries into what it finds and publishes with ``os.replace`` -- so no update
is lost and a reader never sees half a file.

The manifest and its lock are the batch's own state in a folder others may write to, so they are
opened as regular files only, without following a link and without blocking (a FIFO, a device
or a link planted under their names), and the manifest is read up to :data:`MAX_MANIFEST_BYTES`.
Anything else -- not a regular file, too large, not JSON, not the manifest's shape -- is ignored
with a warning and rebuilt (every task runs again). An output the manifest names is looked at
only inside the output root, and only as a regular file.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import os
import stat
import tempfile
import warnings
from pathlib import Path

from .. import __version__
from ..io.jsontext import json_text
from ..errors import BumpkitWarning, InputError

FORMAT = 1
#: a manifest of a million tasks is about 300 MB; anything past this is not one of ours
MAX_MANIFEST_BYTES = 1 << 28
_OPEN_FLAGS = os.O_NONBLOCK | os.O_CLOEXEC


def _open_regular(path: Path, flags: int = os.O_RDONLY, *, follow: bool = True, mode: int = 0o666) -> int:
    """A descriptor of ``path`` if it is a regular file, opened without blocking (a FIFO opens at
    once and is refused), and without following a final link unless ``follow``; else OSError."""
    fd = os.open(path, flags | _OPEN_FLAGS | (0 if follow else os.O_NOFOLLOW), mode)
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise OSError(errno.EINVAL, "not a regular file", str(path))
    except BaseException:
        os.close(fd)
        raise
    return fd


def file_record(path: Path, known: dict | None = None, *, follow: bool = True) -> list:
    """``[size, mtime_ns, sha256]`` of the regular file ``path`` (OSError for anything else: a
    device or a FIFO is never read), reusing ``known``'s hash when size and time match."""
    with os.fdopen(_open_regular(path, follow=follow), "rb") as f:
        st = os.fstat(f.fileno())
        if known and known[0] == st.st_size and known[1] == st.st_mtime_ns:
            return [st.st_size, st.st_mtime_ns, known[2]]
        return [st.st_size, st.st_mtime_ns, hashlib.file_digest(f, "sha256").hexdigest()]


def _is_record(value) -> bool:
    return (isinstance(value, list) and len(value) == 3 and all(type(v) is int for v in value[:2])
            and isinstance(value[2], str))


def _is_manifest(data) -> bool:
    """The shape :class:`Manifest` reads: every task entry a dict of known types, every record
    ``[int, int, str]``."""
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        return False
    tasks, files = data.get("tasks", {}), data.get("files", {})
    if not isinstance(tasks, dict) or not isinstance(files, dict):
        return False
    for entry in tasks.values():
        if not isinstance(entry, dict) or not isinstance(entry.get("outputs", {}), dict):
            return False
        if not isinstance(entry.get("key"), (str, type(None))) or not isinstance(entry.get("status", ""), str):
            return False
        if not all(_is_record(r) for r in entry.get("outputs", {}).values()):
            return False
    return all(_is_record(r) for r in files.values())


def output_path(root: Path, rel: str) -> Path | None:
    """The output a manifest names as ``rel``, or None unless it is a relative path that stays
    inside ``root`` once links are followed (a planted entry cannot name ``/dev/zero``)."""
    if not isinstance(rel, str) or "\0" in rel:
        return None
    path = Path(os.path.normpath(Path(root) / rel))
    if not Path(os.path.realpath(path)).is_relative_to(os.path.realpath(root)):
        return None
    return path


def task_key(op: str, options: dict, input_hashes: list[tuple[str, str]]) -> str:
    """The key of one task: operation, effective options, input bytes (by role), bumpkit version."""
    text = json_text({"op": op, "options": options, "inputs": input_hashes, "bumpkit": __version__},
                     where=f"{op} options", sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def outputs_intact(entry: dict, root: Path) -> bool:
    """True when every output the entry records exists with its recorded hash."""
    for rel, record in entry.get("outputs", {}).items():
        path = output_path(Path(root), rel)
        if path is None:
            return False
        try:
            if file_record(path, record, follow=False)[2] != record[2]:
                return False
        except OSError:
            return False
    return True


class Manifest:
    """Load once, update under a lock, merge, replace atomically."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.root = self.path.parent
        self.tasks: dict[str, dict] = {}
        self.files: dict[str, list] = {}  # inputs: rel or absolute path -> [size, mtime_ns, sha256]

    def load(self) -> Manifest:
        data = self._read()
        self.tasks, self.files = data["tasks"], data["files"]
        return self

    def _read(self) -> dict:
        fresh = {"format": FORMAT, "tasks": {}, "files": {}}
        try:
            fd = _open_regular(self.path, follow=False)
        except FileNotFoundError:
            return fresh
        except OSError as exc:
            return self._ignored(fresh, "a symbolic link" if exc.errno == errno.ELOOP else
                                 f"not a regular file ({exc.strerror})")
        with os.fdopen(fd, "rb") as f:
            try:
                raw = f.read(MAX_MANIFEST_BYTES + 1)
            except OSError as exc:
                return self._ignored(fresh, f"cannot be read ({exc.strerror})")
        if len(raw) > MAX_MANIFEST_BYTES:
            return self._ignored(fresh, f"larger than {MAX_MANIFEST_BYTES >> 20} MiB")
        try:
            data = json.loads(raw.decode("utf-8"))
        except (ValueError, RecursionError):
            return self._ignored(fresh, "not JSON")
        if not _is_manifest(data):
            return self._ignored(fresh, "not a bumpkit manifest")
        data.setdefault("tasks", {})
        data.setdefault("files", {})
        return data

    def _ignored(self, fresh: dict, why: str) -> dict:
        # start afresh (every task runs again), never fail on it; said once per manifest object
        if not getattr(self, "_warned", False):
            self._warned = True
            warnings.warn(f"{self.path}: {why}; ignored, the manifest is rebuilt (every task runs again)",
                          BumpkitWarning, stacklevel=4)
        return fresh

    def file_name(self, path: Path) -> str:
        """How a file is named in the manifest: relative to its folder when below it."""
        try:
            return path.relative_to(self.root).as_posix()
        except ValueError:
            return str(path)

    def known(self, path: Path) -> list | None:
        return self.files.get(self.file_name(path))

    def _open_lock(self) -> int:
        """The lock file, a regular file in the manifest's folder: a link, FIFO or device planted
        under its name is removed (with a warning) and a new file made in its place."""
        lock = self.path.with_name(self.path.name + ".lock")
        flags = os.O_WRONLY | os.O_CREAT
        try:
            return _open_regular(lock, flags, follow=False)
        except OSError as exc:
            if exc.errno == errno.EISDIR or os.path.isdir(lock) and not os.path.islink(lock):
                raise InputError(f"{lock}: is a folder, not the batch's lock file; remove it") from None
            if exc.errno not in (errno.ELOOP, errno.EINVAL, errno.ENXIO, errno.EOPNOTSUPP):
                raise
            warnings.warn(f"{lock}: not a regular file; replaced by a new lock file", BumpkitWarning, stacklevel=5)
        with contextlib.suppress(FileNotFoundError):
            os.unlink(lock)
        return _open_regular(lock, flags | os.O_EXCL, follow=False)

    @contextlib.contextmanager
    def _locked(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with os.fdopen(self._open_lock(), "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)

    def claim(self, outputs: dict[str, list[Path]], *, force: bool, describe: dict[str, dict]) -> set[str]:
        """Record, before they run, that these tasks' outputs are this recipe's; return the tasks
        that must not replace their outputs: one exists and no task of the manifest on disk made
        or claimed it (a file the recipe did not make), unless ``force``.

        Done under the lock against the file on disk, so two batches on one recipe see each
        other's claims: a file the other batch is making is not taken for a foreign one.
        """
        refused = set()
        with self._locked():
            data = self._read()
            owned = {rel for entry in data["tasks"].values() for rel in entry.get("outputs", {})}
            for task_id, paths in outputs.items():
                rels = [self.file_name(p) for p in paths]
                if not force and any(os.path.lexists(p) and rel not in owned for p, rel in zip(paths, rels)):
                    refused.add(task_id)
                    continue
                entry = dict(data["tasks"].get(task_id) or {"status": "running", **describe.get(task_id, {})})
                entry["outputs"] = {**{rel: [0, 0, ""] for rel in rels}, **(entry.get("outputs") or {})}
                entry["claimed"] = True
                data["tasks"][task_id] = entry
            self._write(data)
        self.tasks, self.files = data["tasks"], data["files"]
        return refused

    def _write(self, data: dict) -> None:
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent)
        try:
            umask = os.umask(0)
            os.umask(umask)
            os.fchmod(fd, 0o666 & ~umask)  # mkstemp's 0600 would hide it from the farm's other users
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(json_text(data, where=str(self.path), indent=1, sort_keys=True))
                f.write("\n")
            if os.path.isdir(self.path) and not os.path.islink(self.path):
                raise InputError(f"{self.path}: is a folder, not the batch's manifest; remove it")
            os.replace(tmp, self.path)  # replaces a link or FIFO of that name, never what it points to
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise

    def update(self, tasks: dict[str, dict], files: dict[str, list]) -> None:
        """Merge ``tasks`` and ``files`` into the manifest on disk (and into this object)."""
        if not tasks and not files:
            return
        with self._locked():
            data = self._read()
            data["tasks"].update(tasks)
            data["files"].update(files)
            self._write(data)
        self.tasks.update(tasks)
        self.files.update(files)
