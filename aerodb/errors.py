"""Exceptions of :mod:`aerodb`.

One hierarchy for the whole package, rooted at :class:`AerodbError`; each class
also derives from the matching built-in exception so callers can catch either.
Messages name the file (line, key or field), say what was expected and what to
do next.

Hierarchy (sections are kept apart so each part of the package adds its own
subclasses under its own heading)::

    AerodbError
    ├── InputFileError (ValueError)         a file that does not parse (file, line)
    ├── ConfigError (ValueError)            a TOML/JSON key missing, unknown or ill-typed
    ├── StereoError                          stereo pipeline
    │   ├── CalibrationError (RuntimeError)
    │   ├── TriangulationError (ValueError)
    │   ├── RecordingError (ValueError)
    │   │   ├── RecordingHeaderError (+InputFileError)   .cih/.cihx/image that does not parse
    │   │   ├── TruncatedRecordingError (+InputFileError) data shorter/longer than the header says
    │   │   ├── FrameIndexError (IndexError)              frame outside the recording
    │   │   └── RecordingMismatchError                    two cameras that do not pair
    │   ├── LayoutError (ValueError)
    │   ├── PoseError (ValueError)                rigid-body fit input that cannot give a pose
    │   └── TrackingError (RuntimeError)
    ├── IdentificationError (ValueError)     free-oscillation fits
    │   └── FitConvergenceError (RuntimeError)
    ├── DatabaseError (RuntimeError)         coefficient database
    │   ├── SchemaError
    │   ├── ConcurrentWriteError             retry the write
    │   ├── UnknownRefError (KeyError)       commit/tag/time that does not resolve
    │   ├── VocabularyError (ValueError)     unknown coefficient name, unit, ...
    │   └── IngestError (ValueError)
    ├── RegressionFailure (AssertionError)   values drifted from a reference table
    └── WorkflowError (RuntimeError)         `aerodb run`
"""

from __future__ import annotations

from os import PathLike

__all__ = [
    "AerodbError",
    "CalibrationError",
    "ConcurrentWriteError",
    "ConfigError",
    "DatabaseError",
    "FitConvergenceError",
    "FrameIndexError",
    "IdentificationError",
    "IngestError",
    "InputFileError",
    "LayoutError",
    "PoseError",
    "RecordingError",
    "RecordingHeaderError",
    "RecordingMismatchError",
    "RegressionFailure",
    "SchemaError",
    "StereoError",
    "TrackingError",
    "TruncatedRecordingError",
    "TriangulationError",
    "UnknownRefError",
    "VocabularyError",
    "WorkflowError",
]


class AerodbError(Exception):
    """Base class of every error raised by :mod:`aerodb`."""


class InputFileError(AerodbError, ValueError):
    """A file that does not parse.

    Parameters
    ----------
    path : str or path-like or None
        The file.
    message : str
        What is wrong and what was expected.
    line : int, optional
        1-based line number.
    hint : str, optional
        What to do about it.
    """

    def __init__(
        self,
        path: str | PathLike[str] | None,
        message: str,
        *,
        line: int | None = None,
        hint: str | None = None,
    ) -> None:
        self.path = None if path is None else str(path)
        self.line = line
        self.hint = hint
        self.detail = message
        where = self.path or "<input>"
        if line is not None:
            where += f", line {line}"
        msg = f"{where}: {message}"
        if hint:
            msg += f"\n  {hint}"
        super().__init__(msg)

    def __reduce__(self):
        return (_rebuild_input_error, (type(self), self.path, self.detail, self.line, self.hint))


def _rebuild_input_error(cls, path, detail, line, hint):
    return cls(path, detail, line=line, hint=hint)


class ConfigError(AerodbError, ValueError):
    """A configuration file (TOML/JSON) with a missing, unknown or ill-typed key."""


# --------------------------------------------------------------------- stereo
class StereoError(AerodbError):
    """Base class of the stereo pipeline's errors."""


class CalibrationError(StereoError, RuntimeError):
    """Calibration impossible or failed (degenerate points, no convergence...)."""


class TriangulationError(StereoError, ValueError):
    """Triangulation input that cannot give 3-D points."""


class RecordingError(StereoError, ValueError):
    """A recording that cannot be read or paired."""


class RecordingHeaderError(RecordingError, InputFileError):
    """A recording header (``.cih``, ``.cihx``) or image file that does not parse.

    Raised for a file that is not a header at all, a field that is missing or
    ill-typed, or a pixel format that is not supported; the message names the
    file, the line or field and what was expected.
    """


class TruncatedRecordingError(RecordingError, InputFileError):
    """A data file whose size does not match the frame count and size of its header."""


class FrameIndexError(RecordingError, IndexError):
    """A frame index or range outside the recording."""


class RecordingMismatchError(RecordingError):
    """Two camera recordings that cannot be paired (frame size, count or rate differ)."""


class LayoutError(StereoError, ValueError):
    """A marker layout that cannot be used."""


class PoseError(StereoError, ValueError):
    """Input of the rigid-body (pose) fit that cannot give a pose (shapes, settings)."""


class TrackingError(StereoError, RuntimeError):
    """Marker detection/tracking that cannot proceed."""


# ------------------------------------------------------------- identification
class IdentificationError(AerodbError, ValueError):
    """A signal from which the coefficients cannot be identified."""


class FitConvergenceError(IdentificationError, RuntimeError):
    """A nonlinear fit that did not converge."""


# ------------------------------------------------------------------- database
class DatabaseError(AerodbError, RuntimeError):
    """Base class of the coefficient database's errors."""


class SchemaError(DatabaseError):
    """The database schema is missing, too new or cannot be migrated."""


class ConcurrentWriteError(DatabaseError):
    """Another writer holds the database; retry the write."""


class UnknownRefError(DatabaseError, KeyError):
    """A commit id, tag or time that resolves to no commit."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class VocabularyError(DatabaseError, ValueError):
    """A coefficient name, unit, normalisation or kind outside the vocabulary."""


class IngestError(DatabaseError, ValueError):
    """Data that cannot be ingested (conflicts, missing fields)."""


# ------------------------------------------------------- regression, workflow
class RegressionFailure(AerodbError, AssertionError):
    """Values outside the tolerance of a reference table."""


class WorkflowError(AerodbError, RuntimeError):
    """The study workflow cannot run."""
