"""Where the bundled real-world fixtures are (``fixtures/`` of a bumpkit source checkout).

The demo and the course contact sheet run on them; the library itself never needs them.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError


def fixtures_dir() -> Path:
    """The ``fixtures`` folder beside the package in a source checkout, else in the current directory."""
    for root in (Path(__file__).resolve().parents[2], Path.cwd()):
        if (root / "fixtures" / "meshes" / "spot_triangulated.obj").is_file():
            return root / "fixtures"
    raise InputError("bundled fixtures not found: run this from a bumpkit source checkout")
