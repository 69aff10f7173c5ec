"""The ``bumpkit`` command line: a thin layer over the library.

Each subcommand lives in its own module in this package and exposes
``register(subparsers)``, which adds its parser(s) and sets ``func`` to a
callable taking the parsed arguments and returning an exit status. The CLI
parses arguments and calls the library; it holds no math.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
import traceback
import warnings

from .. import __version__
from ..errors import BumpkitError
from .argtypes import UsageError
from . import runtime

#: The commands, in the order they appear in ``bumpkit --help``; each is registered by the
#: module of the same name in this package, so a run of one command builds only its own
#: parser (its imports are the only ones it pays for).
COMMANDS = ("demo", "normals", "height", "tangents", "unwrap", "render", "verify", "filter", "bake", "maps",
            "pack", "batch", "review")


_NUMBER = r"(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_NEGATIVE_NUMBERS = re.compile(rf"^-{_NUMBER}(?:,[-+]?{_NUMBER})*$")


#: library keyword -> how the CLI spells its fix (the library's errors name the keyword)
FIXES = {"force": "use --force", "max_pixels": "use --max-pixels {value}",
         "max_triangles": "use --max-triangles {value}", "allow_unwrap": "drop --no-unwrap",
         "unwrap": "run `bumpkit unwrap LOW -o LOW.glb`, or use --unwrap --glb OUT.glb",
         "allow_external": "use --allow-external-uris", "allow_external_inputs": "use --allow-external-inputs",
         "source": "use --source {value}"}


def error_text(exc: BumpkitError) -> str:
    """The error as the CLI says it: the library keyword of its fix replaced by the flag."""
    how = FIXES.get(exc.option or "")
    return exc.hint_for(how.format(value=exc.value) if how else None) if isinstance(exc, BumpkitError) else str(exc)


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Show each option's default, unless its help already says it or there is none."""

    def _get_help_string(self, action):
        text = action.help or ""
        default = action.default
        if "default" in text or default is None or default is False or default is argparse.SUPPRESS:
            return text
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one ``bumpkit: error:`` line."""

    def __init__(self, *args, **kwargs):
        if kwargs.get("formatter_class") in (None, argparse.HelpFormatter,
                                             argparse.ArgumentDefaultsHelpFormatter):
            kwargs["formatter_class"] = _HelpFormatter
        super().__init__(*args, **kwargs)
        # argparse takes "-1,0,0" for an option and refuses `--light -1,0,0`; numbers and
        # comma-separated numbers are values (no bumpkit option looks like one)
        self._negative_number_matcher = _NEGATIVE_NUMBERS

    def error(self, message: str):  # noqa: D401 - argparse API
        # "bumpkit: error: ..." for usage errors too, as for every other error
        self.exit(2, f"{self.prog.split()[0]}: error: {message}\n")


_VERBOSE_HELP = "show a traceback on errors, for bug reports (default: off)"


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A library warning as one ``bumpkit: warning: ...`` line (no source location)."""
    print(f"bumpkit: warning: {_one_line(message)}", file=sys.stderr)


def _command_of(argv: list[str]) -> str | None:
    """The subcommand named in ``argv`` (its first word that is not an option)."""
    for word in argv:
        if not word.startswith("-"):
            return word
    return None


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The full parser, or, when ``argv`` names a known command, one with just that
    command's module registered (its imports are the only ones a run pays for)."""
    parser = _Parser(
        prog="bumpkit",
        description="Tangent-space bump mapping pipeline: normal maps, tangents, glTF, render verification.",
    )
    parser.add_argument("--version", action="version", version=f"bumpkit {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help=_VERBOSE_HELP)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    command = _command_of(argv) if argv is not None else None
    for name in (command,) if command in COMMANDS else COMMANDS:
        importlib.import_module(f"{__name__}.{name}").register(sub)
    for command_parser in sub.choices.values():
        # `bumpkit COMMAND ... -v` as well as `bumpkit -v COMMAND ...`; SUPPRESS keeps the
        # subcommand from resetting a -v given before it
        command_parser.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                                    help=_VERBOSE_HELP)
    return parser


def _one_line(text) -> str:
    return " ".join(str(text).split())


def main(argv: list[str] | None = None) -> int:
    if argv is None:
        argv = sys.argv[1:]
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        with runtime.termination_signals(), runtime.tidy_warnings(), \
                runtime.native_stderr_held(not args.verbose), runtime.command_limits(args):
            warnings.showwarning = _show_warning
            status = args.func(args)
    except UsageError as exc:  # flags that contradict: reported as argparse reports a bad value
        parser.exit(2, f"bumpkit: error: {exc}\n")
    except BumpkitError as exc:
        if args.verbose:
            traceback.print_exc()
        print(f"bumpkit: error: {_one_line(error_text(exc))}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM, SIGHUP: outputs already cleaned up
        message, status = runtime.signal_exit_status(exc)
        print(message, file=sys.stderr)
        return status
    except MemoryError:
        print("bumpkit: error: out of memory", file=sys.stderr)
        return 1
    except Exception as exc:  # a bug or a driver failure: still one line, unless --verbose
        if args.verbose:
            traceback.print_exc()
        where = "OpenGL" if type(exc).__module__.lstrip("_").startswith("moderngl") else "internal error"
        print(f"bumpkit: error: {where}: {type(exc).__name__}: {_one_line(exc)} (run with -v for a traceback)",
              file=sys.stderr)
        return 70  # EX_SOFTWARE
    return int(status or 0)
