"""Shared fixtures: where the real sample files are, and synthetic data helpers."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _origin_dir() -> Path | None:
    """The local repository this one was cloned from, if any (``git clone . /tmp/x``)."""
    try:
        url = subprocess.run(
            ["git", "-C", str(REPO), "config", "--get", "remote.origin.url"],
            capture_output=True, text=True, timeout=10, check=False,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    if not url or ("://" in url and not url.startswith("file://")):
        return None  # no origin, or a remote one
    path = Path(url.removeprefix("file://"))
    return path.resolve() if path.is_dir() else None


def _samples_dir() -> Path:
    """``AERODB_SAMPLES``, else ``shared/samples`` beside this clone, else beside its origin."""
    env = os.environ.get("AERODB_SAMPLES")
    if env:
        return Path(env)
    here = REPO.parent / "shared" / "samples"
    origin = _origin_dir()
    if not (here / "PROVENANCE.md").is_file() and origin is not None:
        there = origin.parent / "shared" / "samples"
        if (there / "PROVENANCE.md").is_file():
            return there
    return here


@pytest.fixture(scope="session")
def samples_dir() -> Path:
    """The real files of ``../shared/samples`` (override with ``AERODB_SAMPLES``).

    CI has ``shared/`` beside the clone (or beside the repository a temporary
    clone was made from), so a missing folder is an error, not a skip.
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
