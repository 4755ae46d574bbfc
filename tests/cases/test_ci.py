"""The CI machinery: the one rule for services, and the skip report .ci/run checks.

A test that skips in CI did not run, so both must be able to fail: these tests
run the rule under the CI spellings that once slipped through, and run the
skip gate of ``.ci/run`` on a report with an unexpected skip.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import (
    ALLOWED_SKIP_MARKERS,
    SKIP_REPORT_ENV,
    ci_requires_services,
    missing_service,
)

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("value", ["true", "1", "yes", "on", "True", "false", "0", "github"])
def test_any_non_empty_ci_makes_a_missing_service_an_error(monkeypatch, value):
    # "false" and "0" count too: the rule is "set and non-empty", nothing is parsed
    monkeypatch.setenv("CI", value)
    assert ci_requires_services()
    with pytest.raises(pytest.fail.Exception, match="CI is set but chromium is not installed"):
        missing_service("chromium is not installed", "install Debian's chromium")


@pytest.mark.parametrize("ci", [None, ""])
def test_without_ci_a_missing_service_skips(monkeypatch, ci):
    if ci is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", ci)
    assert not ci_requires_services()
    with pytest.raises(pytest.skip.Exception, match="install Debian's chromium"):
        missing_service("chromium is not installed", "install Debian's chromium")


SAMPLE = """
import pytest

@pytest.mark.openfoam
def test_needs_openfoam():
    pytest.skip("no blockMesh")

def test_plain_skip():
    pytest.skip("no peer")

def test_runs():
    pass
"""


def _ci_gate() -> str:
    """The Python skip gate embedded in .ci/run (between ``<<'PY'`` and ``PY``)."""
    text = (REPO / ".ci" / "run").read_text()
    m = re.search(r"<<'PY'[^\n]*\n(.*?)\nPY\n", text, re.S)
    assert m, ".ci/run has no skip gate"
    return m.group(1)


def _run_gate(report: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", _ci_gate(), str(report)], capture_output=True, text=True, timeout=60
    )


def test_skip_report_and_ci_gate(tmp_path):
    (tmp_path / "test_sample.py").write_text(SAMPLE)
    (tmp_path / "test_module_skip.py").write_text(
        'import pytest\npytest.importorskip("no_such_module_for_ci_test")\n'
        "def test_hidden():\n    pass\n"
    )
    report = tmp_path / "skips.json"
    env = {**os.environ, SKIP_REPORT_ENV: str(report), "PYTHONPATH": str(REPO)}
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-p", "tests.conftest", "-p", "no:cacheprovider",
         "-p", "no:xdist", "-q", "-o", "markers=openfoam: needs OpenFOAM",
         "--rootdir", str(tmp_path), "-c", os.devnull, str(tmp_path)],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 0, run.stdout + run.stderr  # skips do not fail pytest itself
    skips = {Path(s["nodeid"]).name: s for s in json.loads(report.read_text())}
    assert skips == {
        "test_sample.py::test_needs_openfoam": {
            "nodeid": "test_sample.py::test_needs_openfoam",
            "reason": "no blockMesh",
            "allowed_by": "openfoam",
        },
        "test_sample.py::test_plain_skip": {
            "nodeid": "test_sample.py::test_plain_skip",
            "reason": "no peer",
            "allowed_by": None,
        },
        "test_module_skip.py": {
            "nodeid": "test_module_skip.py",
            "reason": "could not import 'no_such_module_for_ci_test': "
            "No module named 'no_such_module_for_ci_test'",
            "allowed_by": None,
        },
    }
    # the gate fails on the two unexpected skips and names them...
    gate = _run_gate(report)
    assert gate.returncode == 1
    assert "3 skipped, 1 allowed, 2 unexpected" in gate.stdout
    assert "UNEXPECTED: test_sample.py::test_plain_skip: no peer" in gate.stdout
    assert "UNEXPECTED: test_module_skip.py" in gate.stdout
    assert "allowed (openfoam): test_sample.py::test_needs_openfoam" in gate.stdout
    # ...passes when only allowed skips remain, and fails when the report is missing
    only_allowed = [s for s in json.loads(report.read_text()) if s["allowed_by"]]
    report.write_text(json.dumps(only_allowed))
    assert _run_gate(report).returncode == 0
    assert _run_gate(tmp_path / "absent.json").returncode == 1


def test_allow_list_names_registered_markers_with_reasons():
    import tomllib

    markers = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"][
        "markers"
    ]
    registered = {m.split(":")[0].strip() for m in markers}
    assert set(ALLOWED_SKIP_MARKERS) <= registered
    assert all(reason.strip() for reason in ALLOWED_SKIP_MARKERS.values())
