"""The registry of recording formats and :func:`open_recording`.

One entry per format, in the style of :mod:`cfd_postproc.io`: the name, what
it reads, how a source is recognised and ``"module:Class"`` of its reader,
imported on first use (so :mod:`aerodb.stereo.recordings.base` imports no
format, and opening an MRAW file never imports the TIFF stack).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from aerodb.errors import RecordingError
from aerodb.stereo.recordings.base import Recording

__all__ = ["RecordingFormat", "available_recording_formats", "open_recording", "recording_format"]

_GLOB_CHARS = frozenset("*?[")


@dataclass(frozen=True)
class RecordingFormat:
    """One entry of the registry.

    Attributes
    ----------
    name : str
        Format name.
    description : str
        Which sources, one line.
    reader : str
        ``"module:Class"`` inside :mod:`aerodb.stereo.recordings`; the class
        takes the source and the reader's options.
    extensions : tuple of str
        File-name endings (lower case) that select the format.
    sequence : bool
        The format of folders and glob patterns (frames one per file).
    wrap_list : bool
        The reader takes a list of files, so a single file is passed as ``[path]``.
    """

    name: str
    description: str
    reader: str
    extensions: tuple[str, ...] = ()
    sequence: bool = False
    wrap_list: bool = False

    def load(self) -> Callable[..., Recording]:
        """The reader class."""
        mod, cls = self.reader.split(":")
        return getattr(importlib.import_module(f"aerodb.stereo.recordings.{mod}"), cls)


_REGISTRY: dict[str, RecordingFormat] = {
    f.name: f
    for f in (
        RecordingFormat(
            "mraw",
            "Photron MRAW, 8-, 12-bit packed or 16-bit, with its .cih/.cihx header",
            "mraw:MrawRecording",
            (".cih", ".cihx", ".mraw"),
        ),
        RecordingFormat(
            "multipage-tiff",
            "multi-page TIFF, one frame per page",
            "imageseq:MultiPageTiff",
            (".tif", ".tiff"),
        ),
        RecordingFormat(
            "image-sequence",
            "a folder or glob pattern of .tif/.tiff/.png frames (one PNG alone is one frame)",
            "imageseq:ImageSequence",
            (".png",),
            sequence=True,
            wrap_list=True,
        ),
    )
}


def available_recording_formats() -> list[RecordingFormat]:
    """The registered formats, in the order :func:`recording_format` tries them."""
    return list(_REGISTRY.values())


def recording_format(source: str | Path) -> RecordingFormat:
    """The format of a source: a folder or glob pattern is a sequence, else by extension.

    Raises
    ------
    RecordingError
        Unknown extension; the message lists the supported ones.
    """
    path = Path(source)
    if _GLOB_CHARS & set(path.name) or path.is_dir():
        return next(f for f in _REGISTRY.values() if f.sequence)
    ext = path.suffix.lower()
    for f in _REGISTRY.values():
        if ext in f.extensions:
            return f
    supported = "; ".join(
        f"{'/'.join(f.extensions)}: {f.description}" for f in _REGISTRY.values()
    )
    raise RecordingError(
        f"{source}: unknown recording format {ext or '(no extension)'!r}; supported: {supported}"
    )


def open_recording(source: str | Path, **options: Any) -> Recording:
    """Open a recording, choosing the format from the path.

    Parameters
    ----------
    source : str or Path
        ``.cih``/``.cihx``/``.mraw`` (Photron MRAW), ``.tif``/``.tiff`` (multi-page
        TIFF), a folder of TIFF or PNG frames, or a glob pattern such as
        ``"run12/cam1_*.tif"``.
    **options
        Passed to the format's class (e.g. ``fps=`` for image sequences,
        ``allow_truncated=`` for MRAW).

    Returns
    -------
    Recording

    Raises
    ------
    RecordingError
        Unknown extension (the message lists those supported) or a missing file.
    """
    fmt = recording_format(source)
    cls = fmt.load()
    path = Path(source)
    if fmt.sequence and (_GLOB_CHARS & set(path.name) or path.is_dir()):
        return cls(str(source), **options)
    return cls([path] if fmt.wrap_list else path, **options)
