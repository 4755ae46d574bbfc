"""TIFF/PNG image sequences and multi-page TIFF: round trips, peers (OpenCV, tifffile), errors."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest
import tifffile
from PIL import Image

from aerodb.errors import RecordingError, RecordingHeaderError
from aerodb.stereo.recordings import open_recording
from aerodb.stereo.recordings.imageseq import (
    ImageSequence,
    MultiPageTiff,
    natural_key,
    write_image_sequence,
    write_multipage_tiff,
)


@pytest.fixture(params=[np.uint8, np.uint16], ids=["8bit", "16bit"])
def frames(request: pytest.FixtureRequest, rng: np.random.Generator) -> np.ndarray:
    dtype = request.param
    out = rng.integers(0, np.iinfo(dtype).max, size=(12, 9, 14), endpoint=True).astype(dtype)
    out[0, 0, 0], out[0, 0, 1] = 0, np.iinfo(dtype).max
    return out


def _cv2():
    """OpenCV, the peer writer and reader (test extra), imported where a test needs it."""
    import cv2

    return cv2


def test_natural_sort() -> None:
    names = ["f_10.tif", "f_2.tif", "f_1.tif", "F_3.tif"]
    assert sorted(names, key=natural_key) == ["f_1.tif", "f_2.tif", "F_3.tif", "f_10.tif"]


@pytest.mark.parametrize("fmt", ["tif", "png"])
def test_sequence_round_trip_bit_exact(tmp_path: Path, frames: np.ndarray, fmt: str) -> None:
    # unpadded numbers: lexical order would put frame 10 before frame 2
    files = write_image_sequence(frames, tmp_path / "seq", fmt=fmt, prefix="cam1_", digits=1)
    assert files[10].name == f"cam1_10.{fmt}"
    for source in (tmp_path / "seq", str(tmp_path / "seq" / f"cam1_*.{fmt}")):
        rec = open_recording(source, fps=20_000, shutter_s=5e-7)
        assert isinstance(rec, ImageSequence)
        assert rec.files == tuple(files)
        assert rec.shape == frames.shape and rec.dtype == frames.dtype
        assert rec.bit_depth == 8 * frames.dtype.itemsize
        assert rec.info.format == f"{'tiff' if fmt == 'tif' else 'png'}-sequence"
        np.testing.assert_array_equal(rec.frames(0, 12), frames)
        np.testing.assert_array_equal(rec.frames(9, 12), frames[9:])
        assert rec.fps == 20_000 and rec.shutter_s == 5e-7


@pytest.mark.parametrize("fmt", ["tif", "png"])
def test_sequence_files_written_by_opencv(tmp_path: Path, frames: np.ndarray, fmt: str) -> None:
    # a peer writer: files written by OpenCV read back identically ...
    for k, f in enumerate(frames):
        assert _cv2().imwrite(str(tmp_path / f"img{k:03d}.{fmt}"), f)
    rec = ImageSequence(tmp_path)
    np.testing.assert_array_equal(rec[:], frames)
    # ... and ours read identically by OpenCV
    mine = write_image_sequence(frames, tmp_path / "ours", fmt=fmt)
    for k, p in enumerate(mine):
        np.testing.assert_array_equal(_cv2().imread(str(p), _cv2().IMREAD_UNCHANGED), frames[k])


def test_multipage_tiff_round_trip_and_metadata(tmp_path: Path, frames: np.ndarray) -> None:
    path = write_multipage_tiff(
        frames, tmp_path / "stack.tif", fps=20_000.0, shutter_s=1e-6, start_frame=-40
    )
    rec = open_recording(path)
    assert isinstance(rec, MultiPageTiff)
    assert rec.shape == frames.shape
    assert (rec.fps, rec.shutter_s, rec.start_frame) == (20_000.0, 1e-6, -40)
    np.testing.assert_array_equal(rec.frames(0, 12), frames)
    np.testing.assert_array_equal(rec.frames(5, 7), frames[5:7])
    assert isinstance(rec._mm, np.memmap)  # contiguous: memory-mapped
    # the peer: tifffile reads the pages back as written
    np.testing.assert_array_equal(tifffile.imread(path), frames)
    np.testing.assert_allclose(rec.times_s(0, 2), [-40 / 20_000, -39 / 20_000])
    again = pickle.loads(pickle.dumps(rec))
    assert again._mm is None
    np.testing.assert_array_equal(again[3], frames[3])


def test_multipage_tiff_compressed_and_separate_pages(tmp_path: Path, frames: np.ndarray) -> None:
    comp = tmp_path / "zlib.tif"
    tifffile.imwrite(comp, frames, compression="zlib")
    rec = MultiPageTiff(comp, fps=100)
    np.testing.assert_array_equal(rec.frames(2, 8), frames[2:8])
    assert rec._mm is None  # not mappable: decoded page by page
    rec.close()
    pages = tmp_path / "pages.tif"
    with tifffile.TiffWriter(pages) as tw:
        for f in frames:
            tw.write(f, contiguous=False, metadata=None)
    rec = MultiPageTiff(pages)
    assert rec.fps is None
    np.testing.assert_array_equal(rec[:], frames)
    np.testing.assert_array_equal(rec[4], frames[4])


def test_lzw_multipage_tiff_written_by_opencv(tmp_path: Path, frames: np.ndarray) -> None:
    # OpenCV writes LZW; tifffile decodes it only with imagecodecs, so Pillow steps in
    path = tmp_path / "cv.tif"
    assert _cv2().imwritemulti(str(path), list(frames))
    rec = MultiPageTiff(path)
    assert rec.shape == frames.shape
    np.testing.assert_array_equal(rec.frames(3, 9), frames[3:9])


def test_imagej_frame_interval_gives_fps(tmp_path: Path, frames: np.ndarray) -> None:
    path = tmp_path / "ij.tif"
    tifffile.imwrite(path, frames, imagej=True, metadata={"axes": "TYX", "finterval": 1 / 50})
    assert MultiPageTiff(path).fps == pytest.approx(50.0)


def test_numbering_gap_is_refused(tmp_path: Path, frames: np.ndarray) -> None:
    files = write_image_sequence(frames[:5], tmp_path)
    files[2].unlink()
    with pytest.raises(RecordingError, match=r"frame_000001\.tif → frame_000003\.tif"):
        ImageSequence(tmp_path)
    assert len(ImageSequence(tmp_path, check_numbering=False)) == 4


def test_constant_step_numbering_is_accepted(tmp_path: Path, frames: np.ndarray) -> None:
    for k in range(4):
        tifffile.imwrite(tmp_path / f"c_{10 * k:04d}.tif", frames[k])
    rec = ImageSequence(tmp_path, frame_step=10)
    np.testing.assert_array_equal(rec[:], frames[:4])
    np.testing.assert_array_equal(rec.frame_numbers(), [0, 10, 20, 30])


def test_sequence_errors(tmp_path: Path, frames: np.ndarray) -> None:
    with pytest.raises(RecordingError, match="no image files"):
        ImageSequence(tmp_path)
    with pytest.raises(RecordingError, match="no file matches"):
        ImageSequence(str(tmp_path / "*.tif"))
    write_image_sequence(frames[:2], tmp_path, fmt="tif")
    write_image_sequence(frames[:2], tmp_path, fmt="png")
    with pytest.raises(RecordingError, match=r"both TIFF \(2\) and PNG \(2\)"):
        ImageSequence(tmp_path)
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(RecordingError, match=r"non-image files such as notes\.txt"):
        ImageSequence(str(tmp_path / "*"))


def test_frame_of_another_size_names_the_file(tmp_path: Path, frames: np.ndarray) -> None:
    write_image_sequence(frames[:3], tmp_path)
    tifffile.imwrite(tmp_path / "frame_000003.tif", frames[3, :5])
    rec = ImageSequence(tmp_path)
    np.testing.assert_array_equal(rec.frames(0, 3), frames[:3])
    with pytest.raises(RecordingHeaderError, match=r"frame_000003\.tif: frame 3 is 14x5 px"):
        rec.frame(3)


def test_colour_and_float_images_are_refused(tmp_path: Path) -> None:
    Image.fromarray(np.zeros((4, 5, 3), np.uint8)).save(tmp_path / "rgb.png")
    with pytest.raises(RecordingHeaderError, match=r"rgb\.png: expected one grey-level frame"):
        ImageSequence([tmp_path / "rgb.png"])
    tifffile.imwrite(tmp_path / "f.tif", np.zeros((4, 5), np.float32))
    with pytest.raises(RecordingHeaderError, match="pixel type float32 is not supported"):
        ImageSequence([tmp_path / "f.tif"])
    with pytest.raises(RecordingHeaderError, match="pixel type float32"):
        MultiPageTiff(tmp_path / "f.tif")
    (tmp_path / "junk.tif").write_bytes(b"not a tiff at all")
    with pytest.raises(RecordingHeaderError, match=r"junk\.tif: cannot read the TIFF"):
        MultiPageTiff(tmp_path / "junk.tif")
    with pytest.raises(RecordingHeaderError, match=r"junk\.tif: cannot decode image"):
        ImageSequence([tmp_path / "junk.tif"])
    with pytest.raises(RecordingHeaderError, match="TIFF file not found"):
        MultiPageTiff(tmp_path / "absent.tif")
