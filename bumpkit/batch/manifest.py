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
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import tempfile
from pathlib import Path

from .. import __version__

FORMAT = 1


def file_hash(path: Path) -> str:
    with open(path, "rb") as f:
        return hashlib.file_digest(f, "sha256").hexdigest()


def file_record(path: Path, known: dict | None = None) -> list:
    """``[size, mtime_ns, sha256]`` of ``path``, reusing ``known``'s hash when size and time match."""
    st = os.stat(path)
    if known and known[0] == st.st_size and known[1] == st.st_mtime_ns:
        return [st.st_size, st.st_mtime_ns, known[2]]
    return [st.st_size, st.st_mtime_ns, file_hash(path)]


def task_key(op: str, options: dict, input_hashes: list[tuple[str, str]]) -> str:
    """The key of one task: operation, effective options, input bytes (by role), bumpkit version."""
    text = json.dumps({"op": op, "options": options, "inputs": input_hashes, "bumpkit": __version__},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def outputs_intact(entry: dict, root: Path) -> bool:
    """True when every output the entry records exists with its recorded hash."""
    for rel, record in entry.get("outputs", {}).items():
        path = root / rel
        try:
            if file_record(path, record)[2] != record[2]:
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
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return {"format": FORMAT, "tasks": {}, "files": {}}
        except (OSError, ValueError, RecursionError):
            # unreadable: start afresh (every task runs again), never fail on it
            return {"format": FORMAT, "tasks": {}, "files": {}}
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            return {"format": FORMAT, "tasks": {}, "files": {}}
        data.setdefault("tasks", {})
        data.setdefault("files", {})
        return data

    def file_name(self, path: Path) -> str:
        """How a file is named in the manifest: relative to its folder when below it."""
        try:
            return path.relative_to(self.root).as_posix()
        except ValueError:
            return str(path)

    def known(self, path: Path) -> list | None:
        return self.files.get(self.file_name(path))

    @contextlib.contextmanager
    def _locked(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path.with_name(self.path.name + ".lock"), "a") as lock:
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
                json.dump(data, f, indent=1, sort_keys=True)
                f.write("\n")
            os.replace(tmp, self.path)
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
