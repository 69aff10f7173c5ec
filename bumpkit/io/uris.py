"""The files an asset refers to (glTF buffer and image URIs, OBJ material libraries and
textures): one policy for resolving and reading them.

Assets come from outside (marketplaces, contractors, scans) and are often processed
unattended, so a reference must not make bumpkit read, embed or render a file the
asset's author had no business pointing at:

- ``data:`` URIs are decoded in memory (base64 or percent-encoded); one without the
  comma that ends its header is an error.
- Any other scheme (``http:``, ``file:``, ...) is refused: only relative paths are files.
- A relative path is percent-decoded and resolved against the folder of the file
  that names it. After following symbolic links it must still lie inside that folder;
  an absolute path, a ``..`` escape or a link pointing out is refused unless the
  caller passes ``allow_external=True``.
- Only regular files are opened (never a device such as ``/dev/zero``, a FIFO, a
  socket or a folder), without blocking, so nothing can hang the read.
- Every read is bounded: a buffer reads exactly its declared ``byteLength``, and no
  resource may exceed :data:`MAX_RESOURCE_BYTES`.
"""

from __future__ import annotations

import base64
import binascii
import os
import re
import stat
import urllib.parse
from pathlib import Path

from ..errors import InputError

#: Largest file an asset may refer to (a buffer or an image): 1 GiB.
MAX_RESOURCE_BYTES = 1 << 30

_SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*:")


def is_data_uri(uri: str) -> bool:
    return uri[:5].lower() == "data:"


def decode_data_uri(uri: str, *, what: str, where: str) -> tuple[bytes, str | None]:
    """The bytes and media type (None if not given) of a ``data:`` URI (RFC 2397)."""
    header, comma, payload = uri[5:].partition(",")
    if not comma:
        raise InputError(f"{where}: {what} is a data URI without a comma (no data)")
    params = header.split(";")
    mime = params[0].strip() or None
    try:
        if any(p.strip().lower() == "base64" for p in params[1:]):
            data = base64.b64decode(payload)
        else:
            data = urllib.parse.unquote_to_bytes(payload)
    except (binascii.Error, ValueError) as exc:
        raise InputError(f"{where}: {what} is a corrupt data URI ({exc})") from None
    return data, mime


def resolve_uri(uri: str, folder: str | os.PathLike, *, allow_external: bool = False, what: str,
                where: str) -> Path:
    """The file a relative URI names, checked against the policy (see the module doc).

    Raises InputError for schemes, NUL bytes, and (without ``allow_external``) any
    path that leaves ``folder`` once symbolic links are followed.
    """
    if not isinstance(uri, str) or not uri:
        raise InputError(f"{where}: {what} is an empty URI")
    if _SCHEME.match(uri) and not re.match(r"^[A-Za-z]:[\\/]", uri):
        scheme = uri.split(":", 1)[0]
        raise InputError(f"{where}: {what} {uri[:60]!r} uses the {scheme}: scheme; only data: URIs and "
                         "relative paths are read")
    return resolve_path(urllib.parse.unquote(uri), folder, allow_external=allow_external, what=what, where=where)


def resolve_path(name: str, folder: str | os.PathLike, *, allow_external: bool = False, what: str,
                 where: str) -> Path:
    """A file path as an asset writes it (no URI decoding), resolved and checked like a URI."""
    if "\0" in name:
        raise InputError(f"{where}: {what} contains a NUL byte")
    base = Path(os.path.realpath(folder))
    target = Path(os.path.realpath(base / name))  # an absolute name replaces the base
    if not allow_external and not target.is_relative_to(base):
        raise InputError(f"{where}: {what} {name[:80]!r} is outside the file's folder (it resolves to {target})",
                         option="allow_external", advice="to read it")
    return target


def read_file(target: Path, *, length: int | None = None, limit: int = MAX_RESOURCE_BYTES, what: str,
              where: str) -> bytes:
    """The bytes of a regular file: exactly ``length`` of them if given, else all, at most ``limit``.

    ``target`` is a path :func:`resolve_uri` or :func:`resolve_path` returned (links
    already followed): a symbolic link found there is refused.
    """
    def fail(problem: str):
        raise InputError(f"{where}: {what} ({target}) {problem}")

    if length is not None and length > limit:
        fail(f"declares {length} bytes, more than the {limit}-byte limit")
    try:
        st = os.stat(target)
        if not stat.S_ISREG(st.st_mode):
            fail("is not a regular file")
        # O_NONBLOCK: a FIFO swapped in after the stat cannot block the open; O_NOFOLLOW:
        # ``target`` is a resolved path, so a link found there now was swapped in after the check
        fd = os.open(target, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC | getattr(os, "O_NOCTTY", 0)
                     | getattr(os, "O_NOFOLLOW", 0))
    except FileNotFoundError:
        fail("does not exist")
    except OSError as exc:
        fail(f"cannot be read ({exc.strerror})")
    with os.fdopen(fd, "rb", buffering=0) as fh:
        st = os.fstat(fh.fileno())
        if not stat.S_ISREG(st.st_mode):
            fail("is not a regular file")
        want = st.st_size if length is None else length
        if want > limit:
            fail(f"is {want} bytes, more than the {limit}-byte limit")
        if st.st_size < want:
            fail(f"is truncated ({st.st_size} of {want} bytes)")
        chunks, got = [], 0
        while got < want:  # each read advances or ends the loop
            chunk = fh.read(min(want - got, 1 << 24))
            if not chunk:
                fail(f"is truncated ({got} of {want} bytes)")
            chunks.append(chunk)
            got += len(chunk)
    return b"".join(chunks)


def read_uri(uri: str, folder: str | os.PathLike, *, allow_external: bool = False, length: int | None = None,
             limit: int = MAX_RESOURCE_BYTES, what: str, where: str) -> tuple[bytes, str | None]:
    """The bytes a URI names (a ``data:`` URI or a file under the policy) and its
    media type when a data URI states one.

    Parameters
    ----------
    uri : the URI as written in the asset.
    folder : folder of the file that names it; relative paths resolve against it.
    allow_external : read files outside ``folder`` too (absolute paths, ``..``, links out).
    length : bytes the asset declares (a buffer's byteLength); exactly these are read
        and a shorter resource is an error.
    limit : largest resource read.
    what, where : name of the reference (``"buffers[0].uri"``) and of the asset, for messages.
    """
    if is_data_uri(uri):
        data, mime = decode_data_uri(uri, what=what, where=where)
        if length is not None:
            if len(data) < length:
                raise InputError(f"{where}: {what} holds {len(data)} bytes, fewer than the {length} declared")
            data = data[:length]
        return data, mime
    target = resolve_uri(uri, folder, allow_external=allow_external, what=what, where=where)
    return read_file(target, length=length, limit=limit, what=what, where=where), None


def trimesh_resolver(path: str | os.PathLike, *, allow_external: bool = False):
    """A trimesh resolver that reads an OBJ's material library and textures under this policy.

    As trimesh does, a name that cannot be read as written is also looked up by its
    file name alone in the OBJ's folder (exporters often write absolute paths from
    the artist's machine). trimesh ignores a resolver's exceptions (a missing .mtl is
    no error), so the refusals are kept in ``resolver.refused`` for the caller to raise,
    and the names found nowhere in ``resolver.missing`` as ``(kind, name)`` for the caller
    to warn about: kind is ``"material library"`` for ``resolver[name]`` (how trimesh's OBJ
    reader asks for its ``mtllib``), ``"texture"`` for ``resolver.get(name)`` (how its MTL
    and PLY readers ask for images).
    """
    import trimesh.resolvers

    folder = Path(path).parent
    where = str(path)

    class PolicyResolver(trimesh.resolvers.Resolver):
        def __init__(self):
            self.refused: list[InputError] = []
            self.missing: list[tuple[str, str]] = []
            self.file_name = Path(path).name

        def __getitem__(self, name: str) -> bytes:
            return self.get(name, kind="material library")

        def get(self, name: str, kind: str = "texture") -> bytes:
            name = name.strip()
            first = None
            for candidate in dict.fromkeys((name, os.path.basename(name.replace("\\", "/")))):
                if not candidate:
                    continue
                try:
                    target = resolve_path(candidate, folder, allow_external=allow_external,
                                          what="referenced file", where=where)
                    if not os.path.lexists(target):
                        continue
                    return read_file(target, what=f"referenced file {candidate[:80]!r}", where=where)
                except InputError as exc:
                    first = first or exc
            if first is not None:
                self.refused.append(first)
            else:
                self.missing.append((kind, name))
            raise FileNotFoundError(name)

        def write(self, name, data):
            raise OSError("read-only")

        def namespaced(self, namespace):
            return self

        def keys(self):
            return iter(())

    return PolicyResolver()
