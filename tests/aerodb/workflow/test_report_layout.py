"""The report reads on any screen and shows no folder of the machine that made it (issue 19)."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from aerodb.workflow.run import run_study
from tests.conftest import missing_service

from .test_run import _case

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

# after load: the page's own width against the window, and how many tables scroll sideways
PROBE = """<script>
window.addEventListener('load', () => {
  const doc = document.documentElement;
  const wraps = Array.from(document.querySelectorAll('.table-wrap'));
  const scrolls = wraps.filter(w => w.scrollWidth > w.clientWidth + 1).length;
  const out = document.createElement('pre');
  out.id = '__layout';
  out.textContent = 'PAGE=' + doc.scrollWidth + ' WINDOW=' + window.innerWidth +
                    ' TABLES=' + wraps.length + ' SCROLLING=' + scrolls;
  document.body.appendChild(out);
});
</script>"""


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("layout")
    case = _case(tmp / "case")
    res = run_study(case, db_url=f"sqlite:///{tmp / 'db.sqlite'}", out_dir=tmp / "rep")
    return tmp, res.report["html"]


def test_no_absolute_path_of_the_case_or_the_report(report):
    tmp, html_path = report
    text = html_path.read_text()
    assert str(tmp / "case") not in text and str(tmp / "rep") not in text
    assert "case.toml" in text  # named relative to the case
    assert '<nav class="toc">' in text and re.search(r'<h2 id="[a-z0-9-]+">', text)
    # one comparison chart per stored coefficient, with its table (issue 19)
    assert 'id="fig-compare_cn_alpha"' in text and "Comparison across sources" in text
    # the synthetic case has no cavity: no caption may say it compares with one
    assert "Outer pressure profiles of" in text and "with and without cavity" not in text


@pytest.mark.browser
@pytest.mark.parametrize("width", [1000, 1400])
def test_no_table_runs_off_the_page(report, width, tmp_path):
    if CHROMIUM is None:
        missing_service("chromium is not installed", ".ci/run installs Debian's chromium")
    _, html_path = report
    probe = tmp_path / "probe.html"
    probe.write_text(html_path.read_text().replace("<head>", "<head>" + PROBE, 1))
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}",
           f"--window-size={width},900", "--virtual-time-budget=5000", "--dump-dom",
           probe.as_uri()]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    m = re.search(r"PAGE=(\d+) WINDOW=(\d+) TABLES=(\d+) SCROLLING=(\d+)", out.stdout)
    assert m, out.stdout[-2000:]
    page, window, tables, scrolling = map(int, m.groups())
    assert tables > 0 and page <= window, m.group(0)
    if width == 1000:  # tables wider than the column exist, and they scroll in their box
        assert scrolling >= 1, m.group(0)
