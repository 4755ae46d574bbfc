import numpy as np
import pytest

from aerodb.errors import InputFileError
from aerodb.stereo.recordings.images import read_image, write_image


@pytest.mark.parametrize(
    ("dtype", "name"), [(np.uint8, "a.png"), (np.uint8, "a.tif"), (np.uint16, "a.tiff")]
)
def test_round_trip(tmp_path, dtype, name):
    img = (np.arange(48).reshape(6, 8) * 997 % np.iinfo(dtype).max).astype(dtype)
    back = read_image(write_image(tmp_path / name, img))
    assert back.dtype == dtype
    np.testing.assert_array_equal(back, img)


def test_reads_opencv_sample_as_grey(samples_dir):
    img = read_image(samples_dir / "opencv-stereo" / "left01.jpg")
    assert img.shape == (480, 640) and img.dtype == np.uint8


def test_bad_files(tmp_path):
    with pytest.raises(InputFileError, match="image file not found"):
        read_image(tmp_path / "none.png")
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not a png")
    with pytest.raises(InputFileError, match="bad.png: cannot decode image"):
        read_image(bad)
    with pytest.raises(ValueError, match="need a .tif/.tiff name"):
        write_image(tmp_path / "x.png", np.zeros((2, 2), np.uint16))


def test_one_decoder_for_stills_and_sequence_frames(tmp_path):
    """A colour still is converted to luminance (601 weights, as Pillow's "L"); the same
    file as a recording frame is refused (a frame's grey levels are the camera's)."""
    from PIL import Image

    from aerodb.errors import RecordingHeaderError
    from aerodb.stereo.recordings import ImageSequence
    from aerodb.stereo.recordings.images import decode_image

    rgb = np.zeros((4, 5, 3), np.uint8)
    rgb[..., 0], rgb[..., 1], rgb[..., 2] = 200, 100, 50
    path = tmp_path / "c.png"
    Image.fromarray(rgb).save(path)
    grey, bits = decode_image(path)
    expect = round(0.299 * 200 + 0.587 * 100 + 0.114 * 50)  # 124.25 -> 124
    assert bits == 8 and grey.shape == (4, 5) and (grey == expect).all()
    assert (read_image(path) == grey).all()
    with pytest.raises(RecordingHeaderError, match="colour image"):
        decode_image(path, colour="reject")
    with pytest.raises(RecordingHeaderError, match="expected one grey-level frame"):
        ImageSequence([path], fps=10.0).frame(0)
