"""GLSL programs stored as package data in ``bumpkit/shaders/<name>.glsl``.

One file holds one program; each stage sits in a block guarded by
``#if defined VERTEX_SHADER`` (``FRAGMENT_SHADER``, ``GEOMETRY_SHADER``,
``TESS_CONTROL_SHADER``, ``TESS_EVALUATION_SHADER``), as moderngl-window lays
its programs out. Each stage is compiled from the same text with
``#version 410 core``, its stage macro and the caller's defines prepended, then
``#line 1 0`` so compiler messages give the line numbers of the ``.glsl`` file.

``#include "lib_name.glsl"`` (on a line of its own) inserts another file of the
package; its lines are numbered as source string 1, 2, ... and compile errors
name the file they come from.
"""

from __future__ import annotations

import re
from importlib import resources

from ..errors import RenderError

GLSL_VERSION = "#version 410 core"

#: stage macro -> moderngl.Context.program keyword
STAGES = {
    "VERTEX_SHADER": "vertex_shader",
    "TESS_CONTROL_SHADER": "tess_control_shader",
    "TESS_EVALUATION_SHADER": "tess_evaluation_shader",
    "GEOMETRY_SHADER": "geometry_shader",
    "FRAGMENT_SHADER": "fragment_shader",
}

_INCLUDE = re.compile(r'^[ \t]*#[ \t]*include[ \t]+"([A-Za-z0-9_./-]+)"[ \t]*$', re.M)
_NAME = re.compile(r"^[A-Za-z0-9_]+$")
# Mesa writes "0:12(3): error: ...", other drivers "ERROR: 0:12: ..."
_LOCATION = re.compile(r"\b(\d+):(\d+)")


def read_shader_source(name: str) -> str:
    """Text of ``bumpkit/shaders/<name>`` (``name`` with or without ``.glsl``)."""
    filename = name if name.endswith(".glsl") else f"{name}.glsl"
    if not _NAME.match(filename[:-5]):
        raise RenderError(f"invalid shader name {name!r}")
    path = resources.files("bumpkit").joinpath("shaders", filename)
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise RenderError(f"no shader program bumpkit/shaders/{filename}") from None


def _expand_includes(text: str, files: list[str], depth: int = 0) -> str:
    """Inline ``#include`` lines, adding ``#line`` so each file keeps its own numbering."""
    if depth > 8:
        raise RenderError(f"shader includes nested too deeply ({' -> '.join(files)})")
    own_index = len(files) - 1
    out = []
    last = 0
    for match in _INCLUDE.finditer(text):
        out.append(text[last:match.start()])
        included = match.group(1)
        files.append(included)
        body = _expand_includes(read_shader_source(included), files, depth + 1)
        next_line = text.count("\n", 0, match.end()) + 2
        out.append(f"#line 1 {files.index(included)}\n{body}\n#line {next_line} {own_index}")
        last = match.end()
    out.append(text[last:])
    return "".join(out)


def _format_defines(defines: dict | None) -> str:
    lines = []
    for key, value in (defines or {}).items():
        if not _NAME.match(str(key)):
            raise RenderError(f"invalid shader define name {key!r}")
        if value is True or value is None:
            lines.append(f"#define {key}")
        elif value is False:
            continue
        else:
            lines.append(f"#define {key} {value}")
    return "\n".join(lines)


def stage_sources(name: str, defines: dict | None = None) -> dict[str, str]:
    """Full source text per stage keyword (``vertex_shader`` ...) for program ``name``."""
    files = [name if name.endswith(".glsl") else f"{name}.glsl"]
    text = _expand_includes(read_shader_source(name), files)
    header_defines = _format_defines(defines)
    sources = {}
    for macro, keyword in STAGES.items():
        if re.search(rf"\b{macro}\b", text):
            header = f"{GLSL_VERSION}\n#define {macro}\n{header_defines}\n#line 1 0\n"
            sources[keyword] = header + text
    if "vertex_shader" not in sources:
        raise RenderError(f"shader program {files[0]} has no VERTEX_SHADER block")
    return sources


def _name_files(log: str, files: list[str]) -> str:
    def repl(match):
        index, line = int(match.group(1)), match.group(2)
        if index < len(files):
            return f"{files[index]}:{line}"
        return match.group(0)

    return _LOCATION.sub(repl, log)


def load_program(ctx, name: str, defines: dict | None = None):
    """Compile and link ``bumpkit/shaders/<name>.glsl`` into a program (cached per context).

    Parameters
    ----------
    ctx : moderngl.Context
    name : str
        Program file name without ``.glsl``.
    defines : dict, optional
        ``{MACRO: value}`` prepended as ``#define MACRO value``; ``True``/``None``
        gives a bare ``#define MACRO``, ``False`` leaves it out.

    Returns
    -------
    moderngl.Program
        Cached on ``ctx`` by (name, defines): callers must not release it.

    Raises
    ------
    RenderError
        Unknown program or compile/link failure; the message names the stage and
        the ``.glsl`` file and line of each compiler message.
    """
    key = (name, tuple(sorted((str(k), str(v)) for k, v in (defines or {}).items())))
    cache = None
    if isinstance(getattr(ctx, "extra", None), dict):
        cache = ctx.extra.setdefault("programs", {})
        if key in cache:
            return cache[key]
    files = [name if name.endswith(".glsl") else f"{name}.glsl"]
    _expand_includes(read_shader_source(name), files)  # file list for error messages
    sources = stage_sources(name, defines)
    try:
        program = ctx.program(**sources)
    except Exception as exc:  # moderngl.Error carries the driver's log
        log = _name_files(str(exc), files).strip()
        raise RenderError(f"shader program {files[0]} failed to build: {log}") from None
    if cache is not None:
        cache[key] = program
    return program
