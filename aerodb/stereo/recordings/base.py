"""Camera recordings: one lazy, frame-indexed interface for every format, and camera pairs.

A :class:`Recording` is a sequence of grey-level frames of one camera, read on
demand: nothing but the header is read when it is opened, frames are read (or
memory-mapped) when asked for, so a 20,000-frame 1024 × 1024 recording costs
no memory until it is used.  The formats live in their own modules and all
return a :class:`Recording`:

=====================================  ==============================================
source                                 format and class
=====================================  ==============================================
``x.cih``, ``x.cihx``, ``x.mraw``      Photron MRAW, 8-, 12-bit packed or 16-bit:
                                       :class:`~aerodb.stereo.recordings.mraw.MrawRecording`
folder, glob pattern                   TIFF or PNG image sequence (natural sort):
                                       :class:`~aerodb.stereo.recordings.imageseq.ImageSequence`
``x.tif``, ``x.tiff``                  multi-page TIFF (one frame per page):
                                       :class:`~aerodb.stereo.recordings.imageseq.MultiPageTiff`
=====================================  ==============================================

:func:`aerodb.stereo.recordings.open_recording` picks the class from the path
(the registry of :mod:`aerodb.stereo.recordings.registry`; this module imports
no format).  :class:`RecordingPair` pairs two cameras frame by frame.

Conventions
-----------
* Frames are indexed ``0 … len − 1`` in file order; ``frames(a, b)`` is the
  half-open range ``[a, b)`` and returns an ``(b − a, height, width)`` array.
* Pixel values are returned as stored: ``uint8`` for 8-bit data, ``uint16`` for
  12- and 16-bit data (12-bit packed MRAW is unpacked, not rescaled).
  ``bit_depth`` is the number of bits per stored pixel (8, 12 or 16),
  ``effective_bit_depth`` the number of significant bits (a Photron SA-Z
  records 12 significant bits in 16-bit words).
* ``start_frame`` is the camera's frame number of the first stored frame
  (Photron counts from the trigger; negative before it) and ``frame_step`` the
  number of camera frames between two stored frames ("Save Step").  The time
  of frame ``i`` is ``t = (start_frame + i·frame_step) / fps`` [s], i.e. from
  the trigger (:meth:`Recording.times_s`).
* Arrays returned by memory-mapped recordings are read-only views of the file;
  copy them to modify them.

A recording can be pickled (for a process pool): the open file handles and
memory maps are dropped and reopened on first use in the other process.
"""

from __future__ import annotations

import types
from abc import ABC, abstractmethod
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from aerodb.errors import (
    ArgumentError,
    ArgumentTypeError,
    FrameIndexError,
    RecordingError,
    RecordingMismatchError,
)

__all__ = [
    "Recording",
    "RecordingInfo",
    "RecordingPair",
]


@dataclass(frozen=True)
class RecordingInfo:
    """What is known of a recording without reading its frames.

    Attributes
    ----------
    path : Path
        The source that names the recording: the header (``.cih``/``.cihx``),
        the multi-page TIFF, the folder or the glob pattern.
    format : str
        ``"mraw"``, ``"tiff-sequence"``, ``"png-sequence"`` or ``"multipage-tiff"``.
    n_frames : int
        Number of stored frames.
    height, width : int
        Frame size [px].
    dtype : numpy.dtype
        Dtype of the frames returned (``uint8`` or ``uint16``, native byte order).
    bit_depth : int
        Bits per stored pixel (8, 12 or 16).
    effective_bit_depth : int
        Significant bits per pixel (≤ ``bit_depth``).
    fps : float or None
        Camera frame rate [1/s]; None when the source does not say.
    shutter_s : float or None
        Exposure time [s]; None when the source does not say.
    start_frame : int
        Camera frame number of the first stored frame.
    frame_step : int
        Camera frames between consecutive stored frames (≥ 1).
    metadata : Mapping[str, str]
        Every field of the header as text (read-only), e.g.
        ``"Record Rate(fps)"`` for a ``.cih`` or ``"recordInfo/recordRate"`` for
        a ``.cihx``.
    data_path : Path or None
        The file holding the pixels when it is not ``path`` (the ``.mraw``).
    """

    path: Path
    format: str
    n_frames: int
    height: int
    width: int
    dtype: np.dtype
    bit_depth: int
    effective_bit_depth: int
    fps: float | None = None
    shutter_s: float | None = None
    start_frame: int = 0
    frame_step: int = 1
    metadata: Mapping[str, str] = field(default_factory=dict)
    data_path: Path | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "metadata", types.MappingProxyType(dict(self.metadata)))
        object.__setattr__(self, "dtype", np.dtype(self.dtype))

    def __reduce__(self):
        # MappingProxyType does not pickle; rebuild from a plain dict.
        fields = {k: getattr(self, k) for k in self.__dataclass_fields__}
        fields["metadata"] = dict(self.metadata)
        return (_rebuild_info, (fields,))


def _rebuild_info(fields: dict[str, Any]) -> RecordingInfo:
    return RecordingInfo(**fields)


class Recording(ABC):
    """A lazy, frame-indexed recording of one camera (abstract base).

    Subclasses implement :meth:`_read` (and :meth:`_close` when they hold open
    files); everything else (indexing, ranges, chunks, times, pickling) is here.

    Examples
    --------
    >>> rec = open_recording("run12_cam1.cihx")            # doctest: +SKIP
    >>> len(rec), rec.frame_shape, rec.fps                 # doctest: +SKIP
    (20000, (1024, 1024), 20000.0)
    >>> for first, block in rec.chunks(256):               # doctest: +SKIP
    ...     process(block)                                 # (n, 1024, 1024) uint16
    """

    def __init__(self, info: RecordingInfo) -> None:
        self._info = info

    # ------------------------------------------------------------ properties
    @property
    def info(self) -> RecordingInfo:
        """Header values of the recording (:class:`RecordingInfo`)."""
        return self._info

    @property
    def path(self) -> Path:
        """The source path (header, TIFF file, folder or pattern)."""
        return self._info.path

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(n_frames, height, width)``."""
        return (self._info.n_frames, self._info.height, self._info.width)

    @property
    def frame_shape(self) -> tuple[int, int]:
        """``(height, width)`` [px]."""
        return (self._info.height, self._info.width)

    @property
    def dtype(self) -> np.dtype:
        """Dtype of the returned frames (``uint8`` or ``uint16``)."""
        return self._info.dtype

    @property
    def bit_depth(self) -> int:
        """Bits per stored pixel (8, 12 or 16)."""
        return self._info.bit_depth

    @property
    def effective_bit_depth(self) -> int:
        """Significant bits per pixel."""
        return self._info.effective_bit_depth

    @property
    def fps(self) -> float | None:
        """Camera frame rate [1/s], or None when unknown."""
        return self._info.fps

    @property
    def shutter_s(self) -> float | None:
        """Exposure time [s], or None when unknown."""
        return self._info.shutter_s

    @property
    def start_frame(self) -> int:
        """Camera frame number of the first stored frame."""
        return self._info.start_frame

    @property
    def frame_step(self) -> int:
        """Camera frames between consecutive stored frames."""
        return self._info.frame_step

    @property
    def metadata(self) -> Mapping[str, str]:
        """Every header field as text (read-only mapping)."""
        return self._info.metadata

    def __len__(self) -> int:
        return self._info.n_frames

    def __repr__(self) -> str:
        n, h, w = self.shape
        fps = "?" if self.fps is None else f"{self.fps:g}"
        return (
            f"{type(self).__name__}('{self.path}', {n} frames of {w}x{h} px, "
            f"{self.bit_depth}-bit, {fps} fps)"
        )

    # --------------------------------------------------------------- access
    def frame(self, index: int) -> NDArray:
        """Frame ``index`` (negative counts from the end) as an ``(h, w)`` array.

        Raises
        ------
        FrameIndexError
            If the index is outside the recording.
        """
        i = self._check_index(index)
        return self._read(i, i + 1)[0]

    def frames(self, start: int, stop: int) -> NDArray:
        """Frames ``start … stop − 1`` as an ``(stop − start, h, w)`` array.

        Parameters
        ----------
        start, stop : int
            Half-open range, ``0 ≤ start ≤ stop ≤ len(self)``.

        Raises
        ------
        FrameIndexError
            If the range is not inside the recording.
        """
        a, b = self._check_range(start, stop)
        if a == b:
            return np.empty((0, *self.frame_shape), dtype=self.dtype)
        return self._read(a, b)

    def __getitem__(self, key: int | slice) -> NDArray:
        if isinstance(key, slice):
            a, b, step = key.indices(len(self))
            if step == 1:
                return self.frames(a, max(a, b))
            idx = range(a, b, step)
            out = np.empty((len(idx), *self.frame_shape), dtype=self.dtype)
            for k, i in enumerate(idx):
                out[k] = self._read(i, i + 1)[0]
            return out
        if isinstance(key, (int, np.integer)):
            return self.frame(int(key))
        raise ArgumentTypeError(f"recording indices must be int or slice, not {type(key).__name__}")

    def __iter__(self) -> Iterator[NDArray]:
        for _, block in self.chunks(64):
            yield from block

    def chunks(
        self, size: int, start: int = 0, stop: int | None = None
    ) -> Iterator[tuple[int, NDArray]]:
        """Iterate over blocks of at most ``size`` consecutive frames.

        Parameters
        ----------
        size : int
            Frames per block (≥ 1); memory is bounded by one block.
        start, stop : int, optional
            Range of frames to cover (default: all).

        Yields
        ------
        first : int
            Index of the block's first frame.
        block : (n, h, w) ndarray
            The frames ``first … first + n − 1``.
        """
        if int(size) < 1:
            raise ArgumentError(f"chunk size must be >= 1, got {size!r}")
        a, b = self._check_range(start, len(self) if stop is None else stop)
        for first in range(a, b, int(size)):
            yield first, self._read(first, min(first + int(size), b))

    def frame_numbers(self, start: int = 0, stop: int | None = None) -> NDArray:
        """Camera frame numbers of frames ``start … stop − 1`` (int64)."""
        a, b = self._check_range(start, len(self) if stop is None else stop)
        return self.start_frame + np.arange(a, b, dtype=np.int64) * self.frame_step

    def times_s(self, start: int = 0, stop: int | None = None) -> NDArray:
        """Return the times [s] of frames ``start … stop − 1`` from the camera trigger.

        ``t = (start_frame + i·frame_step) / fps``.

        Raises
        ------
        RecordingError
            If the frame rate is unknown (image sequences: pass ``fps=``).
        """
        if self.fps is None:
            raise RecordingError(
                f"{self.path}: the frame rate is unknown, so frame times cannot be computed; "
                "open the recording with fps=<frames per second>"
            )
        return self.frame_numbers(start, stop) / float(self.fps)

    # --------------------------------------------------------- life cycle
    def close(self) -> None:
        """Release open files and memory maps (they reopen on the next read)."""
        self._close()

    def __enter__(self) -> Recording:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self._close()
        except Exception:  # at interpreter shutdown there may be nothing left to release
            pass

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for key in self._transient:
            state[key] = None
        return state

    #: attributes holding open handles: dropped when pickled, reopened lazily.
    _transient: tuple[str, ...] = ()

    # ---------------------------------------------------------- to override
    @abstractmethod
    def _read(self, start: int, stop: int) -> NDArray:
        """Frames ``[start, stop)`` with ``0 ≤ start < stop ≤ len``, shape (n, h, w)."""

    def _close(self) -> None:
        for key in self._transient:
            setattr(self, key, None)

    # -------------------------------------------------------------- checks
    def _check_index(self, index: int) -> int:
        n = len(self)
        try:
            i = int(index)
        except (TypeError, ValueError):
            raise ArgumentTypeError(f"frame index must be an integer, got {index!r}") from None
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise FrameIndexError(
                f"{self.path}: frame {index} is outside the recording (0 … {n - 1})"
            )
        return i

    def _check_range(self, start: int, stop: int) -> tuple[int, int]:
        n = len(self)
        a, b = int(start), int(stop)
        if not 0 <= a <= b <= n:
            raise FrameIndexError(
                f"{self.path}: frame range [{start}, {stop}) is not inside the recording "
                f"[0, {n}); expected 0 <= start <= stop <= {n}"
            )
        return a, b


class RecordingPair:
    """Two cameras' recordings paired by frame index.

    Pair frame ``j`` is frame ``cam1_start + j`` of camera 1 and frame
    ``cam1_start + j + offset`` of camera 2: a positive ``offset`` means
    camera 2's recording started ``offset`` frames earlier.  The pair covers
    the frames both cameras hold, ``len(pair)`` of them.

    Parameters
    ----------
    cam1, cam2 : Recording
        The two cameras (camera 1 defines the pair's times).
    offset : int, default 0
        Camera-2 frame index minus camera-1 frame index of the same instant.
    require_equal_length : bool, default True
        Refuse recordings with different frame counts (a sign of a wrong
        pairing); set False to pair the overlap of recordings of different length.

    Raises
    ------
    RecordingMismatchError
        Different frame sizes, frame rates (when both are known), frame counts
        (with ``require_equal_length``), or no overlap for this offset.  The
        message names both files and both values.
    """

    def __init__(
        self,
        cam1: Recording,
        cam2: Recording,
        offset: int = 0,
        *,
        require_equal_length: bool = True,
    ) -> None:
        self.cam1 = cam1
        self.cam2 = cam2
        self.offset = int(offset)
        names = f"camera 1 '{cam1.path}' and camera 2 '{cam2.path}'"
        if cam1.frame_shape != cam2.frame_shape:
            (h1, w1), (h2, w2) = cam1.frame_shape, cam2.frame_shape
            raise RecordingMismatchError(
                f"{names} have different frame sizes: {w1}x{h1} px and {w2}x{h2} px "
                "(width x height); both cameras must record the same image size"
            )
        if (
            cam1.fps is not None
            and cam2.fps is not None
            and not np.isclose(cam1.fps, cam2.fps, rtol=1e-9, atol=0.0)
        ):
            raise RecordingMismatchError(
                f"{names} have different frame rates: {cam1.fps:g} fps and {cam2.fps:g} fps; "
                "pairing by frame index needs synchronised cameras"
            )
        if require_equal_length and len(cam1) != len(cam2):
            raise RecordingMismatchError(
                f"{names} have different frame counts: {len(cam1)} and {len(cam2)}; "
                "check that they are the same run, or pass require_equal_length=False "
                "(and an offset) to pair their overlap"
            )
        self.cam1_start = max(0, -self.offset)
        stop = min(len(cam1), len(cam2) - self.offset)
        self._n = stop - self.cam1_start
        if self._n <= 0:
            raise RecordingMismatchError(
                f"{names} do not overlap with offset {self.offset}: "
                f"{len(cam1)} and {len(cam2)} frames"
            )

    @classmethod
    def from_frame_numbers(
        cls, cam1: Recording, cam2: Recording, *, require_equal_length: bool = False
    ) -> RecordingPair:
        """Pair two recordings by their camera frame numbers (``start_frame``).

        For cameras triggered together whose saved ranges differ, the offset is
        ``(cam1.start_frame − cam2.start_frame) / frame_step``.

        Raises
        ------
        RecordingMismatchError
            Different frame steps, or start frames that are not a whole number
            of steps apart.
        """
        if cam1.frame_step != cam2.frame_step:
            raise RecordingMismatchError(
                f"camera 1 '{cam1.path}' and camera 2 '{cam2.path}' save every "
                f"{cam1.frame_step} and every {cam2.frame_step} frames; cannot pair them"
            )
        diff = cam1.start_frame - cam2.start_frame
        if diff % cam1.frame_step:
            raise RecordingMismatchError(
                f"camera 1 '{cam1.path}' starts at frame {cam1.start_frame} and camera 2 "
                f"'{cam2.path}' at {cam2.start_frame}: not a whole number of save steps "
                f"({cam1.frame_step}) apart"
            )
        return cls(cam1, cam2, diff // cam1.frame_step, require_equal_length=require_equal_length)

    @property
    def cam2_start(self) -> int:
        """Camera-2 frame index of pair frame 0."""
        return self.cam1_start + self.offset

    @property
    def fps(self) -> float | None:
        """Frame rate [1/s] (camera 1's)."""
        return self.cam1.fps

    @property
    def frame_shape(self) -> tuple[int, int]:
        """``(height, width)`` of both cameras [px]."""
        return self.cam1.frame_shape

    def __len__(self) -> int:
        return self._n

    def __repr__(self) -> str:
        return (
            f"RecordingPair({self.cam1!r}, {self.cam2!r}, offset={self.offset}, {len(self)} pairs)"
        )

    def indices(self, j: int) -> tuple[int, int]:
        """Camera-1 and camera-2 frame indices of pair frame ``j``."""
        if not 0 <= int(j) < self._n:
            raise FrameIndexError(f"pair frame {j} is outside the pair (0 … {self._n - 1})")
        return self.cam1_start + int(j), self.cam2_start + int(j)

    def frame(self, j: int) -> tuple[NDArray, NDArray]:
        """Return the two frames of pair frame ``j``, each ``(h, w)``."""
        i1, i2 = self.indices(j)
        return self.cam1.frame(i1), self.cam2.frame(i2)

    def frames(self, start: int, stop: int) -> tuple[NDArray, NDArray]:
        """Pair frames ``[start, stop)``: two ``(n, h, w)`` arrays."""
        a, b = self._check_range(start, stop)
        return (
            self.cam1.frames(self.cam1_start + a, self.cam1_start + b),
            self.cam2.frames(self.cam2_start + a, self.cam2_start + b),
        )

    def chunks(
        self, size: int, start: int = 0, stop: int | None = None
    ) -> Iterator[tuple[int, NDArray, NDArray]]:
        """Iterate over blocks of at most ``size`` pair frames.

        Yields
        ------
        first : int
            Pair index of the block's first frame.
        block1, block2 : (n, h, w) ndarray
            The frames of camera 1 and camera 2.
        """
        if int(size) < 1:
            raise ArgumentError(f"chunk size must be >= 1, got {size!r}")
        a, b = self._check_range(start, self._n if stop is None else stop)
        for first in range(a, b, int(size)):
            f1, f2 = self.frames(first, min(first + int(size), b))
            yield first, f1, f2

    def times_s(self, start: int = 0, stop: int | None = None) -> NDArray:
        """Return the times [s] of pair frames ``[start, stop)`` (camera 1's clock)."""
        a, b = self._check_range(start, self._n if stop is None else stop)
        return self.cam1.times_s(self.cam1_start + a, self.cam1_start + b)

    def _check_range(self, start: int, stop: int) -> tuple[int, int]:
        a, b = int(start), int(stop)
        if not 0 <= a <= b <= self._n:
            raise FrameIndexError(
                f"pair frame range [{start}, {stop}) is not inside [0, {self._n})"
            )
        return a, b

    def close(self) -> None:
        """Close both recordings."""
        self.cam1.close()
        self.cam2.close()
