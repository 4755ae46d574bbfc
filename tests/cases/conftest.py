"""Fixtures of the bundled-case tests: the case folders and their scripts."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
CASES = REPO / "cases"
TOOLS = CASES / "tools"

if str(TOOLS) not in sys.path:
    # the case-generation scripts are plain modules, not part of the packages
    sys.path.insert(0, str(TOOLS))


@pytest.fixture(scope="session")
def cases_dir() -> Path:
    """The repository's ``cases/`` folder."""
    return CASES
