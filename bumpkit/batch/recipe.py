"""A batch recipe: TOML steps, each an operation over input globs with options and an output pattern.

::

    output_root = "out"              # optional; outputs are relative to it (default: the recipe's folder)

    [[step]]
    name = "normals"                 # optional; default: the operation's name
    op = "normals"                   # a bumpkit command
    inputs = ["textures/*_height.png"]   # globs relative to the recipe's folder, or "@STEP"
    output = "{stem}_normal.png"     # pattern relative to output_root
    [step.options]                   # the command's own option names (dashes or underscores)
    height-range = 16.7

The file is read with :mod:`tomllib`; it reports no positions, so :class:`LineIndex` scans the
source once for the line of each ``[[step]]`` and of each key inside it, and every error names
``RECIPE:LINE``.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError

STEP_KEYS = ("name", "op", "inputs", "output", "options")
#: no ``manifest`` key: the manifest is always ``OUTPUT_ROOT/.bumpkit-manifest.json``, so a recipe
#: cannot point the batch's own state file at a file outside the output root
TOP_KEYS = ("step", "output_root")
MANIFEST_NAME = ".bumpkit-manifest.json"
_STEP_HEADER = re.compile(r"^\s*\[\[\s*step\s*\]\]\s*(#.*)?$")
_TABLE_HEADER = re.compile(r"^\s*\[")
_NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
#: a recipe is a page of TOML; anything this large is not one (checked before it is read)
MAX_RECIPE_BYTES = 1 << 24


class RecipeError(InputError):
    """A recipe that cannot run; the message starts with ``RECIPE:LINE:``."""


@dataclass
class Step:
    """One ``[[step]]`` of a recipe.

    ``options`` keeps the recipe's values (placeholders not yet filled); ``line`` is the line of
    the ``[[step]]`` header and ``option_lines`` the line of each option key.
    """

    name: str
    op: str
    inputs: list[str]
    output: str
    options: dict
    line: int
    option_lines: dict = field(default_factory=dict)
    key_lines: dict = field(default_factory=dict)

    def where(self, key: str | None = None) -> int:
        """The recipe line for this step's ``key`` (an option or a step key), else the header."""
        if key is None:
            return self.line
        return self.option_lines.get(key) or self.key_lines.get(key) or self.line


@dataclass
class Recipe:
    path: Path
    steps: list[Step]
    output_root: Path
    manifest: Path

    @property
    def folder(self) -> Path:
        return self.path.parent

    def error(self, line: int, message: str, **fix) -> RecipeError:
        """``RECIPE:LINE: message``; ``fix`` as :class:`~bumpkit.errors.BumpkitError` takes it."""
        return RecipeError(f"{self.path}:{line}: {message}", **fix)


class LineIndex:
    """Lines of the ``[[step]]`` headers and of the keys inside each step, from the TOML source."""

    def __init__(self, text: str):
        self.lines = text.splitlines()
        self.steps = [i + 1 for i, line in enumerate(self.lines) if _STEP_HEADER.match(line)]

    def span(self, index: int) -> range:
        """Line numbers (1-based) that belong to step ``index``: up to the next top-level table."""
        start = self.steps[index]
        end = len(self.lines) + 1
        for n in range(start + 1, len(self.lines) + 1):
            line = self.lines[n - 1]
            if _STEP_HEADER.match(line) or (_TABLE_HEADER.match(line) and not re.match(r"^\s*\[\s*step\.", line)):
                end = n
                break
        return range(start, end)

    def key_line(self, index: int, key: str, *, after: int | None = None) -> int | None:
        """First line in step ``index`` (past line ``after``) where ``key`` is assigned (bare or
        quoted, also in an inline table)."""
        pattern = re.compile(rf"(^|[{{,\s])[\"']?{re.escape(key)}[\"']?\s*=")
        for n in self.span(index):
            if after is not None and n <= after:
                continue
            if pattern.search(self.lines[n - 1].split("#", 1)[0]):
                return n
        return None

    def top_key_line(self, key: str) -> int:
        first = self.steps[0] if self.steps else len(self.lines) + 1
        for n in range(1, first):
            if re.match(rf"^\s*{re.escape(key)}\s*=", self.lines[n - 1]):
                return n
        return 1


def _error_line(exc: tomllib.TOMLDecodeError) -> int:
    match = re.search(r"line (\d+)", str(exc))
    return int(match.group(1)) if match else 1


def load_recipe(path: str | Path, *, output_root: str | Path | None = None) -> Recipe:
    """Read and check a recipe's structure (operations and options are checked by the graph).

    Parameters
    ----------
    path : the ``.toml`` file
    output_root : optional
        Overrides the recipe's ``output_root`` (relative to the current directory, not the recipe).

    Raises
    ------
    RecipeError
        Naming ``RECIPE:LINE`` for TOML syntax, unknown keys, missing or mistyped fields,
        duplicate step names.
    """
    path = Path(path)
    try:
        if path.is_file() and path.stat().st_size > MAX_RECIPE_BYTES:
            raise RecipeError(f"{path}: {path.stat().st_size} bytes, over the {MAX_RECIPE_BYTES >> 20} MiB "
                              "limit of a recipe")
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RecipeError(f"{path}: cannot read the recipe: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RecipeError(f"{path}:{_error_line(exc)}: not valid TOML: {exc}") from None
    except RecursionError:
        raise RecipeError(f"{path}: not valid TOML: nested too deeply") from None
    index = LineIndex(text)
    recipe = Recipe(path, [], path.parent, path.parent)

    for key in data:
        if key not in TOP_KEYS:
            raise recipe.error(index.top_key_line(key),
                               f"unknown recipe key {key!r}; expected {', '.join(TOP_KEYS)}")
    raw_steps = data.get("step")
    if not isinstance(raw_steps, list) or not raw_steps:
        raise recipe.error(1, "no steps: add a [[step]] table with op, inputs and output")
    if len(index.steps) != len(raw_steps):  # e.g. step = [...] written inline: no header lines
        index.steps = (index.steps + [1] * len(raw_steps))[: len(raw_steps)]

    root = data.get("output_root", ".")
    if not isinstance(root, str):
        raise recipe.error(index.top_key_line("output_root"), "output_root must be a string (a folder)")
    recipe.output_root = Path(output_root) if output_root is not None else (path.parent / root)
    recipe.manifest = recipe.output_root / MANIFEST_NAME

    names: dict[str, int] = {}
    for i, raw in enumerate(raw_steps):
        line = index.steps[i]
        for key in raw:
            if key not in STEP_KEYS:
                raise recipe.error(index.key_line(i, key) or line,
                                   f"unknown step key {key!r}; expected {', '.join(STEP_KEYS)}")
        def where(key, i=i, line=line):
            return index.key_line(i, key) or line
        op = raw.get("op")
        if not isinstance(op, str) or not op:
            raise recipe.error(where("op"), "step needs op = \"OPERATION\" (a bumpkit command)")
        name = raw.get("name", op)
        if not isinstance(name, str) or not _NAME.match(name):
            raise recipe.error(where("name"), f"step name {name!r}: use letters, digits, '_', '-', '.'")
        if name in names:
            raise recipe.error(where("name") if "name" in raw else line,
                               f"two steps are named {name!r} (line {names[name]}); give them distinct names")
        names[name] = line
        inputs = raw.get("inputs")
        if isinstance(inputs, str):
            inputs = [inputs]
        if not isinstance(inputs, list) or not inputs or not all(isinstance(s, str) and s for s in inputs):
            raise recipe.error(where("inputs"), f"step {name!r}: inputs must be a glob or a list of globs")
        output = raw.get("output")
        if not isinstance(output, str) or not output:
            raise recipe.error(where("output"), f"step {name!r}: output must be a path pattern, "
                                                "e.g. \"{stem}_out.png\"")
        options = raw.get("options", {})
        if not isinstance(options, dict):
            raise recipe.error(where("options"), f"step {name!r}: options must be a table")
        opened = next((n for n in index.span(i) if re.match(r"^\s*\[\s*step\.options\s*\]", index.lines[n - 1])),
                      None) or index.key_line(i, "options")
        step = Step(name, op, list(inputs), output, dict(options), line,
                    option_lines={k: index.key_line(i, k, after=opened and opened - 1) for k in options},
                    key_lines={k: index.key_line(i, k) for k in raw})
        recipe.steps.append(step)
    return recipe
