"""NaN gaps are skipped and counted; bad time is refused."""

from __future__ import annotations

import numpy as np
import pytest

from aerodb.errors import IdentificationError
from aerodb.identify.attitude_record import AttitudeRecord


def test_gaps_are_skipped_and_counted():
    t = np.arange(20) * 0.001
    a = np.ones(20)
    a[3:6] = np.nan  # gap 1: 3 rows
    a[10] = np.nan  # gap 2: 1 row
    b = np.zeros(20)
    b[15] = np.inf  # gap 3 (β used)
    rec = AttitudeRecord.from_arrays(t, a, b, source="/x/run7.csv")
    assert (rec.n_rows, rec.n_skipped, rec.n_gaps) == (20, 5, 3)
    assert rec.t_s.size == 15 and rec.label == "run7"
    assert np.all(np.diff(rec.t_s) > 0)
    assert rec.alpha_rad[0] == pytest.approx(np.pi / 180)


def test_non_monotonic_time():
    t = np.array([0.0, 0.001, 0.002, 0.0015, 0.004])
    with pytest.raises(IdentificationError, match="not strictly increasing at row 4"):
        AttitudeRecord.from_arrays(t, np.zeros(5))


def test_nothing_usable_and_shape_mismatch():
    with pytest.raises(IdentificationError, match="no usable rows"):
        AttitudeRecord.from_arrays([0.0, 1.0, 2.0], [np.nan, np.nan, 1.0])
    with pytest.raises(IdentificationError, match="equal length"):
        AttitudeRecord.from_arrays([0.0, 1.0], [1.0])
