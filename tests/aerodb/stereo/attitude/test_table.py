"""Attitude tables on disk: Parquet and CSV round trips, metadata, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from scipy.spatial.transform import Rotation

from aerodb.errors import InputFileError
from aerodb.stereo.attitude.layout import revolution_layout
from aerodb.stereo.attitude.pose import fit_pose
from aerodb.stereo.attitude.table import (
    ATTITUDE_COLUMNS,
    METADATA_KEY,
    pose_fit_table,
    read_attitude,
    write_attitude,
)


@pytest.fixture
def table(rng: np.random.Generator) -> pd.DataFrame:
    layout = revolution_layout([0.08, 0.0, -0.1], 0.02, [0, 120, 240])
    rot = Rotation.from_euler("ZYX", rng.uniform(-2, 2, size=(40, 3)), degrees=True)
    pts = np.einsum("fij,nj->fni", rot.as_matrix(), layout.xyz_m)
    pts += rng.normal(scale=1e-5, size=pts.shape)
    pts[5, :7] = np.nan  # a frame without a pose
    pts[9, 2] = np.nan
    return pose_fit_table(fit_pose(layout, pts), fps=20_000.0, frame=np.arange(100, 140))


@pytest.mark.parametrize("suffix", [".parquet", ".pq", ".csv"])
def test_round_trip_is_exact(tmp_path: Path, table: pd.DataFrame, suffix: str) -> None:
    path = write_attitude(table, tmp_path / f"attitude{suffix}")
    back = read_attitude(path)
    assert tuple(back.columns) == ATTITUDE_COLUMNS
    pd.testing.assert_frame_equal(back, table, check_exact=True)
    assert back["flags"].iloc[5] != 0 and np.isnan(back["pitch_deg"].iloc[5])


def test_parquet_keeps_conventions_and_metadata(tmp_path: Path, table: pd.DataFrame) -> None:
    path = write_attitude(table, tmp_path / "a.parquet", metadata={"cam1": "run12_cam1.cihx"})
    assert METADATA_KEY in pq.read_schema(path).metadata
    back = read_attitude(path)
    assert back.attrs["cam1"] == "run12_cam1.cihx"
    assert back.attrs["conventions"]["tunnel_axes"].startswith("x_t upstream")


def test_csv_is_plain_text_with_a_header(tmp_path: Path, table: pd.DataFrame) -> None:
    path = write_attitude(table, tmp_path / "a.csv")
    header = path.read_text().splitlines()[0]
    assert header == ",".join(ATTITUDE_COLUMNS)
    peer = pd.read_csv(path)  # any CSV reader gets the numbers
    np.testing.assert_allclose(peer["pitch_deg"], table["pitch_deg"], rtol=1e-15)


def test_extra_columns_are_kept_after_the_attitude(tmp_path: Path, table: pd.DataFrame) -> None:
    extra = table.assign(quality=np.linspace(0, 1, len(table)))
    back = read_attitude(write_attitude(extra, tmp_path / "x.parquet"))
    assert list(back.columns) == [*ATTITUDE_COLUMNS, "quality"]


def test_errors(tmp_path: Path, table: pd.DataFrame) -> None:
    with pytest.raises(InputFileError, match=r"a\.xlsx: unknown attitude-table format '\.xlsx'"):
        write_attitude(table, tmp_path / "a.xlsx")
    with pytest.raises(InputFileError, match="missing column.*alpha_deg, beta_deg"):
        write_attitude(table.drop(columns=["alpha_deg", "beta_deg"]), tmp_path / "a.csv")
    assert not (tmp_path / "a.csv").exists()
    bad = tmp_path / "bad.csv"
    table.drop(columns=["rms_m"]).to_csv(bad, index=False)
    with pytest.raises(InputFileError, match=r"bad\.csv: not an attitude table: missing .*rms_m"):
        read_attitude(bad)
    text = table.astype({"pitch_deg": str}).assign(pitch_deg="up")
    text.to_csv(bad, index=False)
    with pytest.raises(InputFileError, match="column 'pitch_deg' is not numeric"):
        read_attitude(bad)
    table.assign(n_markers=2.5).to_csv(bad, index=False)
    with pytest.raises(InputFileError, match="column 'n_markers' must hold integers"):
        read_attitude(bad)
    junk = tmp_path / "junk.parquet"
    junk.write_bytes(b"PAR1 not really")
    with pytest.raises(InputFileError, match=r"junk\.parquet: cannot read the attitude table"):
        read_attitude(junk)
    with pytest.raises(InputFileError, match="attitude table not found"):
        read_attitude(tmp_path / "none.parquet")


def test_table_digest_is_of_the_content_not_the_metadata(table: pd.DataFrame) -> None:
    from aerodb.stereo.attitude.table import table_digest

    other = table.copy()
    other.attrs = {"tracking": {"wall_s": 1.234}, "calibration": "/somewhere/else.json"}
    assert table_digest(other) == table_digest(table)
    other.loc[3, "pitch_deg"] += 1e-12
    assert table_digest(other) != table_digest(table)


def test_a_damaged_parquet_page_is_refused_not_read(tmp_path: Path, table: pd.DataFrame) -> None:
    """write_attitude stores page checksums, so a block of NUL bytes inside the data pages
    is a typed error on reading (issue 21), never other numbers."""
    p = write_attitude(table, tmp_path / "a.parquet")
    raw = bytearray(p.read_bytes())
    meta = pq.read_metadata(p)
    col = meta.row_group(0).column(2)  # a float column's data page
    start = col.data_page_offset + 40
    raw[start : start + 48] = b"\0" * 48
    p.write_bytes(bytes(raw))
    with pytest.raises(InputFileError):
        read_attitude(p)


def test_an_in_memory_table_in_milliseconds_is_refused(table: pd.DataFrame) -> None:
    from aerodb.identify import attitude_record

    ms = table.assign(t_s=table["t_s"] * 1e6)  # 20 kHz frames 50 µs apart, as 50 "s": 0.02 Hz
    with pytest.raises(InputFileError, match="frame rate"):
        attitude_record(ms, source="memory")
