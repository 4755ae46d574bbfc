"""The HTML report in a real browser: it loads without errors and every figure is displayed."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from aerodb.workflow.run import run_study
from tests.conftest import missing_service

from .test_run import _case

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

# Injected first in <head>: collects script errors; after load, checks every <img>.
PROBE = """<script>
window.__errors = [];
window.addEventListener('error', e => window.__errors.push(String(e.message || e)), true);
window.addEventListener('load', () => {
  const imgs = Array.from(document.images);
  const bad = imgs.filter(i => !(i.complete && i.naturalWidth > 0 && i.naturalHeight > 0));
  const out = document.createElement('pre');
  out.id = '__probe';
  out.textContent = 'IMAGES=' + imgs.length + ' BROKEN=' + bad.length +
                    ' ERRORS=' + window.__errors.length + ' ' + window.__errors.join('|');
  document.body.appendChild(out);
});
</script>"""


@pytest.mark.browser
def test_report_renders_in_headless_chromium(tmp_path):
    if CHROMIUM is None:  # the one CI rule for every service (tests/conftest.py)
        missing_service("chromium is not installed", ".ci/run installs Debian's chromium")
    case = _case(tmp_path / "case")
    res = run_study(case, db_url=f"sqlite:///{tmp_path / 'db.sqlite'}", out_dir=tmp_path / "rep")
    html = res.report["html"].read_text()
    n_figures = len(re.findall(r"<figure", html))
    assert n_figures >= 1
    probe = tmp_path / "probe.html"
    probe.write_text(html.replace("<head>", "<head>" + PROBE, 1))
    profile = tmp_path / "chrome-profile"
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", f"--user-data-dir={profile}", "--virtual-time-budget=5000",
           "--dump-dom", probe.as_uri()]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    m = re.search(r"IMAGES=(\d+) BROKEN=(\d+) ERRORS=(\d+)", out.stdout)
    assert m, out.stdout[-2000:]
    images, broken, errors = map(int, m.groups())
    assert images == n_figures and broken == 0 and errors == 0, m.group(0)
