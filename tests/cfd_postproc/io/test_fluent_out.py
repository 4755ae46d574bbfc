from __future__ import annotations

import pytest

from cfd_postproc.errors import FormatError, MissingFieldError, TruncatedFileError
from cfd_postproc.io import detect_format, read_report


def test_torque_report(samples_dir):
    f = samples_dir / "fluent-report-out" / "torque-rfile.out"
    lines = f.read_text().splitlines()
    df = read_report(f)
    assert detect_format(f) == "fluent-report"
    assert list(df.columns) == ["Iteration", "torque"] and df.attrs["report"] == "torque-rfile"
    assert len(df) == len(lines) - 3
    it, val = lines[3 + 41].split()
    assert df["Iteration"].iloc[41] == int(it) and df["torque"].iloc[41] == float(val)


def test_monitor_csv(samples_dir):
    f = samples_dir / "fluent-report-out" / "Auto-generated-monitors-data-static.csv"
    lines = f.read_text().splitlines()
    df = read_report(f)
    assert list(df.columns) == ["Iteration", "total-to-static-pressure"]
    it, val = lines[-1].split(",")
    assert df["Iteration"].iloc[-1] == int(it) and df.iloc[-1, 1] == float(val)


def _out(path, rows, name="lift-rfile"):
    body = "\n".join(f"{i} {v}" for i, v in rows)
    path.write_text(f'"{name}"\n"Iteration" "lift coef"\n("Iteration" "lift coef")\n{body}\n')


def test_restarts_merged_by_iteration(tmp_path):
    _out(tmp_path / "lift-rfile.out", [(1, 0.1), (2, 0.2), (3, 0.3)])
    _out(tmp_path / "lift-rfile_1.out", [(3, 0.31), (4, 0.4)])
    _out(tmp_path / "lift-rfile_1_1.out", [(4, 0.41), (5, 0.5)])
    df = read_report(tmp_path / "lift-rfile.out")
    assert df["Iteration"].tolist() == [1, 2, 3, 4, 5]
    assert df["lift coef"].tolist() == [0.1, 0.2, 0.31, 0.41, 0.5]  # spaces in names kept
    assert len(df.attrs["files"]) == 3


def test_bad_reports(tmp_path):
    f = tmp_path / "r.out"
    _out(f, [(1, 0.1), (2, 0.2)])
    text = f.read_text()
    f.write_text(text[:-5] + "\n")
    with pytest.raises(TruncatedFileError, match=r"line 5: the last row has 1 of 2"):
        read_report(f)
    f.write_text(text.replace("2 0.2", "2 abc"))
    with pytest.raises(FormatError, match=r"line 5: not a number: 'abc'"):
        read_report(f)
    f.write_text('"r"\n"Iteration" "x"\n')
    with pytest.raises(FormatError, match="3 header lines"):
        read_report(f)
    f.write_text('"r"\n"Step" "x"\n("Step" "x")\n1 2\n')
    with pytest.raises(MissingFieldError, match="no iteration column"):
        read_report(f)
    f.write_text("")
    with pytest.raises(FormatError, match="empty"):
        read_report(f)
