"""A recipe's steps -> tasks: globs expanded, patterns filled, options checked, dependencies found.

Everything that can make a recipe wrong is found here, before anything runs: an unknown
operation or option, a glob that matches nothing, two tasks writing one file, a step that
(through ``@STEP`` references) consumes its own output. Each error names ``RECIPE:LINE``.

A step consumes another step's outputs with ``"@STEP"``: as an input (one task per output of
STEP) or as an option value (the output of STEP's task for the same source, or STEP's only
output). Output patterns and option strings may use these placeholders, taken from the task's
input file:

=============  ==============================================================
``{name}``     file name, ``rock/a_height.png`` -> ``a_height.png``
``{stem}``     name without its suffix -> ``a_height``
``{ext}``      suffix without the dot -> ``png``
``{relpath}``  path below the glob's fixed folder -> ``rock/a_height.png``
``{reldir}``   its folder -> ``rock`` (``.`` at the top)
``{relstem}``  ``{relpath}`` without the suffix -> ``rock/a_height``
=============  ==============================================================

For an ``@STEP`` input the placeholders describe the upstream output, ``{relpath}`` relative
to the output root. A placeholder takes no format spec or conversion (``{stem:>9}``,
``{stem!r}``): the value is the name as it is.

Where a recipe may read and write (a recipe is often run on folders that others fill):

- Every path a task writes, once its placeholders are filled and symbolic links are
  followed, lies inside the output root; anything else (an absolute pattern, a ``..``, a
  link in the output root pointing out) is refused at ``RECIPE:LINE``.
- ``**`` in a glob does not descend into linked folders (a link loop cannot make it endless).
- An input a glob matches (or an option names) that, through a symbolic link, lies outside
  the folder its pattern names is refused unless ``allow_external_inputs=True``
  (``bumpkit batch --allow-external-inputs``), as an asset's URIs are.

The operations themselves (what a step's options mean, what it writes, whether it needs GL)
come from an :class:`Operations` object handed in by the caller: the command line hands in its
own command parsers (:mod:`bumpkit.cli.batch_ops`), so a recipe option has exactly the name,
default and check of the command's flag.
"""

from __future__ import annotations

import glob
import os
import string
from pathlib import PurePath
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from .recipe import Recipe, Step

PLACEHOLDERS = ("name", "stem", "ext", "relpath", "reldir", "relstem")


class OptionError(Exception):
    """Raised by :meth:`Operations.prepare`; ``key`` is the recipe option at fault, if known."""

    def __init__(self, message: str, key: str | None = None):
        super().__init__(message)
        self.key = key


@dataclass
class Prepared:
    """What an operation makes of one task's source, output and options."""

    argv: list[str]          #: the command's arguments, without the ``--force`` decision
    options: dict            #: effective options (defaults filled in), JSON-serialisable
    outputs: list[Path]      #: every file the task writes, the primary output first
    gl: bool                 #: needs an OpenGL context


class Operations(Protocol):
    """The operations a recipe may name (implemented by :class:`bumpkit.cli.batch_ops.CliOperations`)."""

    def names(self) -> Sequence[str]: ...

    def output_options(self, op: str) -> Sequence[str]: ...

    def prepare(self, op: str, source: Path, output: Path, options: dict[str, Any]) -> Prepared: ...

    def run(self, argv: list[str]) -> tuple[int, str, list[str]]:
        """Run a task's ``argv``: (exit status, message, warnings: one clean line each)."""
        ...


@dataclass
class Task:
    """One operation on one input file."""

    id: str                       #: the primary output, relative to the output root (posix)
    step: Step
    source: Path                  #: the input file the task is for (absolute)
    inputs: dict[str, Path]       #: every file read: "source" and each path-valued option
    outputs: list[Path]           #: absolute; the primary output first
    argv: list[str]
    options: dict                 #: effective options, path values relative to the recipe
    gl: bool
    deps: set[str] = field(default_factory=set)   #: ids of the tasks whose outputs it reads
    origin: str = ""              #: stem of the source at the start of its chain (for @STEP options)
    fields: dict = field(default_factory=dict)    #: placeholder values
    origin_path: str = ""         #: that source, relative to the recipe's folder (posix; absolute outside)


@dataclass
class Plan:
    recipe: Recipe
    tasks: dict[str, Task]        #: in an order where every task comes after its dependencies

    def downstream(self, task_id: str) -> set[str]:
        out, todo = set(), [task_id]
        while todo:
            current = todo.pop()
            for t in self.tasks.values():
                if current in t.deps and t.id not in out:
                    out.add(t.id)
                    todo.append(t.id)
        return out


def _fields(path: Path, rel: Path) -> dict:
    relpath = rel.as_posix()
    reldir = rel.parent.as_posix()
    return {"name": path.name, "stem": path.stem, "ext": path.suffix.lstrip("."), "relpath": relpath,
            "reldir": reldir, "relstem": (rel.parent / rel.stem).as_posix()}


def _fill(recipe: Recipe, step: Step, key: str | None, text: str, fields: dict) -> str:
    try:
        parts = list(string.Formatter().parse(text))
    except ValueError as exc:
        raise recipe.error(step.where(key), f"step {step.name!r}: bad pattern {text[:80]!r}: {exc}") from None
    out = []
    for literal, name, spec, conversion in parts:
        out.append(literal)
        if name is None:
            continue
        if name not in PLACEHOLDERS:
            raise recipe.error(step.where(key), f"step {step.name!r}: unknown placeholder {{{name[:40]}}} in "
                                                f"{text[:80]!r}; use {', '.join('{' + p + '}' for p in PLACEHOLDERS)}")
        if spec or conversion:
            raise recipe.error(step.where(key), f"step {step.name!r}: placeholder {{{name}}} in {text[:80]!r} "
                                                "takes no format spec or conversion; write it bare")
        out.append(fields[name])
    return "".join(out)


def _inside_root(recipe: Recipe, step: Step, key: str | None, path: Path, root: Path) -> None:
    """Refuse a path a task would write unless it lies in the output root once links are followed."""
    if not Path(os.path.realpath(path)).is_relative_to(root):
        raise recipe.error(step.where(key), f"step {step.name!r}: {path} is outside the output root {root} "
                                            "(once symbolic links are followed); outputs stay inside it")


def _expand_glob(recipe: Recipe, step: Step, pattern: str, folder: Path, *, allow_external: bool) -> list[Path]:
    """The regular files ``pattern`` matches below ``folder``, sorted.

    pathlib's ``**`` does not descend into linked folders (``glob.glob``'s does, so two links to
    a parent make it exponential); names starting with a dot are left out unless the pattern
    spells them. A match whose real path leaves the folder the pattern names (a link pointing
    out) is refused unless ``allow_external``.
    """
    full = PurePath(folder, pattern)
    anchor = Path(full.anchor)
    try:
        found = list(anchor.glob(str(full.relative_to(anchor)))) if full.anchor != str(full) else []
    except (ValueError, NotImplementedError, OSError) as exc:
        raise recipe.error(step.where("inputs"), f"step {step.name!r}: bad glob {pattern[:80]!r}: {exc}") from None
    base = Path(os.path.normpath(folder / _glob_base(pattern)))
    base_real = Path(os.path.realpath(base))
    literal = {part for part in PurePath(pattern).parts if not glob.has_magic(part)}
    files = []
    for match in found:
        lexical = Path(os.path.normpath(match))
        below = lexical.relative_to(base).parts if lexical.is_relative_to(base) else (lexical.name,)
        if any(part.startswith(".") and part not in literal for part in below) or not lexical.is_file():
            continue
        real = Path(os.path.realpath(lexical))
        if not allow_external and not real.is_relative_to(base_real):
            raise recipe.error(step.where("inputs"),
                               f"step {step.name!r}: {lexical} is a symbolic link to {real}, outside {base}",
                               option="allow_external_inputs", advice="to read it")
        files.append(lexical)
    return sorted(set(files))


def _glob_base(pattern: str) -> str:
    parts = Path(pattern).parts
    fixed = []
    for part in parts[:-1]:
        if glob.has_magic(part):
            break
        fixed.append(part)
    return str(Path(*fixed)) if fixed else "."


def _refs(step: Step) -> list[tuple[str | None, str]]:
    """(option key or None for inputs, referenced step) for each ``@STEP`` in the step."""
    refs = [(None, s[1:]) for s in step.inputs if s.startswith("@")]
    refs += [(k, v[1:]) for k, v in step.options.items() if isinstance(v, str) and v.startswith("@")]
    return refs


def _step_order(recipe: Recipe) -> list[Step]:
    by_name = {s.name: s for s in recipe.steps}
    for step in recipe.steps:
        for key, ref in _refs(step):
            if ref not in by_name:
                raise recipe.error(step.where(key) if key else step.where("inputs"),
                                   f"step {step.name!r}: @{ref} names no step; steps: {', '.join(by_name)}")
    order, state = [], {}

    def visit(step: Step, chain: list[Step]):
        if state.get(step.name) == "done":
            return
        if state.get(step.name) == "open":
            cycle = chain[chain.index(step):] + [step]
            raise recipe.error(step.line, "the steps form a cycle: " + " -> ".join(
                f"{s.name} (line {s.line})" for s in cycle) + "; a step cannot consume its own output")
        state[step.name] = "open"
        for _, ref in _refs(step):
            visit(by_name[ref], chain + [step])
        state[step.name] = "done"
        order.append(step)

    for step in recipe.steps:
        visit(step, [])
    return order


def build_plan(recipe: Recipe, operations: Operations, *, allow_external_inputs: bool = False) -> Plan:
    """Expand every step into tasks and check the whole recipe; raises :class:`RecipeError`.

    ``allow_external_inputs`` lets an input reached through a symbolic link lie outside the
    folder its pattern names (see the module doc).
    """
    allow_external = allow_external_inputs
    known = set(operations.names())
    for step in recipe.steps:
        if step.op not in known:
            raise recipe.error(step.where("op"), f"step {step.name!r}: unknown operation {step.op!r}; "
                                                 f"choose from {', '.join(sorted(known))}")
    folder = recipe.folder.resolve()
    root = Path(recipe.output_root).resolve()
    tasks: dict[str, Task] = {}
    by_step: dict[str, list[Task]] = {}
    owner: dict[Path, Task] = {}
    for step in _step_order(recipe):
        sources: list[tuple[Path, dict, Task | None]] = []
        for pattern in step.inputs:
            if pattern.startswith("@"):
                for up in by_step[pattern[1:]]:
                    out = up.outputs[0]
                    try:
                        rel = out.relative_to(root)
                    except ValueError:
                        rel = Path(out.name)
                    sources.append((out, _fields(out, rel), up))
                continue
            base = Path(os.path.normpath(folder / _glob_base(pattern)))
            files = _expand_glob(recipe, step, pattern, folder, allow_external=allow_external)
            if not files:
                raise recipe.error(step.where("inputs"), f"step {step.name!r}: {pattern!r} matches no file "
                                                         f"(globs are relative to {recipe.folder})")
            for f in files:
                sources.append((f, _fields(f, f.relative_to(base) if f.is_relative_to(base) else Path(f.name)), None))
        by_step[step.name] = []
        for source, fields, up in sources:
            output = root / _fill(recipe, step, "output", step.output, fields)
            output = Path(os.path.normpath(output))
            _inside_root(recipe, step, "output", output, root)
            origin = up.origin if up is not None else source.stem
            origin_path = (up.origin_path if up is not None else source.relative_to(folder).as_posix()
                           if source.is_relative_to(folder) else source.as_posix())
            deps = {up.id} if up is not None else set()
            inputs = {"source": source}
            options: dict[str, Any] = {}
            key_options: dict[str, Any] = {}
            writes = {k.replace("_", "-") for k in operations.output_options(step.op)}
            for key, value in step.options.items():
                if key.replace("_", "-") in writes and isinstance(value, str):
                    # a second output (bake's glb): a pattern relative to the output root, like output
                    text = os.path.normpath(root / _fill(recipe, step, key, value, fields))
                    _inside_root(recipe, step, key, Path(text), root)
                    options[key] = text
                    key_options[key] = (Path(text).relative_to(root).as_posix() if Path(text).is_relative_to(root)
                                        else text)
                elif isinstance(value, str) and value.startswith("@"):
                    ref = _match_ref(recipe, step, key, value[1:], by_step[value[1:]], origin)
                    inputs[key] = ref.outputs[0]
                    deps.add(ref.id)
                    options[key] = str(ref.outputs[0])
                    key_options[key] = f"<input {key}>"
                elif isinstance(value, str):
                    text = _fill(recipe, step, key, value, fields)
                    candidate = Path(os.path.normpath(folder / text))
                    if candidate.is_file():  # a file the task reads: its bytes go into the key
                        real = Path(os.path.realpath(candidate))
                        if not allow_external and not real.is_relative_to(os.path.realpath(candidate.parent)):
                            raise recipe.error(step.where(key), f"step {step.name!r}: option {key}: {candidate} is "
                                                                f"a symbolic link to {real}, outside "
                                                                f"{candidate.parent}",
                                               option="allow_external_inputs", advice="to read it")
                        inputs[key] = candidate
                        options[key] = str(candidate)
                        key_options[key] = f"<input {key}>"
                    else:
                        options[key] = key_options[key] = text
                else:
                    options[key] = key_options[key] = value
            try:
                prepared = operations.prepare(step.op, source, output, options)
            except OptionError as exc:
                raise recipe.error(step.where(exc.key), f"step {step.name!r} ({step.op}): {exc}") from None
            for out in prepared.outputs[1:]:
                _inside_root(recipe, step, "output", out, root)
            effective = dict(prepared.options)
            for key, shown in key_options.items():
                norm = key.replace("-", "_")
                if norm in effective and shown != options[key]:
                    effective[norm] = shown
            try:
                task_id = prepared.outputs[0].relative_to(root).as_posix()
            except ValueError:
                task_id = prepared.outputs[0].as_posix()
            task = Task(task_id, step, source, inputs, list(prepared.outputs), prepared.argv, effective,
                        prepared.gl, deps, origin, fields, origin_path)
            for out in task.outputs:
                other = owner.get(out)
                if other is not None:
                    raise recipe.error(step.where("output"),
                                       f"step {step.name!r}: {out} is also written by step {other.step.name!r} "
                                       f"(line {other.step.line}) for {other.source.name}; outputs must not "
                                       "collide (add {stem} or {reldir} to the pattern)")
                owner[out] = task
            tasks[task.id] = task
            by_step[step.name].append(task)
    # an output that is an input of a source task: a glob matched an earlier run's outputs
    # (then the task is not a task of this recipe) or the recipe would overwrite an input
    for task in list(tasks.values()):
        for key, path in task.inputs.items():
            if path in owner and owner[path].id not in task.deps:
                if key == "source" and not task.deps:
                    _drop(tasks, by_step, task.id)
                    break
                raise recipe.error(task.step.where(key if key != "source" else "inputs"),
                                   f"step {task.step.name!r}: reads {path}, which step "
                                   f"{owner[path].step.name!r} writes; name it as @{owner[path].step.name}")
    for step in recipe.steps:
        if not by_step[step.name]:
            raise recipe.error(step.where("inputs"), f"step {step.name!r}: its inputs match only files that "
                                                     "the recipe itself writes")
    return Plan(recipe, tasks)


def _drop(tasks, by_step, task_id):
    task = tasks.pop(task_id, None)
    if task is None:
        return
    by_step[task.step.name] = [t for t in by_step[task.step.name] if t.id != task_id]
    for other in [t for t in tasks.values() if task_id in t.deps]:
        _drop(tasks, by_step, other.id)


def _match_ref(recipe: Recipe, step: Step, key: str, ref: str, candidates: list[Task], origin: str) -> Task:
    if len(candidates) == 1:
        return candidates[0]
    same = [t for t in candidates if t.origin == origin]
    if len(same) == 1:
        return same[0]
    raise recipe.error(step.where(key), f"step {step.name!r}: option {key} = '@{ref}': step {ref!r} has "
                                        f"{len(candidates)} outputs and {len(same)} come from a source named "
                                        f"{origin!r}; the reference must pick exactly one")
