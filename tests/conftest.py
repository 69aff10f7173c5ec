"""Shared test fixtures: paths to the bundled real-world assets."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "fixtures"
NODE_TOOLS = ROOT / "tools" / "node"


@pytest.fixture(scope="session")
def fixtures_dir() -> Path:
    return FIXTURES
