"""The commands as batch operations: a recipe step's options are checked by the command's own parser.

:class:`CliOperations` is the :class:`bumpkit.batch.graph.Operations` the ``batch`` command
hands to the library. For a step ``op = "normals"`` with options ``{height-range = 16.7}``
and a task ``a.png -> out/a_normal.png`` it builds exactly the arguments a user would type,
``normals a.png -o out/a_normal.png --height-range=16.7``, and parses them with the parser
:mod:`bumpkit.cli.normals` registers. So a recipe option has the flag's name (dashes or
underscores), its default, its type and range check, and its error, by construction: there is
no second table of options to keep in step. The task then runs the command's own run function
in-process in the worker (no subprocess and no interpreter start-up per file), and its outputs
are byte-for-byte what the single command writes.

Every command taking ``INPUT -o OUTPUT`` works as an operation without change. A command
module may add ``USES_GL = True`` (its tasks need an OpenGL context: Dask workers with the
``GL`` resource), ``batch_outputs(args) -> list[Path]`` when it writes more than ``-o``
(verify: a report folder; bake: maps and ``--glb``) and ``BATCH_OUTPUT_OPTIONS`` naming the
options that are outputs (bake's ``glb``: a recipe gives it relative to the output root).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
from pathlib import Path
from typing import Any

from ..batch.graph import OptionError, Prepared
from ..errors import BumpkitError
from . import COMMANDS, _Parser, build_parser, error_text

#: Commands that are not operations on one input file.
NOT_OPERATIONS = ("demo", "batch")
#: Flags the recipe does not set: the input, -o and --force are the batch's decisions.
RESERVED = {"output": "output", "o": "output", "force": "force", "f": "force", "verbose": "verbose"}


class _Refused(Exception):
    pass


def _raise_error(self, message):
    raise _Refused(message)


def _command_parser(op: str) -> argparse.ArgumentParser:
    parser = build_parser([op])
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    command = sub.choices[op]
    for p in (command, *[a for a in sub.choices.values()]):
        p.error = _raise_error.__get__(p)
    assert isinstance(command, _Parser)
    return command


def _positionals(parser) -> set[str]:
    return {a.dest for a in parser._actions if not a.option_strings}


def _flag(parser, key: str):
    """The parser action for a recipe key (``height-range`` or ``height_range``), or None."""
    wanted = "--" + key.replace("_", "-")
    for action in parser._actions:
        if wanted in action.option_strings:
            return action
    return None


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
        self._parsers: dict[str, argparse.ArgumentParser] = {}

    def __getstate__(self):
        return {}

    def __setstate__(self, state):
        self._parsers = {}

    def names(self) -> tuple[str, ...]:
        return tuple(c for c in COMMANDS if c not in NOT_OPERATIONS)

    def parser(self, op: str) -> argparse.ArgumentParser:
        if op not in self._parsers:
            self._parsers[op] = _command_parser(op)
        return self._parsers[op]

    def output_options(self, op: str) -> tuple[str, ...]:
        """Options naming a further output (relative to the output root in a recipe)."""
        return tuple(getattr(importlib.import_module(f"{__package__}.{op}"), "BATCH_OUTPUT_OPTIONS", ()))

    def prepare(self, op: str, source: Path, output: Path, options: dict[str, Any]) -> Prepared:
        parser = self.parser(op)
        positional = _positionals(parser)
        argv = [op, str(source), "-o", str(output)]
        for key, value in options.items():
            norm = key.replace("-", "_")
            if norm in RESERVED or key in RESERVED or norm in positional:
                what = {"output": "the step's output pattern", "force": "`bumpkit batch --force`",
                        "verbose": "`bumpkit -v batch`"}.get(RESERVED.get(norm, ""), "the step's inputs")
                raise OptionError(f"option {key!r} is set by {what}, not by an option", key)
            action = _flag(parser, key)
            if action is None:
                known = sorted(a.option_strings[-1].lstrip("-") for a in parser._actions
                               if a.option_strings and a.dest not in RESERVED and a.dest != "help")
                raise OptionError(f"unknown option {key!r}; '{op}' has: {', '.join(known)}", key)
            flag = action.option_strings[-1]
            if action.nargs == 0:  # store_true / store_false
                if not isinstance(value, bool):
                    raise OptionError(f"option {key!r} is a switch: true or false, not {value!r}", key)
                if value != bool(action.default):
                    argv.append(flag)
            elif isinstance(value, list):
                if not isinstance(action, argparse._AppendAction):
                    raise OptionError(f"option {key!r} takes one value, not a list", key)
                argv.extend(f"{flag}={v}" for v in value)
            elif isinstance(value, (dict,)):
                raise OptionError(f"option {key!r} takes a value, not a table", key)
            else:
                argv.append(f"{flag}={_text(value)}")
        try:
            args = parser.parse_args(argv[1:])
        except _Refused as exc:
            raise OptionError(str(exc), _key_in(str(exc), options)) from None
        module = importlib.import_module(f"{__package__}.{op}")
        outputs = [Path(p) for p in module.batch_outputs(args)] if hasattr(module, "batch_outputs") else [output]
        effective = {k: _jsonable(v) for k, v in sorted(vars(args).items())
                     if k not in RESERVED.values() and k not in positional and k not in ("func", "command")}
        return Prepared(argv, effective, outputs, bool(getattr(module, "USES_GL", False)))

    def run(self, argv: list[str]) -> tuple[int, str]:
        """Run one command in this process; (exit status, what it printed to stderr)."""
        parser = self.parser(argv[0])
        args = parser.parse_args(argv[1:])
        args.verbose = False
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(err):
            try:
                status = int(args.func(args) or 0)
            except BumpkitError as exc:
                print(f"bumpkit: error: {error_text(exc)}", file=err)  # with the CLI's flag hint
                status = 1
        return status, err.getvalue().strip()


def _text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def _key_in(message: str, options: dict) -> str | None:
    """The recipe option an argparse message is about (``argument --kernel: invalid choice``)."""
    for key in options:
        if f"--{key.replace('_', '-')}" in message:
            return key
    return None
