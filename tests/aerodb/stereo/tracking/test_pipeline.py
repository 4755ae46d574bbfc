"""Chunking, executors and the per-marker table of the pipeline."""

import concurrent.futures as cf
import math

import numpy as np
import pytest

from aerodb.errors import StereoError
from aerodb.stereo.attitude.layout import read_layout
from aerodb.stereo.calibration.calibfile import load_calibration
from aerodb.stereo.executors import as_executor, bounded_map
from aerodb.stereo.recordings import open_recording
from aerodb.stereo.recordings.base import RecordingPair
from aerodb.stereo.tracking.pipeline import chunk_ranges, marker_table, track


@pytest.mark.parametrize(
    ("n", "workers"), [(700, 2), (20000, 2), (150, 4), (1, 1), (4001, 3), (12001, 2), (801, 4)]
)
def test_chunk_ranges_cover_the_range(n, workers):
    r = chunk_ranges(10, 10 + n, workers)
    assert r[0][0] == 10 and r[-1][1] == 10 + n
    assert all(a < b for a, b in r) and all(r[i][1] == r[i + 1][0] for i in range(len(r) - 1))
    assert max(b - a for a, b in r) <= max(2000, 200)
    if n >= 200 * workers:
        # the stated rule: the fewest chunks of at most 2000 frames that are a multiple of
        # the workers (every worker busy to the end), of about equal length
        assert len(r) == workers * math.ceil(n / (workers * 2000))
        sizes = [b - a for a, b in r]
        assert max(sizes) - min(sizes) < len(r)
    else:
        assert len(r) == math.ceil(n / 200)  # short ranges: chunks of the minimum length
    assert chunk_ranges(5, 5, 2) == []


def _square(x):
    return x * x


def test_bounded_map_keeps_order_and_few_in_flight():
    submitted = []

    class Spy(cf.ThreadPoolExecutor):
        def submit(self, fn, *args):
            submitted.append(args[0])
            return super().submit(fn, *args)

    with Spy(2) as ex:
        it = bounded_map(ex, _square, range(10), ahead=3)
        assert next(it) == 0
        assert len(submitted) <= 4
        assert list(it) == [k * k for k in range(1, 10)]


def test_as_executor():
    with cf.ThreadPoolExecutor(1) as ex:
        assert as_executor(ex) is ex

    class Client:  # what dask.distributed.Client looks like
        def get_executor(self):
            return "the executor"

    assert as_executor(Client()) == "the executor"
    with pytest.raises(StereoError, match="not a concurrent.futures.Executor"):
        as_executor(object())


def test_marker_table(secchi_rec):
    pair = RecordingPair(open_recording(secchi_rec.cam1), open_recording(secchi_rec.cam2))
    res = track(
        pair,
        load_calibration(secchi_rec.calibration),
        read_layout(secchi_rec.layout),
        frames=(0, 5),
        executor=cf.ThreadPoolExecutor(1),
        keep_markers=True,
    )
    mt = marker_table(res.markers)
    n = len(res.markers.ids)
    assert len(mt) == 5 * n * 2
    assert list(mt.columns[:5]) == ["frame", "marker", "camera", "u_px", "v_px"]
    row = mt[(mt.frame == 2) & (mt.marker == res.markers.ids[7]) & (mt.camera == 2)].iloc[0]
    np.testing.assert_allclose(row[["u_px", "v_px"]].to_numpy(float), res.markers.uv[2, 7, 1])
    assert row["flags"] == res.markers.flags[2, 7, 1]
    used = mt.dropna(subset=["x_m"])
    assert (used.groupby("frame").size() // 2).tolist() == res.table["n_markers"].tolist()
