"""Reading attitude tables (CSV, Parquet): columns, provenance, broken files."""

from __future__ import annotations

import hashlib

import numpy as np
import pandas as pd
import pytest

from aerodb.errors import IdentificationError, InputFileError
from aerodb.identify.attitude_io import read_attitude_record


@pytest.fixture
def table():
    t = np.arange(50) / 1000
    return pd.DataFrame(
        {
            "frame": np.arange(50),
            "t_s": t,
            "roll_deg": 0.0,
            "pitch_deg": 1.0,
            "alpha_deg": np.sin(t),
            "beta_deg": np.cos(t),
            "flags": 0,
        }
    )


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_reads_tracking_table(tmp_path, table, suffix):
    path = tmp_path / f"attitude{suffix}"
    table.loc[7, "alpha_deg"] = np.nan
    if suffix == ".csv":
        table.to_csv(path, index=False)
    else:
        table.to_parquet(path)
    rec = read_attitude_record(path)
    assert rec.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert rec.source == str(path)
    assert (rec.n_rows, rec.n_skipped, rec.n_gaps) == (50, 1, 1)
    assert rec.beta_rad is not None
    assert rec.alpha_rad == pytest.approx(np.deg2rad(np.delete(np.sin(table.t_s), 7)))
    assert read_attitude_record(path, use_beta=False).beta_rad is None


def test_missing_column(tmp_path, table):
    path = tmp_path / "a.csv"
    table.drop(columns="alpha_deg").to_csv(path, index=False)
    with pytest.raises(InputFileError, match="missing column.*alpha_deg"):
        read_attitude_record(path)


def test_garbled_value_names_the_line(tmp_path, table):
    path = tmp_path / "a.csv"
    table.astype({"alpha_deg": object}).assign(
        alpha_deg=lambda d: d.alpha_deg.where(d.index != 4, "x1.2")
    ).to_csv(path, index=False)
    with pytest.raises(InputFileError, match=r"line 6.*non-numeric value 'x1.2'"):
        read_attitude_record(path)


def test_unreadable_files(tmp_path):
    with pytest.raises(InputFileError, match="attitude table not found"):
        read_attitude_record(tmp_path / "none.csv")
    bad = tmp_path / "broken.parquet"
    bad.write_bytes(b"PAR1 this is not parquet")
    with pytest.raises(InputFileError, match="cannot read the attitude table"):
        read_attitude_record(bad)
    odd = tmp_path / "a.xlsx"
    odd.write_text("x")
    with pytest.raises(InputFileError, match="unknown attitude-table format"):
        read_attitude_record(odd)


def test_unsorted_time(tmp_path, table):
    path = tmp_path / "a.csv"
    table.iloc[[0, 2, 1, *range(3, 50)]].to_csv(path, index=False)
    with pytest.raises(IdentificationError, match="not strictly increasing"):
        read_attitude_record(path)


def test_empty_beta_column_is_ignored(tmp_path, table):
    path = tmp_path / "a.csv"
    table.assign(beta_deg=np.nan).to_csv(path, index=False)
    rec = read_attitude_record(path)
    assert rec.beta_rad is None and rec.n_skipped == 0


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_reads_the_tracking_steps_table(tmp_path, suffix):
    """A table written by aerodb.stereo.attitude.table (the tracking issue's output)."""
    from aerodb.stereo.attitude.table import ATTITUDE_COLUMNS, write_attitude

    n = 40
    t = np.arange(n) / 20000
    df = pd.DataFrame({c: np.zeros(n) for c in ATTITUDE_COLUMNS})
    df["frame"] = np.arange(n)
    df["n_markers"] = 6
    df["flags"] = 0
    df["t_s"] = t
    df["alpha_deg"] = 1.7 * np.sin(180 * t)
    df["beta_deg"] = 0.1 * np.cos(180 * t)
    df.loc[5, ["alpha_deg", "beta_deg"]] = np.nan  # a frame with too few markers
    path = write_attitude(df, tmp_path / f"att{suffix}", metadata={"recording": "run12"})
    rec = read_attitude_record(path)
    keep = np.arange(n) != 5
    assert np.array_equal(rec.t_s, t[keep])
    assert np.array_equal(rec.alpha_rad, np.deg2rad(df["alpha_deg"].to_numpy()[keep]))
    assert (rec.n_skipped, rec.n_gaps) == (1, 1)
    if suffix == ".parquet":
        assert rec.metadata["recording"] == "run12"
