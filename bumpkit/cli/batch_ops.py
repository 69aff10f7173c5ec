"""The commands as batch operations: a recipe step's options are checked by the command's own parser.

:class:`CliOperations` is the :class:`bumpkit.batch.graph.Operations` the ``batch`` command
hands to the library. For a step ``op = "normals"`` with options ``{height-range = 16.7}``
and a task ``a.png -> out/a_normal.png`` it builds exactly the arguments a user would type,
``normals a.png -o out/a_normal.png --height-range=16.7`` (:func:`recipe_argv`), and parses them
with the parser :mod:`bumpkit.cli.normals` registers. So a recipe option has the flag's name
(dashes or underscores), its default, its type and range check, and its error, by construction:
there is no second table of options to keep in step. The task then runs the command's own run
function in-process in the worker (no subprocess and no interpreter start-up per file), and its
outputs are byte-for-byte what the single command writes.

A recipe value becomes arguments by one rule, whatever the command (:func:`recipe_argv`):

==================  ===============================  =====================================
recipe value        arguments                        for
==================  ===============================  =====================================
``true``            ``--key``                        a switch (``invert = true``), or an
                                                     option whose value may be left out
                                                     (``normalize = true``: its default)
``false``           nothing                          a switch left off
number, string      ``--key=VALUE``                  an option with a value
list                ``--key=V1 --key=V2 ...``        a repeatable option (``view``)
==================  ===============================  =====================================

Every command taking ``INPUT -o OUTPUT`` works as an operation without change: its parser is
built by the module's own ``register(subparsers)`` (:class:`_OneCommand`), as ``bumpkit`` builds
it, with two differences that keep a recipe exact: a flag must be spelled in full (no argparse
abbreviations) and a usage error is raised as an exception instead of ending the process
(:meth:`_RecipeParser.error`, argparse's documented hook for that). A command module may add
``USES_GL = True`` (its tasks need an OpenGL context: Dask workers with the ``GL`` resource),
``batch_outputs(args) -> list[Path]`` when it writes more than ``-o`` (verify: a report folder;
bake: maps and ``--glb``) and ``BATCH_OUTPUT_OPTIONS`` naming the options that are outputs
(bake's ``glb``: a recipe gives it relative to the output root).
"""

from __future__ import annotations

import contextlib
import importlib
import io
import re
from pathlib import Path
from typing import Any

from ..batch.graph import OptionError, Prepared
from ..errors import BumpkitError
from . import COMMANDS, _Parser, error_text, runtime

#: Commands that are not operations on one input file.
NOT_OPERATIONS = ("demo", "batch")
#: Flags the recipe does not set: the input, -o and --force are the batch's decisions.
RESERVED = {"output": "output", "o": "output", "force": "force", "f": "force", "verbose": "verbose"}
#: What a command prints before each warning (the one-line form :mod:`bumpkit.cli.runtime` gives them).
WARNING_PREFIX = "bumpkit: warning: "


class _Refused(Exception):
    pass


class _RecipeParser(_Parser):
    """A command's parser for recipe arguments: full flag names only; a usage error raises."""

    def __init__(self, *args, **kwargs):
        kwargs["allow_abbrev"] = False  # `blu = 1` must not mean --blur
        super().__init__(*args, **kwargs)
        self.positionals: list[str] = []

    def add_argument(self, *args, **kwargs):
        action = super().add_argument(*args, **kwargs)
        if not action.option_strings:
            self.positionals.append(action.dest)
        return action

    def error(self, message: str):  # argparse's hook for a usage error; it must not return
        raise _Refused(message)

    def flags(self) -> list[str]:
        """The long options the command's usage line shows, without their dashes."""
        return sorted(set(re.findall(r"(?<![\w-])--([A-Za-z0-9][\w-]*)", self.format_usage())))


class _OneCommand:
    """What a command module's ``register(subparsers)`` is given: it keeps the one parser made."""

    def __init__(self):
        self.parser: _RecipeParser | None = None

    def add_parser(self, name: str, **kwargs) -> _RecipeParser:
        kwargs.pop("help", None)
        kwargs.pop("aliases", None)
        kwargs.setdefault("prog", f"bumpkit {name}")
        self.parser = _RecipeParser(**kwargs)
        return self.parser


def command_parser(op: str) -> _RecipeParser:
    """The parser of command ``op``, as its module registers it, for recipe arguments."""
    one = _OneCommand()
    importlib.import_module(f"{__package__}.{op}").register(one)
    if one.parser is None:
        raise BumpkitError(f"bumpkit {op}: registers no parser")
    return one.parser


def _option_key(key: str) -> str:
    return key.replace("-", "_")


def _value_text(key: str, value) -> str:
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        what = "a list inside a list" if isinstance(value, list) else type(value).__name__
        raise OptionError(f"option {key!r}: {what} is not a value; give a string or a number", key)
    return str(value)


def recipe_argv(op: str, source: Path, output: Path, options: dict[str, Any]) -> list[str]:
    """The arguments a user would type for one task: ``[op, source, -o, output, --key=value...]``.

    One rule for every command and value kind (the module docstring's table): ``true`` gives
    the bare flag, ``false`` leaves it out, a number or string gives ``--key=VALUE``, a list
    repeats the flag once per item. A key is the flag's name with dashes or underscores. Keys the
    batch decides (the input, ``output``, ``force``, ``verbose``) and tables raise OptionError.
    """
    argv = [op, str(source), "-o", str(output)]
    for key, value in options.items():
        norm = _option_key(key)
        if norm in RESERVED or key in RESERVED:
            what = {"output": "the step's output pattern", "force": "`bumpkit batch --force`",
                    "verbose": "`bumpkit -v batch`"}[RESERVED.get(norm) or RESERVED[key]]
            raise OptionError(f"option {key!r} is set by {what}, not by an option", key)
        flag = "--" + key.replace("_", "-")
        if value is True:
            argv.append(flag)
        elif value is False:
            continue
        elif isinstance(value, list):
            argv.extend(f"{flag}={_value_text(key, v)}" for v in value)
        elif isinstance(value, dict):
            raise OptionError(f"option {key!r} takes a value, not a table", key)
        else:
            argv.append(f"{flag}={_value_text(key, value)}")
    return argv


def _jsonable(value):
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return str(value)


class CliOperations:
    """Recipe operations backed by the CLI's command modules (picklable: it holds no parsers)."""

    def __init__(self):
        self._parsers: dict[str, _RecipeParser] = {}

    def __getstate__(self):
        return {}

    def __setstate__(self, state):
        self._parsers = {}

    def names(self) -> tuple[str, ...]:
        return tuple(c for c in COMMANDS if c not in NOT_OPERATIONS)

    def parser(self, op: str) -> _RecipeParser:
        if op not in self._parsers:
            self._parsers[op] = command_parser(op)
        return self._parsers[op]

    def output_options(self, op: str) -> tuple[str, ...]:
        """Options naming a further output (relative to the output root in a recipe)."""
        return tuple(getattr(importlib.import_module(f"{__package__}.{op}"), "BATCH_OUTPUT_OPTIONS", ()))

    def prepare(self, op: str, source: Path, output: Path, options: dict[str, Any]) -> Prepared:
        parser = self.parser(op)
        argv = recipe_argv(op, source, output, options)
        try:
            args, unknown = parser.parse_known_args(argv[1:])
        except _Refused as exc:
            raise OptionError(_refusal(str(exc), options), _key_in(str(exc), options)) from None
        if unknown:
            key = _key_in(unknown[0], options)
            if key is not None and _option_key(key) in parser.positionals:
                raise OptionError(f"option {key!r} is set by the step's inputs, not by an option", key)
            known = [f for f in parser.flags() if _option_key(f) not in RESERVED and f != "help"]
            raise OptionError(f"unknown option {key or unknown[0]!r}; '{op}' has: {', '.join(known)}", key)
        for key, value in options.items():
            if isinstance(value, list) and value and not isinstance(getattr(args, _option_key(key), []), list):
                raise OptionError(f"option {key!r} takes one value, not a list", key)
            if value is False:  # left out, but only a switch may be: the bare flag must parse
                try:
                    parser.parse_known_args([*argv[1:], "--" + key.replace("_", "-")])
                except _Refused as exc:
                    raise OptionError(_refusal(str(exc), options), key) from None
        module = importlib.import_module(f"{__package__}.{op}")
        outputs = [Path(p) for p in module.batch_outputs(args)] if hasattr(module, "batch_outputs") else [output]
        effective = {k: _jsonable(v) for k, v in sorted(vars(args).items())
                     if k not in RESERVED.values() and k not in parser.positionals and k not in ("func", "command")}
        return Prepared(argv, effective, outputs, bool(getattr(module, "USES_GL", False)))

    def run(self, argv: list[str]) -> tuple[int, str, list[str]]:
        """Run one command in this process: (exit status, what it printed to stderr, its warnings).

        The warnings are the command's ``bumpkit: warning:`` lines and its Python warnings (each
        one line, as the CLI shows them, once per place in this task), without the prefix; the
        message is the rest of what it printed.
        """
        parser = self.parser(argv[0])
        args = parser.parse_args(argv[1:])
        args.verbose = False
        err = io.StringIO()
        with runtime.tidy_warnings(), runtime.command_limits(args), contextlib.redirect_stderr(err), \
                contextlib.redirect_stdout(err):
            try:
                status = int(args.func(args) or 0)
            except BumpkitError as exc:
                print(f"bumpkit: error: {error_text(exc)}", file=err)  # with the CLI's flag hint
                status = 1
        lines = err.getvalue().strip().splitlines()
        warnings = [line[len(WARNING_PREFIX):] for line in lines if line.startswith(WARNING_PREFIX)]
        message = "\n".join(line for line in lines if not line.startswith(WARNING_PREFIX))
        return status, message, list(dict.fromkeys(warnings))


def _refusal(message: str, options: dict) -> str:
    """argparse's message, or what the recipe rule says when a value kind does not fit the flag."""
    key = _key_in(message, options)
    if key is not None:
        value = options[key]
        if "ignored explicit argument" in message:
            return f"option {key!r} is a switch: {key} = true or false, not {value!r}"
        if isinstance(value, bool) and "expected" in message:
            return f"option {key!r} takes a value, not {str(value).lower()} (true and false are for switches)"
    return message


def _key_in(message: str, options: dict) -> str | None:
    """The recipe option an argparse message is about (``argument --kernel: invalid choice``)."""
    for key in options:
        if re.search(rf"--{re.escape(key.replace('_', '-'))}(?![\w-])", message):
            return key
    return None
