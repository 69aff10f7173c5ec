"""Shared test fixtures: paths to the bundled real-world assets, and the GL context."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = ROOT / "fixtures"
NODE_TOOLS = ROOT / "tools" / "node"


@pytest.fixture(scope="session")
def fixtures_dir() -> Path:
    return FIXTURES


@pytest.fixture
def ctx():
    """The shared headless GL context, checked for GL errors before and after the test."""
    from bumpkit.render.context import get_context

    ctx = get_context()
    assert ctx.error == "GL_NO_ERROR"
    yield ctx
    assert ctx.error == "GL_NO_ERROR"


SLOW_LIST = Path(__file__).resolve().parent / "slow_tests.txt"


def pytest_collection_modifyitems(items):
    """Mark ``slow`` the test functions tests/slow_tests.txt lists (tools/slow_tests.py writes it
    from a full run's durations), so ``pytest -m "not slow"`` is the quick loop."""
    listed = {line.strip() for line in SLOW_LIST.read_text().splitlines()
              if line.strip() and not line.startswith("#")}
    for item in items:
        if item.nodeid.split("[")[0] in listed:
            item.add_marker(pytest.mark.slow)
