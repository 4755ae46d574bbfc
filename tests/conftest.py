"""Shared fixtures: where the real sample files are, and synthetic data helpers."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path
from typing import NoReturn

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


# --------------------------------------------------------------------------- services
# One rule for every service the tests need (PostgreSQL, Chromium, ...): with ``CI``
# set to anything non-empty a missing service is an error, never a skip.  CI runners
# set CI to different spellings ("true", "1", "yes", "on"...); reading only some of them
# once let 68 PostgreSQL cases skip quietly, so any non-empty value counts.
# Used by tests/aerodb/db/conftest.py; tests/aerodb/workflow/test_report_browser.py
# (Chromium) should call ``missing_service`` too instead of reading CI itself.


def ci_requires_services() -> bool:
    """Whether a missing service must fail the test: ``CI`` is set and non-empty."""
    return os.environ.get("CI", "") != ""


def missing_service(what: str, how: str) -> NoReturn:
    """Fail (under CI) or skip (locally) a test whose service ``what`` is absent.

    Parameters
    ----------
    what : str
        What is missing, e.g. ``"AERODB_TEST_PG_URL is not"`` or ``"chromium is not
        installed"``; the failure reads ``CI is set but {what}: {how}``.
    how : str
        How to provide it (for the failure) and, locally, why the test was skipped.
    """
    if ci_requires_services():
        pytest.fail(f"CI is set but {what}: {how}", pytrace=False)
    pytest.skip(how)


# ------------------------------------------------------------------------------ skips
# A skip that is not on this allow-list makes .ci/run fail.  Each entry is a marker and
# the reason tests carrying it may skip in CI.  Nothing else may skip there: a skipped
# test is a test that did not run.
ALLOWED_SKIP_MARKERS: dict[str, str] = {
    "openfoam": "needs OpenFOAM executables, which CI never installs (README, tests/data)",
}
SKIP_REPORT_ENV = "AERODB_SKIP_REPORT"
"""With this variable set to a path, the session writes every skip there as JSON (.ci/run)."""


def _skip_reason(report: pytest.CollectReport | pytest.TestReport) -> str:
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        return str(longrepr[2]).removeprefix("Skipped: ")
    return str(longrepr)


def _allowed_marker(report: pytest.CollectReport | pytest.TestReport) -> str | None:
    keywords = getattr(report, "keywords", {}) or {}
    return next((m for m in ALLOWED_SKIP_MARKERS if m in keywords), None)


_SKIPS: list[dict[str, str | None]] = []  # this process's skips, in report order


def pytest_collectreport(report: pytest.CollectReport) -> None:
    # a module-level skip (importorskip, pytest.skip(allow_module_level=True)) hides
    # every test of the module: never allowed, whatever the markers
    if report.skipped:
        _SKIPS.append({"nodeid": report.nodeid, "reason": _skip_reason(report),
                       "allowed_by": None})  # fmt: skip


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    if report.skipped and not hasattr(report, "wasxfail"):
        _SKIPS.append({"nodeid": report.nodeid, "reason": _skip_reason(report),
                       "allowed_by": _allowed_marker(report)})  # fmt: skip


def pytest_sessionfinish(session: pytest.Session) -> None:
    path = os.environ.get(SKIP_REPORT_ENV)
    if not path or hasattr(session.config, "workerinput"):
        return  # xdist workers' reports reach the controller, which writes the file
    Path(path).write_text(json.dumps(_SKIPS, indent=1) + "\n")


@pytest.fixture(autouse=True, scope="session")
def _render_cache(tmp_path_factory):
    """Rendered recordings of the tests go to a folder of this session (per xdist worker),
    never to the user's shared render cache (aerodb.workflow.cache.RenderCache)."""
    from aerodb.workflow.cache import RENDER_CACHE_ENV

    old = os.environ.get(RENDER_CACHE_ENV)
    os.environ[RENDER_CACHE_ENV] = str(tmp_path_factory.mktemp("renders"))
    yield
    if old is None:
        os.environ.pop(RENDER_CACHE_ENV, None)
    else:
        os.environ[RENDER_CACHE_ENV] = old
