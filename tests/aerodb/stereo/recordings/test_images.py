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
