"""What every command run shares around its work: signals, warnings, native stderr.

- SIGTERM and SIGHUP end a run as SIGINT does: the exception unwinds through the
  writers, so temporary files are removed and nothing partial is published.
- Python warnings become one ``bumpkit: warning:`` line each; numpy's floating-point
  RuntimeWarnings and Pillow's DecompressionBombWarning are not shown at all (a bad
  value is an error of its own, the pixel limit is bumpkit's).
- Text that C libraries write to file descriptor 2 themselves (libpng's "PNG
  warning", OpenEXR's messages) is held back, so a problem is one ``bumpkit:`` line;
  ``--verbose`` lets it through.
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
import sys
import tempfile
import warnings

from ..io.images import pixel_limit
from ..mesh.scene import triangle_limit


class Terminated(KeyboardInterrupt):
    """The run was ended by SIGTERM or SIGHUP; a KeyboardInterrupt so that every cleanup
    path written for Ctrl-C runs for it too."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _raise_terminated(signum, frame):
    raise Terminated(signum)


@contextlib.contextmanager
def termination_signals():
    """Within the block, SIGTERM and SIGHUP raise :class:`Terminated` (main thread only)."""
    old = {}
    try:
        for sig in (signal.SIGTERM, signal.SIGHUP):
            old[sig] = signal.signal(sig, _raise_terminated)
    except ValueError:  # not the main thread: leave the signals alone
        pass
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def _one_line_warning(message, category, filename, lineno, file=None, line=None):
    text = " ".join(str(message).split())
    print(f"bumpkit: warning: {text}", file=sys.stderr)


@contextlib.contextmanager
def tidy_warnings():
    """Warnings as one line each; floating-point and decompression-bomb ones dropped."""
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        warnings.filterwarnings("ignore", category=RuntimeWarning, module=r"numpy(\.|$)")
        warnings.filterwarnings("ignore", message=r".*(overflow|invalid value|divide by zero|"
                                                  r"underflow) encountered")
        warnings.filterwarnings("ignore", message=r".*decompression bomb")
        warnings.showwarning = _one_line_warning
        yield


@contextlib.contextmanager
def native_stderr_held(enabled: bool = True):
    """Send what C code writes to fd 2 into a scratch file, while ``sys.stderr`` (all
    of bumpkit's own messages) keeps writing to the real stderr.

    Does nothing unless ``sys.stderr`` is the process's fd 2 (under a test's
    in-memory capture there is nothing to separate).
    """
    try:
        real = sys.stderr.fileno() == 2
    except (AttributeError, OSError, ValueError):
        real = False
    if not enabled or not real:
        yield
        return
    sys.stderr.flush()
    saved = os.dup(2)
    scratch = tempfile.TemporaryFile()
    original = sys.stderr
    stream = io.TextIOWrapper(io.FileIO(saved, "w", closefd=False), encoding=original.encoding,
                              errors="backslashreplace", line_buffering=True)
    os.dup2(scratch.fileno(), 2)
    sys.stderr = stream
    try:
        yield
    finally:
        stream.flush()
        sys.stderr = original
        os.dup2(saved, 2)
        os.close(saved)
        scratch.close()


def signal_exit_status(exc: KeyboardInterrupt) -> tuple[str, int]:
    """The message and exit status for an interrupted run (128 + the signal number)."""
    if isinstance(exc, Terminated):
        name = {signal.SIGTERM: "terminated", signal.SIGHUP: "hung up"}.get(exc.signum, "stopped")
        return f"bumpkit: {name}", 128 + int(exc.signum)
    return "bumpkit: interrupted", 130


@contextlib.contextmanager
def command_limits(args):
    """The command's ``--max-pixels`` and ``--max-triangles`` for everything it decodes, draws or flattens.

    The one place a parsed command's limits take effect: ``bumpkit CMD`` and a batch task (a
    recipe's ``max-pixels = N``) both run the command inside it.
    """
    with contextlib.ExitStack() as stack:
        max_pixels = getattr(args, "max_pixels", None)
        if max_pixels is not None:
            stack.enter_context(pixel_limit(max_pixels))
        max_triangles = getattr(args, "max_triangles", None)
        if max_triangles is not None:
            stack.enter_context(triangle_limit(max_triangles))
        yield
