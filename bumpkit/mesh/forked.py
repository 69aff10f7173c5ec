"""Run a function in a forked child process, so that a signal can end native work that holds the GIL.

A C extension that never releases the GIL (xatlas's binding) keeps Python's signal handlers
from running until it returns: Ctrl-C and SIGTERM are caught but not acted on for as long as
an unwrap takes. :func:`run_forked` runs the call in a child made by ``fork`` (cheap: the
child shares the parent's pages until it writes them) and waits for its pickled answer on a
pipe; the parent's wait is an ordinary blocking read, which a signal interrupts, and whatever
ends the wait (KeyboardInterrupt, SIGTERM's exception) kills the child before going on.
The child takes the default action for SIGINT, SIGTERM and SIGHUP, so a Ctrl-C at the
terminal (sent to the whole process group) ends it at once too. Where ``fork`` is missing the
call runs in this process.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import signal


class ChildFailed(RuntimeError):
    """The child ended without an answer (a crash), or its call raised (message: type and text)."""


def run_forked(fn, *args):
    """``fn(*args)`` computed in a forked child; its result (picklable) returned here."""
    if not hasattr(os, "fork"):
        return fn(*args)
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: answer on the pipe, then leave without running the parent's exit code
        status = 0
        try:
            os.close(read_end)
            for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
                signal.signal(sig, signal.SIG_DFL)
            try:
                payload = pickle.dumps((True, fn(*args)), protocol=pickle.HIGHEST_PROTOCOL)
            except Exception as exc:  # noqa: BLE001 - reported to the parent, which raises
                payload = pickle.dumps((False, f"{type(exc).__name__}: {exc}"))
            with os.fdopen(write_end, "wb") as fh:
                fh.write(payload)
        except BaseException:  # noqa: BLE001 - nothing may unwind into the parent's code
            status = 1
        finally:
            os._exit(status)
    os.close(write_end)
    done = False
    try:
        with os.fdopen(read_end, "rb") as fh:
            data = fh.read()
        done = True
    finally:
        if not done:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        _, status = os.waitpid(pid, 0)
    if not data:
        raise ChildFailed(f"the child computing {getattr(fn, '__name__', 'it')} ended without an answer "
                          f"(wait status {status})")
    ok, value = pickle.loads(data)
    if not ok:
        raise ChildFailed(value)
    return value
