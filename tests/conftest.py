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
