"""Shared fixtures: where the real sample files are, and synthetic data helpers."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _samples_dir() -> Path:
    env = os.environ.get("AERODB_SAMPLES")
    return Path(env) if env else REPO.parent / "shared" / "samples"


@pytest.fixture(scope="session")
def samples_dir() -> Path:
    """The real files of ``../shared/samples`` (override with ``AERODB_SAMPLES``).

    CI has ``shared/`` beside the clone, so a missing folder is an error, not a skip.
    """
    path = _samples_dir()
    if not (path / "PROVENANCE.md").is_file():
        pytest.fail(
            f"sample files not found at {path}: clone the repository next to shared/ "
            "or set AERODB_SAMPLES to the samples folder"
        )
    return path


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The repository's root folder."""
    return REPO
