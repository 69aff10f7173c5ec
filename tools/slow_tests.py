"""Write ``tests/slow_tests.txt``: the test functions that make the quick loop slow.

``python -m pytest -m "not slow"`` is the quick loop; CI runs everything. A test function
is "slow" when its calls, set-ups and tear-downs (all its parameters together) took at
least ``--threshold`` seconds in a full run's ``--durations=0`` report. tests/conftest.py
marks the functions listed in the file ``slow`` (besides those decorated by hand).

Usage::

    python -m pytest -p no:cacheprovider --durations=0 > durations.txt
    python tools/slow_tests.py durations.txt [--threshold 0.5]
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TARGET = ROOT / "tests" / "slow_tests.txt"
LINE = re.compile(r"\s*([\d.]+)s (?:call|setup|teardown)\s+(\S+)")


def slow_functions(report: str, threshold: float) -> list[str]:
    per: dict[str, float] = {}
    for line in report.split("slowest durations")[-1].splitlines():
        m = LINE.match(line)
        if m:
            node = m.group(2).split("[")[0]
            per[node] = per.get(node, 0.0) + float(m.group(1))
    return sorted(node for node, seconds in per.items() if seconds >= threshold)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("durations", type=Path, help="output of pytest --durations=0")
    ap.add_argument("--threshold", type=float, default=0.5, help="seconds per test function (default 0.5)")
    args = ap.parse_args()
    nodes = slow_functions(args.durations.read_text(), args.threshold)
    TARGET.write_text("# written by tools/slow_tests.py: test functions marked slow (see tests/conftest.py)\n"
                      + "".join(f"{n}\n" for n in nodes))
    print(f"wrote {TARGET} ({len(nodes)} test functions)")


if __name__ == "__main__":
    main()
