"""Single still images (calibration views, rendered frames): read and write.

Reads PNG, JPEG, BMP (Pillow) and TIFF (tifffile) as a 2-D grey array of
their own integer dtype; colour images are converted to luminance.  Writes
8-bit images as PNG or TIFF and 12/16-bit images as 16-bit TIFF (12-bit data
in the low bits, as high-speed cameras store them).  Recordings (MRAW,
multi-page TIFF) are read by :mod:`aerodb.stereo.recordings.base`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from aerodb.errors import InputFileError

__all__ = ["read_image", "write_image"]

_TIFF = (".tif", ".tiff")


def read_image(path: str | os.PathLike[str]) -> NDArray:
    """Read one grey image.

    Parameters
    ----------
    path : path-like
        PNG, JPEG, BMP or TIFF file.

    Returns
    -------
    (H, W) ndarray
        The pixel values in the file's dtype (uint8, uint16, float).

    Raises
    ------
    InputFileError
        Missing, unreadable or not a single 2-D image.
    """
    p = Path(path)
    if not p.is_file():
        raise InputFileError(p, "image file not found")
    try:
        if p.suffix.lower() in _TIFF:
            import tifffile

            img = tifffile.imread(p)
        else:
            from PIL import Image

            with Image.open(p) as im:
                if im.mode not in ("L", "I;16", "I", "F"):
                    im = im.convert("L")
                img = np.array(im)
    except Exception as exc:  # any decoder failure is a bad file
        raise InputFileError(p, f"cannot decode image: {exc}") from exc
    if img.ndim == 3 and img.shape[-1] in (3, 4):
        img = (img[..., :3] @ np.array([0.299, 0.587, 0.114])).astype(img.dtype)
    if img.ndim != 2:
        raise InputFileError(
            p,
            f"expected one 2-D grey image, got an array of shape {img.shape}",
            hint="split multi-page files into single frames",
        )
    return img


def write_image(path: str | os.PathLike[str], image: NDArray) -> Path:
    """Write one grey image (uint8 → PNG or TIFF by suffix, uint16 → TIFF)."""
    p = Path(path)
    img = np.asarray(image)
    if img.ndim != 2 or img.dtype not in (np.uint8, np.uint16):
        msg = f"write_image: expected a 2-D uint8 or uint16 image, got {img.dtype} {img.shape}"
        raise ValueError(msg)
    p.parent.mkdir(parents=True, exist_ok=True)
    if p.suffix.lower() in _TIFF:
        import tifffile

        tifffile.imwrite(p, img)
    elif img.dtype == np.uint8:
        from PIL import Image

        Image.fromarray(img).save(p)
    else:
        msg = f"write_image: {img.dtype} images need a .tif/.tiff name, got {p.name}"
        raise ValueError(msg)
    return p
