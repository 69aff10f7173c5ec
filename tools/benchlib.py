"""Timing helpers shared by the benchmark scripts in tools/."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path


def best_of(fn, repeat: int) -> float:
    """Fastest of ``repeat`` calls of ``fn``, in seconds."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


@dataclass
class ChildRun:
    wall: float        # seconds
    peak_mib: float    # peak RSS of the child (NaN without GNU time)
    cpu: float         # user + system seconds of the child (NaN without GNU time)
    returncode: int
    stderr_tail: str


def run_child(argv, env=None) -> ChildRun:
    """Run one child process; its wall time, peak RSS and CPU time.

    Peak RSS and CPU come from GNU time when installed. They cannot come from
    this process's own wait4/rusage: on exec, Linux carries the parent's RSS
    high-water mark into the child's (also after vfork), so a child started from a
    large benchmark process would report at least that process's peak.
    """
    gnu_time = shutil.which("time") or ("/usr/bin/time" if os.path.exists("/usr/bin/time") else None)
    fd, name = tempfile.mkstemp(prefix="bench_rusage_")
    os.close(fd)
    stats = Path(name)
    full = [gnu_time, "-f", "%M %U %S", "-o", str(stats), *map(str, argv)] if gnu_time else list(map(str, argv))
    t = time.perf_counter()
    proc = subprocess.run(full, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    wall = time.perf_counter() - t
    peak = cpu = float("nan")
    fields = stats.read_text().split() if gnu_time else []
    stats.unlink()
    if len(fields) >= 3:  # GNU time may write a status line first
        peak = float(fields[-3]) / 1024.0
        cpu = float(fields[-2]) + float(fields[-1])
    return ChildRun(wall, peak, cpu, proc.returncode, proc.stderr.decode(errors="replace")[-600:])


def compile_bytecode(package) -> None:
    """Compile ``package``'s modules to bytecode (``__pycache__``) before timing a CLI child.

    An installed package has its bytecode already (pip compiles it at install). A source
    checkout run with PYTHONDONTWRITEBYTECODE never writes it, so every child would compile
    bumpkit's ~100 modules again (0.2-0.35 s a start on this 2-core machine), which is no
    part of the command's work. Children still read bytecode under that variable.
    """
    import compileall

    compileall.compile_dir(str(Path(package.__file__).resolve().parent), quiet=1)
