"""Issue 21, attitude tables: a damaged table is an error, never fewer rows or other numbers.

Mutation classes of the fuzzing run: truncation at a byte, a block of NUL bytes, a row
with a field more or less, non-finite times, and a time column in other units (ms).
The defects: a table cut mid-row was identified from 240 of its 700 rows with "1
skipped"; a NUL block dropped a row with "0 skipped"; a table in milliseconds gave
f = 0.03 Hz without a word.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from aerodb.errors import InputFileError
from aerodb.identify.attitude_io import read_attitude_record
from aerodb.stereo.attitude.table import ATTITUDE_COLUMNS, read_table, write_attitude

N = 700


def _table(fps: float = 2000.0, n: int = N) -> pd.DataFrame:
    t = np.arange(n) / fps
    df = pd.DataFrame({c: np.zeros(n) for c in ATTITUDE_COLUMNS})
    df["frame"] = np.arange(n)
    df["n_markers"] = 6
    df["flags"] = 0
    df["t_s"] = t
    df["alpha_deg"] = 1.7 * np.exp(-3 * t) * np.sin(2 * np.pi * 29.9 * t)
    df["beta_deg"] = 0.1 * np.cos(2 * np.pi * 29.9 * t)
    df.loc[11, ["alpha_deg", "beta_deg"]] = np.nan  # a frame without a pose
    return df


@pytest.fixture
def csv_file(tmp_path):
    return write_attitude(_table(), tmp_path / "att.csv")


def test_the_intact_tables_read_as_written(tmp_path, csv_file):
    pq_file = write_attitude(_table(), tmp_path / "att.parquet")
    for p in (csv_file, pq_file):
        back = read_table(p)
        assert len(back) == N and np.array_equal(back["t_s"], _table()["t_s"])
    rec = read_attitude_record(csv_file)
    assert (rec.n_rows, rec.n_skipped) == (N, 1)


def test_a_table_cut_mid_row_is_an_error_not_240_rows_and_1_skipped(csv_file):
    data = csv_file.read_bytes()
    lines = data.split(b"\n")
    cut = len(b"\n".join(lines[:241])) + 1 + len(lines[241]) // 2  # half of data row 240
    csv_file.write_bytes(data[:cut])
    with pytest.raises(InputFileError, match="cut short") as exc:
        read_attitude_record(csv_file)
    assert exc.value.line == 242


def test_every_cut_inside_a_line_is_an_error_and_a_cut_at_a_line_end_is_counted(csv_file):
    data = csv_file.read_bytes()
    tail = data[-1500:]
    ends = {len(data) - len(tail) + i + 1 for i, b in enumerate(tail) if b == ord("\n")}
    for k in range(len(data) - 1500, len(data)):
        csv_file.write_bytes(data[:k])
        if k in ends:  # a whole number of lines: fewer rows, exactly those, counted
            back = read_table(csv_file)
            n = data[:k].count(b"\n") - 1
            assert len(back) == n and read_attitude_record(csv_file).n_rows == n
            assert np.array_equal(back["t_s"], _table()["t_s"][:n])
        else:
            with pytest.raises(InputFileError):
                read_table(csv_file)


@pytest.mark.parametrize("offset", [0, 10, 100, 5000, 31337, -200])
def test_a_nul_block_is_an_error_naming_the_byte(csv_file, offset):
    data = csv_file.read_bytes()
    at = offset % len(data)
    csv_file.write_bytes(data[:at] + b"\0" * 64 + data[at + 64 :])
    with pytest.raises(InputFileError, match=f"NUL byte at byte offset {at}"):
        read_attitude_record(csv_file)


@pytest.mark.parametrize("change", ["drop", "add"])
def test_a_row_with_a_field_more_or_less_names_its_line(csv_file, change):
    lines = csv_file.read_text(encoding="utf-8").split("\n")
    lines[100] = lines[100].rsplit(",", 1)[0] if change == "drop" else lines[100] + ",7"
    csv_file.write_text("\n".join(lines), encoding="utf-8")
    with pytest.raises(InputFileError, match="fields, but the header has") as exc:
        read_table(csv_file)
    assert exc.value.line == 101


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_a_non_finite_time_is_an_error(tmp_path, bad, suffix):
    df = _table()
    df.loc[42, "t_s"] = bad
    p = tmp_path / f"a{suffix}"
    if suffix == ".csv":
        df.to_csv(p, index=False, float_format="%.17g")
    else:
        df.to_parquet(p)
    with pytest.raises(InputFileError, match=r"'t_s' is not finite .* data row 43") as exc:
        read_attitude_record(p)
    assert exc.value.line == (44 if suffix == ".csv" else None)


@pytest.mark.parametrize(
    ("scale", "ok"),
    [(1.0, True), (1e3, False), (2000.0, False), (1e-4, False)],  # s, ms, frames, 20 MHz
)
def test_a_time_step_outside_10_hz_to_1_mhz_is_an_error(tmp_path, scale, ok):
    df = _table()
    df["t_s"] = df["t_s"] * scale
    p = write_attitude(df, tmp_path / "a.parquet")
    if ok:
        assert len(read_table(p)) == N
        return
    with pytest.raises(InputFileError, match="implies a frame rate of .* outside 10 Hz"):
        read_attitude_record(p)


@pytest.mark.parametrize("fps", [10.0, 1e6])
def test_the_frame_rate_bounds_are_accepted(tmp_path, fps):
    p = write_attitude(_table(fps=fps, n=50), tmp_path / "a.csv")
    assert len(read_table(p)) == 50


def test_a_truncated_parquet_is_an_error(tmp_path):
    p = write_attitude(_table(), tmp_path / "a.parquet")
    data = p.read_bytes()
    for k in range(0, len(data), 997):
        p.write_bytes(data[:k])
        with pytest.raises(InputFileError):
            read_table(p)


def test_parquet_page_checksums_are_verified(tmp_path):
    """Where the writer stored page checksums, every NUL block in the data is found."""
    p = tmp_path / "c.parquet"
    pq.write_table(pa.Table.from_pandas(_table(), preserve_index=False), p,
                   write_page_checksum=True)
    ref = read_table(p)
    data = p.read_bytes()
    silent = 0
    for at in range(64, len(data) - 200, 211):
        p.write_bytes(data[:at] + b"\0" * 64 + data[at + 64 :])
        try:
            back = read_table(p)
        except InputFileError:
            continue
        silent += not back.equals(ref)
    assert silent == 0
