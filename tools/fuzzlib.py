"""What the fuzzers in tools/ share: their budget flags, the case loop and another native build."""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
import time


def add_budget_arguments(ap, *, iterations: int) -> None:
    """``--seed``, ``--iterations`` and ``--seconds`` (a time budget instead of a count)."""
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--iterations", type=int, default=iterations)
    ap.add_argument("--seconds", type=float, default=None, help="stop after this long instead")


def run_cases(args, case) -> tuple[int, int, float]:
    """``case(i)`` for i = 0, 1, ... until ``args.iterations`` cases ran, or ``args.seconds``
    passed when given; a case returns a problem (printed as ``case i: ...``) or None.
    Returns (cases run, failures, seconds)."""
    start = time.perf_counter()
    i = failures = 0
    while (i < args.iterations) if args.seconds is None else (time.perf_counter() - start < args.seconds):
        problem = case(i)
        if problem:
            failures += 1
            print(f"case {i}: {problem}")
        i += 1
    return i, failures, time.perf_counter() - start


def use_native(path: str, *modules) -> None:
    """Make ``path`` (another build of the extension, e.g. one with sanitizers) ``bumpkit._native``:
    for every bumpkit module imported after this call, and in ``modules`` already imported."""
    loader = importlib.machinery.ExtensionFileLoader("bumpkit._native", path)
    spec = importlib.util.spec_from_loader("bumpkit._native", loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    sys.modules["bumpkit._native"] = module
    import bumpkit

    bumpkit._native = module
    for m in modules:
        m._native = module
