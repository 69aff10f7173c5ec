"""The review page's 3D viewer files, next to the page in ``bumpkit-viewer/`` (:mod:`bumpkit.batch.review`).

Over HTTP the page imports ``viewer.js`` and the vendored three.js modules as files, through
the import map :data:`MODULE_MAP`. Opened as a ``file:`` page, Chromium refuses module
scripts and ``fetch`` of ``file:`` URLs (Firefox refuses the fetch), but both run a classic
``<script src>``. So the same sources also go, as strings, into ``bumpkit-viewer/modules.js``
(:func:`modules_script`), which the page turns into Blob URLs, its import specifiers
rewritten to them (``review.js``); and each GLB of at most :data:`MAX_INLINE_GLB_BYTES` is
written, base64, into ``bumpkit-viewer/glb/<digest>.js`` (:func:`write_glb_scripts`). A
bigger GLB is shown only over HTTP; the page says so. three.js's files are copied unmodified
(their SHA-256 in ``three/VERSION.md``).
"""

from __future__ import annotations

import base64
import hashlib
import os
from importlib import resources
from pathlib import Path

from ..io.jsontext import json_text
from ..io.outputs import write_bytes_atomic
from .thumbnails import real_path

#: the folder next to the page that holds the 3D viewer's files
VIEWER_DIR = "bumpkit-viewer"
#: the viewer's bare module specifiers -> their files under VIEWER_DIR (the import map, and
#: the ``file:`` loader's resolution; a key ending in ``/`` maps a prefix)
MODULE_MAP = {"three": "three/build/three.module.min.js", "three/addons/": "three/examples/jsm/"}
#: the module the page imports, under VIEWER_DIR
ENTRY = "viewer.js"
#: the classic script holding every module's source for a ``file:`` page
MODULES_SCRIPT = "modules.js"
#: largest GLB copied (as base64, 4/3 of its size) into a script for a ``file:`` page
MAX_INLINE_GLB_BYTES = 16 << 20


def _viewer_files() -> list[tuple[str, object]]:
    """(path under VIEWER_DIR, package resource) of every file the viewer ships, ``viewer.js`` first."""
    source = resources.files("bumpkit").joinpath("batch", "viewer")
    found = [(ENTRY, source.joinpath(ENTRY))]
    stack = [("three", source.joinpath("three"))]
    while stack:
        rel, folder = stack.pop()
        for item in sorted(folder.iterdir(), key=lambda i: i.name):
            if item.is_dir():
                stack.append((f"{rel}/{item.name}", item))
            elif not item.name.endswith(".py"):
                found.append((f"{rel}/{item.name}", item))
    return found


def modules_script() -> str:
    """``bumpkit-viewer/modules.js``: every viewer module's source as a string, for a ``file:`` page."""
    sources = {rel: item.read_text(encoding="utf-8") for rel, item in _viewer_files() if rel.endswith(".js")}
    data = json_text({"entry": ENTRY, "imports": MODULE_MAP, "sources": sources}, where=MODULES_SCRIPT)
    return ("// made by bumpkit review: the 3D viewer's modules as text, for a page opened as a file\n"
            f"window.bumpkitModules = {data};\n")


def _write_if_changed(target: Path, data: bytes) -> None:
    if target.is_file() and not target.is_symlink() and target.read_bytes() == data:
        return
    target.parent.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(target, data, force=True)


def copy_viewer(page_dir) -> Path:
    """Copy the 3D viewer (``viewer.js``, the vendored three.js files and :func:`modules_script`)
    to ``page_dir/bumpkit-viewer``.

    Files already there with the same bytes are left alone; these are bumpkit's own files,
    so others are replaced.
    """
    target = Path(page_dir) / VIEWER_DIR
    for rel, item in _viewer_files():
        _write_if_changed(target / rel, item.read_bytes())
    _write_if_changed(target / MODULES_SCRIPT, modules_script().encode("utf-8"))
    return target


def glb_script(glb) -> str | None:
    """The script (a path under the page's folder) that carries ``glb`` for a ``file:`` page,
    or None where it is larger than :data:`MAX_INLINE_GLB_BYTES` or not a file.

    Named by the GLB's real path, so one GLB has one script, replaced when the GLB changes.
    """
    try:
        if os.path.getsize(glb) > MAX_INLINE_GLB_BYTES:
            return None
    except OSError:
        return None
    digest = hashlib.sha256(real_path(glb).encode("utf-8", "surrogateescape")).hexdigest()[:24]
    return f"{VIEWER_DIR}/glb/{digest}.js"


def write_glb_scripts(glbs: dict[str, str], page_dir) -> int:
    """Write ``{glb: script}`` (from :func:`glb_script`) under ``page_dir``; how many were (re)written.

    A script newer than its GLB is left alone. The script sets
    ``window.bumpkitGlb[SCRIPT] = BASE64``.
    """
    written = 0
    for glb, script in glbs.items():
        target = Path(page_dir) / script
        try:
            if target.is_file() and not target.is_symlink() and target.stat().st_mtime_ns >= os.stat(glb).st_mtime_ns:
                continue
            payload = base64.b64encode(Path(glb).read_bytes()).decode("ascii")
        except OSError:
            continue
        key = json_text(script, where=script)
        text = f"(window.bumpkitGlb = window.bumpkitGlb || {{}})[{key}] = \"{payload}\";\n"
        target.parent.mkdir(parents=True, exist_ok=True)
        write_bytes_atomic(target, text.encode("ascii"), force=True)
        written += 1
    return written
