"""Photron MRAW reader and writer: real sample files, round trips, the pyMRAW peer, errors."""

from __future__ import annotations

import datetime as dt
import pickle
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from aerodb.errors import (
    RecordingError,
    RecordingHeaderError,
    TruncatedRecordingError,
)
from aerodb.stereo.recordings import open_recording
from aerodb.stereo.recordings.mraw import (
    MrawRecording,
    pack_12bit,
    parse_cih,
    parse_cihx,
    read_photron_header,
    unpack_12bit,
    write_mraw,
)


def _peer():
    """pyMRAW, the peer reader (test extra): imported where a test needs it, so the tests
    that need only the project run without it and these fail loudly when it is missing."""
    import pyMRAW

    return pyMRAW

STAMP = dt.datetime(2024, 5, 6, 7, 8, 9)


@pytest.fixture(scope="module")
def mraw_dir(samples_dir: Path) -> Path:
    return samples_dir / "photron-mraw"


def _pymraw_video(header: Path) -> tuple[np.ndarray, dict]:
    """pyMRAW's reading of a recording (it warns on any effective depth but 12)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "Not 12bit image", UserWarning)
        images, cih = _peer().load_video(str(header))
    return np.asarray(images), cih


def _xml_value(path: Path, tag: str) -> str:
    """A tag's text straight from the raw .cihx bytes (independent of the parser)."""
    m = re.search(rf"<{tag}>([^<]*)</{tag}>".encode(), path.read_bytes())
    assert m, tag
    return m.group(1).decode()


def _cih_value(path: Path, key: str) -> str:
    m = re.search(rf"^{re.escape(key)} : (.*)$", path.read_text(), re.M)
    assert m, key
    return m.group(1).strip()


# ------------------------------------------------------------ real samples
def test_beam_sa_z_16bit_cihx_header(mraw_dir: Path) -> None:
    # values from PROVENANCE.md (FASTCAM SA-Z, 4 frames 1024x80, 16-bit, 12 effective,
    # 50,000 fps, shutter 1/200000 s) and checked against the raw XML text
    path = mraw_dir / "beam.cihx"
    rec = open_recording(path)
    assert isinstance(rec, MrawRecording)
    assert len(rec) == 4 == int(_xml_value(path, "totalFrame"))
    assert rec.frame_shape == (80, 1024)
    assert rec.shape == (4, 80, 1024)
    assert rec.bit_depth == 16 and rec.effective_bit_depth == 12
    assert rec.header.effective_bit_side == "Lower"
    assert rec.dtype == np.uint16
    assert rec.fps == 50_000.0 == float(_xml_value(path, "recordRate"))
    assert rec.shutter_s == pytest.approx(1 / 200_000, rel=1e-12)
    assert rec.shutter_s == pytest.approx(int(_xml_value(path, "shutterSpeedNsec")) * 1e-9)
    assert rec.start_frame == 0
    assert rec.header.camera_type == "FASTCAM SA-Z type 2100K-M-64GB"
    assert rec.metadata["recordInfo/recordRate"] == "50000"
    assert rec.info.data_path == mraw_dir / "beam.mraw"


def test_beam_pixels_equal_pymraw_and_raw_bytes(mraw_dir: Path) -> None:
    rec = open_recording(mraw_dir / "beam.cihx")
    ours = rec.frames(0, 4)
    peer, _ = _pymraw_video(mraw_dir / "beam.cihx")
    np.testing.assert_array_equal(ours, peer)
    raw = np.frombuffer((mraw_dir / "beam.mraw").read_bytes(), dtype="<u2")
    np.testing.assert_array_equal(rec.frame(2).ravel(), raw[2 * 80 * 1024 : 3 * 80 * 1024])
    assert ours.max() < 2**12  # 12 effective bits on the lower side


def test_ball_12bit_packed_header_and_pixels(mraw_dir: Path) -> None:
    # PROVENANCE.md: Nova S16, 15 frames 384x384, 12-bit packed, 30,000 fps, 1/50000 s
    path = mraw_dir / "ball_12bit.cihx"
    rec = open_recording(mraw_dir / "ball_12bit.mraw")  # opening by the data file
    assert rec.path == path
    assert (len(rec), *rec.frame_shape) == (15, 384, 384)
    assert rec.bit_depth == 12 == int(_xml_value(path, "bit"))
    assert rec.fps == 30_000.0
    assert rec.shutter_s == pytest.approx(1 / 50_000, rel=1e-12)
    assert rec.start_frame == int(_xml_value(path, "startFrame")) == 52
    peer = _peer().load_images(str(mraw_dir / "ball_12bit.mraw"), 384, 384, 15, 12, roll_axis=False)
    np.testing.assert_array_equal(rec.frames(0, 15), peer)
    # a range in the middle, unpacked alone, equals the same frames of the whole
    np.testing.assert_array_equal(rec.frames(6, 9), peer[6:9])
    np.testing.assert_array_equal(rec[-1], peer[-1])


def test_ball_12bit_unpacking_by_hand(mraw_dir: Path) -> None:
    # the first pixels of frame 5 decoded with plain integer arithmetic
    raw = (mraw_dir / "ball_12bit.mraw").read_bytes()
    fb = 384 * 384 * 3 // 2
    b = raw[5 * fb : 5 * fb + 30]
    expected = []
    for k in range(0, 30, 3):
        expected += [(b[k] << 4) | (b[k + 1] >> 4), ((b[k + 1] & 0x0F) << 8) | b[k + 2]]
    rec = open_recording(mraw_dir / "ball_12bit.cihx")
    np.testing.assert_array_equal(rec.frame(5).ravel()[:20], expected)


def test_sa_z_text_cih_header_only(mraw_dir: Path) -> None:
    # PROVENANCE.md: SA-Z .cih, 896x368, 60,000 fps, 1/800000 s, 12 of 677 frames
    path = mraw_dir / "sample_60k_16bit.cih"
    h = read_photron_header(path)
    assert h.kind == "cih"
    assert (h.width, h.height) == (896, 368)
    assert h.n_frames == 12
    assert h.fields["Original Total Frame"] == "677"
    assert h.fps == 60_000.0
    assert _cih_value(path, "Shutter Speed(s)") == "1/800000"
    assert h.shutter_s == pytest.approx(1 / 800_000, rel=1e-12)
    assert h.bit_depth == 16 and h.effective_bit_depth == 12
    assert h.start_frame == int(_cih_value(path, "Start Frame")) == 49300
    assert h.frame_step == int(_cih_value(path, "Save Step")) == 36
    assert h.camera_type == "FASTCAM SA-Z type 2100K-M-64GB"
    # later sections are kept under their title; a repeated section gets [2]
    assert h.fields["System Information/Memory"] == "262111MB RAM"  # line 214
    assert h.fields["System Information/Memory[2]"] == "16297MB RAM"  # line 335
    # no .mraw was shipped with it: a specific error naming the missing file
    with pytest.raises(TruncatedRecordingError, match=r"sample_60k_16bit\.mraw is missing"):
        MrawRecording(path)


def test_real_recording_pickles_without_its_memmap(mraw_dir: Path) -> None:
    rec = open_recording(mraw_dir / "beam.cihx")
    rec.frame(0)  # opens the map
    blob = pickle.dumps(rec)
    assert len(blob) < 100_000  # not the 655 kB of frames
    again = pickle.loads(blob)
    np.testing.assert_array_equal(again.frames(1, 3), rec.frames(1, 3))


# --------------------------------------------------------------- round trips
@pytest.fixture
def frames16(rng: np.random.Generator) -> np.ndarray:
    return rng.integers(0, 2**16, size=(5, 6, 10), dtype=np.uint16)


@pytest.mark.parametrize("header", ["cih", "cihx"])
@pytest.mark.parametrize("bits", [8, 12, 16])
def test_write_read_round_trip_bit_exact(
    tmp_path: Path, rng: np.random.Generator, bits: int, header: str
) -> None:
    dtype = np.uint8 if bits == 8 else np.uint16
    frames = rng.integers(0, 2**bits, size=(7, 6, 10)).astype(dtype)
    frames[0, 0, :2] = [0, 2**bits - 1]  # both extremes
    files = write_mraw(
        tmp_path / "rec",
        frames,
        bit_depth=bits,
        fps=20_000,
        shutter_s=5e-7,
        header=header,
        start_frame=-100,
        timestamp=STAMP,
    )
    assert files.mraw.stat().st_size == 7 * 6 * 10 * bits // 8
    rec = open_recording(files.header)
    assert rec.dtype == dtype
    assert (len(rec), *rec.frame_shape, rec.bit_depth) == (7, 6, 10, bits)
    assert rec.fps == 20_000.0
    assert rec.shutter_s == pytest.approx(5e-7, rel=1e-12)
    assert rec.start_frame == -100
    np.testing.assert_array_equal(rec.frames(0, 7), frames)
    np.testing.assert_array_equal(rec.frames(3, 5), frames[3:5])
    # pyMRAW reads what we wrote (header and pixels)
    peer, cih = _pymraw_video(files.header)
    np.testing.assert_array_equal(peer, frames)
    assert cih["Total Frame"] == 7 and cih["Image Width"] == 10 and cih["Color Bit"] == bits


def test_writer_streams_an_iterable_and_keeps_the_save_step(
    tmp_path: Path, frames16: np.ndarray
) -> None:
    files = write_mraw(
        tmp_path / "s.mraw",
        (f for f in frames16),
        bit_depth=16,
        fps=1000,
        header="cih",
        frame_step=4,
        start_frame=8,
        timestamp=STAMP,
    )
    assert files.header.suffix == ".cih"
    rec = open_recording(files.mraw)
    np.testing.assert_array_equal(rec.frames(0, 5), frames16)
    np.testing.assert_allclose(rec.times_s(0, 3), [8 / 1000, 12 / 1000, 16 / 1000])


def test_writer_is_reproducible_with_a_timestamp(tmp_path: Path, frames16: np.ndarray) -> None:
    a = write_mraw(tmp_path / "a", frames16, fps=1000, timestamp=STAMP)
    b = write_mraw(tmp_path / "b", frames16, fps=1000, timestamp=STAMP)
    assert a.header.read_bytes() == b.header.read_bytes()
    # the .cihx layout: 256-byte block, CIHX directory, XML at the offset it gives
    data = a.header.read_bytes()
    assert data.startswith(b"!!! This file can not be edited. !!!")
    assert data[256:260] == b"CIHX"
    offset = int.from_bytes(data[276:284], "little")
    assert data[offset:].startswith(b"<?xml")


def test_pack_unpack_12bit_inverse(rng: np.random.Generator) -> None:
    pix = rng.integers(0, 4096, size=1000)
    packed = pack_12bit(pix)
    assert packed.size == 1500
    np.testing.assert_array_equal(unpack_12bit(packed), pix)
    # high bits first: 0xABC, 0xDEF -> AB CD EF
    np.testing.assert_array_equal(pack_12bit([0xABC, 0xDEF]), [0xAB, 0xCD, 0xEF])
    with pytest.raises(ValueError, match="0 … 4095"):
        pack_12bit([0, 4096])
    with pytest.raises(ValueError, match="even number"):
        pack_12bit([1, 2, 3])
    with pytest.raises(ValueError, match="multiple of 3 bytes"):
        unpack_12bit(np.zeros(4, np.uint8))
    assert unpack_12bit(np.zeros(0, np.uint8)).size == 0


@pytest.mark.parametrize(
    ("kwargs", "frames", "match"),
    [
        ({"bit_depth": 10}, np.zeros((2, 4, 4), np.uint16), "bit_depth must be 8, 12 or 16"),
        ({"bit_depth": 12}, np.full((2, 4, 4), 4096, np.uint16), r"outside 0 … 4095"),
        ({"bit_depth": 8}, np.full((2, 4, 4), 300, np.uint16), r"outside 0 … 255"),
        ({}, np.zeros((2, 4, 4), float), "must be integers"),
        ({"bit_depth": 12}, np.zeros((2, 3, 3), np.uint16), "even pixel count"),
        ({"header": "cihx", "frame_step": 2}, np.zeros((2, 4, 4), np.uint16), "save-step"),
        ({}, np.zeros((0, 4, 4), np.uint16), "no frames"),
        ({"fps": 0}, np.zeros((2, 4, 4), np.uint16), "positive frame rate"),
    ],
)
def test_writer_refuses_bad_input(
    tmp_path: Path, kwargs: dict, frames: np.ndarray, match: str
) -> None:
    opts = {"fps": 1000.0, **kwargs}
    with pytest.raises(RecordingError, match=match):
        write_mraw(tmp_path / "bad", frames, **opts)
    assert not list(tmp_path.glob("bad.*"))  # nothing half written


def test_writer_refuses_frames_of_different_sizes(tmp_path: Path) -> None:
    frames = [np.zeros((4, 4), np.uint16), np.zeros((4, 6), np.uint16)]
    with pytest.raises(RecordingError, match=r"frame 1 is 6x4 px, the first was 4x4"):
        write_mraw(tmp_path / "bad", frames, fps=10)


# -------------------------------------------------------------------- errors
def test_truncated_data_is_a_specific_error(tmp_path: Path, frames16: np.ndarray) -> None:
    files = write_mraw(tmp_path / "t", frames16, fps=1000, header="cih")
    data = files.mraw.read_bytes()
    files.mraw.write_bytes(data[: len(data) - 7])  # 4 complete frames and a bit
    with pytest.raises(
        TruncatedRecordingError, match=r"t\.mraw.*shorter than the 600 bytes.*holds 4\.9"
    ):
        open_recording(files.header)
    rec = open_recording(files.header, allow_truncated=True)
    assert len(rec) == 4
    np.testing.assert_array_equal(rec.frames(0, 4), frames16[:4])
    files.mraw.write_bytes(data + b"\0" * 120)
    with pytest.raises(TruncatedRecordingError, match="longer than"):
        open_recording(files.header)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("\x00\x01binary", "binary content"),
        ("just some words\n", "expected 'Key : Value'"),
        (
            "Record Rate(fps) : 1000\nImage Width : 8\nImage Height : 8\nColor Bit : 16\n",
            "required field 'Total Frame' is missing",
        ),
        (
            "Record Rate(fps) : fast\nImage Width : 8\nImage Height : 8\nColor Bit : 16\n"
            "Total Frame : 2\n",
            r"line 1: field 'Record Rate\(fps\)': expected a number",
        ),
        (
            "Record Rate(fps) : 1000\nImage Width : 8\nImage Height : 8\nColor Bit : 24\n"
            "Total Frame : 2\nColor Type : Color\n",
            "colour type 'Color' is not supported",
        ),
        (
            "Record Rate(fps) : 1000\nImage Width : 8\nImage Height : 8\nColor Bit : 10\n"
            "Total Frame : 2\n",
            "bit depth 10 is not supported",
        ),
        (
            "Record Rate(fps) : 1000\nImage Width : 8\nImage Height : 8\nColor Bit : 8\n"
            "Total Frame : 2\nFile Format : TIFF\n",
            "saved as 'TIFF', not MRaw",
        ),
        (
            "Record Rate(fps) : 1000\nImage Width : 8\nImage Height : 8\nColor Bit : 8\n"
            "Total Frame : 2\nShutter Speed(s) : 1/0\n",
            "expected '1/N' or seconds",
        ),
    ],
)
def test_unreadable_cih_headers(text: str, match: str) -> None:
    with pytest.raises(RecordingHeaderError, match=match):
        parse_cih(text, "bad.cih")


def test_unreadable_cihx_headers(mraw_dir: Path) -> None:
    good = (mraw_dir / "beam.cihx").read_bytes()
    with pytest.raises(RecordingHeaderError, match="no XML document"):
        parse_cihx(good[:300], "cut.cihx")
    broken = good.replace(b"<recordRate>50000</recordRate>", b"<recordRate>50000</recordRat>")
    line = good[: good.find(b"<recordRate>")].count(b"\n") + 1
    with pytest.raises(RecordingHeaderError, match=rf"line {line}: the XML header does not parse"):
        parse_cihx(broken, "broken.cihx")
    missing = good.replace(b"<totalFrame>4</totalFrame>", b"")
    with pytest.raises(RecordingHeaderError, match="'frameInfo/totalFrame' is missing"):
        parse_cihx(missing, "missing.cihx")


def test_missing_header_and_missing_data(tmp_path: Path) -> None:
    (tmp_path / "orphan.mraw").write_bytes(b"\0" * 10)
    with pytest.raises(RecordingHeaderError, match=r"no header found next to the \.mraw"):
        open_recording(tmp_path / "orphan.mraw")
    with pytest.raises(RecordingHeaderError, match="header file not found"):
        MrawRecording(tmp_path / "nothing.cihx")
