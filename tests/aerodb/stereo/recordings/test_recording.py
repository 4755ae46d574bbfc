"""The common Recording interface, open_recording's dispatch and RecordingPair."""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np
import pytest

from aerodb.errors import FrameIndexError, RecordingError, RecordingMismatchError
from aerodb.stereo.recordings import open_recording
from aerodb.stereo.recordings.base import RecordingPair
from aerodb.stereo.recordings.imageseq import write_image_sequence, write_multipage_tiff
from aerodb.stereo.recordings.mraw import write_mraw

STAMP = dt.datetime(2024, 1, 1)


@pytest.fixture
def frames(rng: np.random.Generator) -> np.ndarray:
    return rng.integers(0, 4096, size=(10, 4, 6), dtype=np.uint16)


@pytest.fixture(params=["mraw12", "mraw16", "tiffseq", "pngseq", "multipage"])
def recording(request: pytest.FixtureRequest, tmp_path: Path, frames: np.ndarray):
    kind = request.param
    if kind.startswith("mraw"):
        files = write_mraw(
            tmp_path / "r",
            frames,
            bit_depth=int(kind[4:]),
            fps=1000,
            timestamp=STAMP,
            start_frame=5,
        )
        return open_recording(files.header)
    if kind == "multipage":
        return open_recording(
            write_multipage_tiff(frames, tmp_path / "r.tif", fps=1000, start_frame=5)
        )
    write_image_sequence(frames, tmp_path / "seq", fmt="tif" if kind == "tiffseq" else "png")
    return open_recording(tmp_path / "seq", fps=1000, start_frame=5)


def test_interface(recording, frames: np.ndarray) -> None:
    assert len(recording) == 10
    assert recording.shape == (10, 4, 6) and recording.frame_shape == (4, 6)
    assert recording.dtype == np.uint16
    np.testing.assert_array_equal(recording.frame(3), frames[3])
    np.testing.assert_array_equal(recording.frame(-1), frames[-1])
    np.testing.assert_array_equal(recording[2:5], frames[2:5])
    np.testing.assert_array_equal(recording[::3], frames[::3])
    np.testing.assert_array_equal(recording.frames(4, 4), frames[4:4])
    assert recording.frames(7, 10).shape == (3, 4, 6)
    np.testing.assert_array_equal(np.stack(list(recording)), frames)
    blocks = list(recording.chunks(4, start=1))
    assert [b[0] for b in blocks] == [1, 5, 9]
    assert [len(b[1]) for b in blocks] == [4, 4, 1]
    np.testing.assert_array_equal(np.concatenate([b[1] for b in blocks]), frames[1:])
    np.testing.assert_allclose(recording.times_s(0, 3), np.array([5, 6, 7]) / 1000)
    assert recording.path.exists()
    assert repr(recording).startswith(type(recording).__name__)


def test_frame_index_errors(recording) -> None:
    with pytest.raises(FrameIndexError, match=r"frame 10 is outside the recording \(0 … 9\)"):
        recording.frame(10)
    with pytest.raises(FrameIndexError, match=r"frame -11 is outside"):
        recording.frame(-11)
    with pytest.raises(FrameIndexError, match=r"\[8, 12\) is not inside the recording \[0, 10\)"):
        recording.frames(8, 12)
    with pytest.raises(IndexError):  # also a built-in IndexError
        recording.frames(5, 3)
    with pytest.raises(ValueError, match="chunk size must be >= 1"):
        next(recording.chunks(0))
    with pytest.raises(TypeError, match="int or slice"):
        recording["a"]


def test_unknown_fps_has_no_times(tmp_path: Path, frames: np.ndarray) -> None:
    write_image_sequence(frames, tmp_path)
    rec = open_recording(tmp_path)
    assert rec.fps is None
    with pytest.raises(RecordingError, match="frame rate is unknown.*fps="):
        rec.times_s()


def test_open_recording_unknown_format(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match=r"unknown recording format '\.avi'.*\.cihx"):
        open_recording(tmp_path / "movie.avi")


# ---------------------------------------------------------------------- pairs
def _mraw(tmp_path: Path, name: str, frames: np.ndarray, **kw):
    opts = {"fps": 20_000, "timestamp": STAMP, **kw}
    return open_recording(write_mraw(tmp_path / name, frames, **opts).header)


def test_pair_by_index_with_offset(tmp_path: Path, frames: np.ndarray) -> None:
    cam1 = _mraw(tmp_path, "cam1", frames)
    cam2 = _mraw(tmp_path, "cam2", frames + 1)
    pair = RecordingPair(cam1, cam2, offset=2)
    assert len(pair) == 8 and (pair.cam1_start, pair.cam2_start) == (0, 2)
    f1, f2 = pair.frame(0)
    np.testing.assert_array_equal(f1, frames[0])
    np.testing.assert_array_equal(f2, frames[2] + 1)
    b1, b2 = pair.frames(5, 8)
    np.testing.assert_array_equal(b1, frames[5:8])
    np.testing.assert_array_equal(b2, frames[7:10] + 1)
    blocks = list(pair.chunks(3))
    assert [b[0] for b in blocks] == [0, 3, 6]
    np.testing.assert_array_equal(np.concatenate([b[2] for b in blocks]), frames[2:] + 1)
    np.testing.assert_allclose(pair.times_s(0, 2), [0.0, 1 / 20_000])
    back = RecordingPair(cam1, cam2, offset=-3)
    assert len(back) == 7 and back.indices(0) == (3, 0)
    with pytest.raises(FrameIndexError, match="pair frame 7 is outside"):
        back.indices(7)


def test_pair_by_frame_numbers(tmp_path: Path, frames: np.ndarray) -> None:
    cam1 = _mraw(tmp_path, "cam1", frames[:8], start_frame=-100)
    cam2 = _mraw(tmp_path, "cam2", frames, start_frame=-102)
    pair = RecordingPair.from_frame_numbers(cam1, cam2)
    assert pair.offset == 2 and len(pair) == 8
    j1, j2 = pair.indices(0)
    assert cam1.frame_numbers(j1, j1 + 1)[0] == cam2.frame_numbers(j2, j2 + 1)[0]


def test_pair_mismatches_name_both_files_and_values(tmp_path: Path, frames: np.ndarray) -> None:
    cam1 = _mraw(tmp_path, "cam1", frames)
    other_size = _mraw(tmp_path, "wide", np.zeros((10, 4, 8), np.uint16))
    with pytest.raises(RecordingMismatchError, match=r"cam1\.cihx.*wide\.cihx.*6x4 px and 8x4 px"):
        RecordingPair(cam1, other_size)
    shorter = _mraw(tmp_path, "short", frames[:7])
    with pytest.raises(
        RecordingMismatchError, match=r"cam1\.cihx.*short\.cihx.*different frame counts: 10 and 7"
    ):
        RecordingPair(cam1, shorter)
    assert len(RecordingPair(cam1, shorter, require_equal_length=False)) == 7
    slower = _mraw(tmp_path, "slow", frames, fps=10_000)
    with pytest.raises(RecordingMismatchError, match="20000 fps and 10000 fps"):
        RecordingPair(cam1, slower)
    with pytest.raises(RecordingMismatchError, match="do not overlap with offset 12"):
        RecordingPair(cam1, _mraw(tmp_path, "cam2", frames), offset=12)
    stepped = open_recording(
        write_mraw(
            tmp_path / "step", frames, fps=20_000, header="cih", frame_step=3, timestamp=STAMP
        ).header
    )
    with pytest.raises(RecordingMismatchError, match="every 1 and every 3 frames"):
        RecordingPair.from_frame_numbers(cam1, stepped)


def test_the_registry_names_every_format_and_loads_its_reader():
    from aerodb.stereo.recordings import available_recording_formats, recording_format
    from aerodb.stereo.recordings.imageseq import ImageSequence, MultiPageTiff
    from aerodb.stereo.recordings.mraw import MrawRecording

    by_name = {f.name: f.load() for f in available_recording_formats()}
    assert by_name == {
        "mraw": MrawRecording,
        "multipage-tiff": MultiPageTiff,
        "image-sequence": ImageSequence,
    }
    assert recording_format("x/run.CIHX").name == "mraw"
    assert recording_format("x/cam1_*.tif").name == "image-sequence"
    assert recording_format("x/stack.tiff").name == "multipage-tiff"


def test_the_base_module_imports_no_format():
    """recordings.base is what every format imports; it must not import them back."""
    import ast
    from pathlib import Path

    import aerodb.stereo.recordings.base as base

    tree = ast.parse(Path(base.__file__).read_text(encoding="utf-8"))
    names = {
        n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module
    }
    assert not {m for m in names if m.startswith("aerodb.stereo.recordings")}
