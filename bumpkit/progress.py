"""Progress: the callable a long library function reports into, and the display that shows it.

Layer: the bottom one, beside :mod:`bumpkit.errors`; it imports nothing of bumpkit's, so any
module may use it. ``rich`` (the terminal display) is imported only when a live display starts.

The library side is one convention, no classes: a long function takes ``progress=None`` and
calls :func:`report` (or ``progress(done, total)`` itself) as its units of work finish::

    def verify_mesh(..., progress=None):
        for i, view in enumerate(views):
            ...
            report(progress, i + 1, len(views))

``progress(done, total, **counts)`` may also carry ``skipped``, ``failed`` and ``running``
counts (a batch reports those). The caller decides what to show: the CLI passes a
:class:`ProgressDisplay`, a test passes a list's ``append``-like function, a program embedding
bumpkit passes its own callback. Nothing here speaks of command-line flags.
"""

from __future__ import annotations

import sys
import time
from typing import Callable, Protocol, TextIO

__all__ = ["ProgressFn", "ProgressDisplay", "report", "format_eta"]


class ProgressFn(Protocol):
    def __call__(self, done: int, total: int | None = None, *, skipped: int = 0, failed: int = 0,
                 running: int = 0) -> None: ...


def report(progress: Callable | None, done: int, total: int | None = None, **counts: int) -> None:
    """Call ``progress(done, total, **counts)`` unless it is None (the library's one-liner)."""
    if progress is not None:
        progress(done, total, **counts)


def format_eta(seconds: float | None) -> str:
    """``H:MM:SS`` (``M:SS`` under an hour), or ``?`` while unknown."""
    if seconds is None or seconds != seconds or seconds < 0 or seconds == float("inf"):
        return "?"
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


class ProgressDisplay:
    """Live progress on ``stream`` (stderr): a rich bar on a terminal, plain lines otherwise.

    Use it as a context manager and pass it as a library function's ``progress``. ``done``
    counts finished units (executed, skipped or failed); ``skipped`` and ``failed`` say how many
    of those were skipped or failed, ``running`` how many are under way. The ETA is estimated
    from the units that really ran (skipped ones take no time and would make it optimistic).

    Parameters
    ----------
    label : str
        What is progressing, e.g. ``"verify spot.glb"`` or ``"batch recipe.toml"``.
    total : int, optional
        Units of work, if known up front (a later call may give it).
    stream : text stream, optional
        Default ``sys.stderr``.
    live : bool, optional
        Force the terminal display on or off; default: on when ``stream`` is a terminal.
    interval : float
        Plain mode prints at most one line per ``interval`` seconds (and always the last one).
    clock : callable
        Seconds, monotonic (tests inject one).
    """

    def __init__(self, label: str, total: int | None = None, *, stream: TextIO | None = None,
                 live: bool | None = None, interval: float = 2.0,
                 clock: Callable[[], float] = time.monotonic):
        self.label = label
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.live = bool(isatty and isatty()) if live is None else live
        self.interval = interval
        self.clock = clock
        self.done = self.skipped = self.failed = self.running = 0
        self._start = clock()
        self._last_line = None  # clock time of the last plain line
        self._last_text = None
        self._rich = None
        self._task = None

    # -- context manager -------------------------------------------------------------------
    def __enter__(self) -> "ProgressDisplay":
        self._start = self.clock()
        if self.live:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            console = Console(file=self.stream, force_terminal=True)
            self._rich = Progress(TextColumn("{task.description}"), BarColumn(),
                                  TextColumn("{task.completed}/{task.fields[shown_total]}"),
                                  TextColumn("{task.fields[counts]}"), TimeElapsedColumn(),
                                  TextColumn("ETA {task.fields[eta]}"),
                                  console=console, transient=False, refresh_per_second=8)
            self._rich.start()
            self._task = self._rich.add_task(self.label, total=self.total, shown_total="?",
                                             counts="", eta="?")
            self._refresh_rich()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Show the final state (one last plain line, or stop the live bar)."""
        if self._rich is not None:
            self._refresh_rich()
            self._rich.stop()
            self._rich = None
        elif self._last_text != self.line():
            self._print_line()

    # -- the library-facing callable -------------------------------------------------------
    def __call__(self, done: int, total: int | None = None, *, skipped: int | None = None,
                 failed: int | None = None, running: int | None = None) -> None:
        self.update(done, total, skipped=skipped, failed=failed, running=running)

    def update(self, done: int, total: int | None = None, *, skipped: int | None = None,
               failed: int | None = None, running: int | None = None) -> None:
        self.done = int(done)
        if total is not None:
            self.total = int(total)
        if skipped is not None:
            self.skipped = int(skipped)
        if failed is not None:
            self.failed = int(failed)
        if running is not None:
            self.running = int(running)
        if self._rich is not None:
            self._refresh_rich()
            return
        now = self.clock()
        finished = self.total is not None and self.done >= self.total
        if (self._last_line is None or now - self._last_line >= self.interval) and not finished:
            self._print_line()

    # -- what is shown ---------------------------------------------------------------------
    def eta(self) -> float | None:
        """Seconds left, from the rate of the units that ran; None while unknown."""
        if self.total is None:
            return None
        ran = self.done - self.skipped
        left = self.total - self.done
        if left <= 0:
            return 0.0
        elapsed = self.clock() - self._start
        if ran <= 0 or elapsed <= 0:
            return None
        return left * elapsed / ran

    def counts(self) -> str:
        parts = [f"done {self.done - self.skipped - self.failed}"]
        if self.skipped:
            parts.append(f"skipped {self.skipped}")
        if self.failed:
            parts.append(f"failed {self.failed}")
        if self.running:
            parts.append(f"running {self.running}")
        return ", ".join(parts)

    def line(self) -> str:
        total = "?" if self.total is None else str(self.total)
        return f"bumpkit: {self.label}: {self.done}/{total} ({self.counts()}), ETA {format_eta(self.eta())}"

    def _print_line(self) -> None:
        text = self.line()
        print(text, file=self.stream, flush=True)
        self._last_line = self.clock()
        self._last_text = text

    def _refresh_rich(self) -> None:
        self._rich.update(self._task, completed=self.done, total=self.total,
                          shown_total="?" if self.total is None else self.total,
                          counts=f"({self.counts()})", eta=format_eta(self.eta()))
