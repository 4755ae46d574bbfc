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
    ├── ArgumentError (ValueError)          a function argument outside its domain
    │   └── ArgumentTypeError (TypeError)     an argument of the wrong type
    ├── UnknownNameError (KeyError)         a marker, camera, face or figure name not there
    ├── StereoError                          stereo pipeline
    │   ├── CameraModelError (ValueError)     camera parameters that make no camera
    │   ├── SyntheticRigError (ValueError)    renderer inputs that cannot be rendered
    │   ├── CalibrationError (RuntimeError)
    │   │   ├── CornerDetectionError          a face or board whose corners are not found
    │   │   ├── PicksError (ValueError)       picks outside the image / not matching the target
    │   │   ├── DegenerateGeometryError (ValueError)  coplanar or too few points, bad views
    │   │   ├── ImageSizeError (ValueError)   images of one camera with different sizes
    │   │   └── CalibrationConvergenceError   the Levenberg–Marquardt fit did not converge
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
    │   ├── IngestError (ValueError)
    │   │   └── RecordFileError (InputFileError)  a record file that does not parse (file, line)
    │   ├── DatabaseConnectionError          cannot open / reach the database
    │   ├── TagError (ValueError)            a tag name that is invalid or already taken
    │   ├── RevertConflictError              a revert that later commits have overtaken
    │   ├── IntegrityCheckError              the stored history fails its invariants
    │   └── CheckDataError (ValueError)      a DAVE-ML file whose checkData does not reproduce
    ├── RegressionFailure (AssertionError)   values drifted from a reference table
    └── WorkflowError (RuntimeError)         `aerodb run`
"""

from __future__ import annotations

from os import PathLike

__all__ = [
    "AerodbError",
    "ArgumentError",
    "ArgumentTypeError",
    "CalibrationError",
    "CameraModelError",
    "CalibrationConvergenceError",
    "CheckDataError",
    "ConcurrentWriteError",
    "ConfigError",
    "CornerDetectionError",
    "DatabaseConnectionError",
    "DatabaseError",
    "DegenerateGeometryError",
    "FitConvergenceError",
    "FrameIndexError",
    "IdentificationError",
    "ImageSizeError",
    "IngestError",
    "InputFileError",
    "IntegrityCheckError",
    "LayoutError",
    "PicksError",
    "PoseError",
    "RecordFileError",
    "RecordingError",
    "RecordingHeaderError",
    "RecordingMismatchError",
    "RegressionFailure",
    "RevertConflictError",
    "SchemaError",
    "StereoError",
    "SyntheticRigError",
    "TagError",
    "TrackingError",
    "TriangulationError",
    "TruncatedRecordingError",
    "UnknownNameError",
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


class ArgumentError(AerodbError, ValueError):
    """A function argument outside its domain (shape, range, value); the message names it."""


class ArgumentTypeError(ArgumentError, TypeError):
    """A function argument of the wrong type (e.g. an index that is not an integer)."""


class UnknownNameError(AerodbError, KeyError):
    """A name (marker, camera, face, figure) that is not in the collection asked.

    The message lists the names there are.  ``str()`` gives the message itself,
    not the quoted ``repr`` that :class:`KeyError` would give.
    """

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


# --------------------------------------------------------------------- stereo
class StereoError(AerodbError):
    """Base class of the stereo pipeline's errors."""


class CameraModelError(StereoError, ValueError):
    """Camera parameters that do not make a camera (shapes, a non-rotation, a bad distortion)."""


class SyntheticRigError(StereoError, ValueError):
    """Inputs of the synthetic renderers (body, markers, sensor, scene) that cannot be rendered."""


class CalibrationError(StereoError, RuntimeError):
    """Calibration impossible or failed (degenerate points, no convergence...)."""


class CornerDetectionError(CalibrationError):
    """Checkerboard corners not found (a face of the cube, a planar board)."""


class PicksError(CalibrationError, ValueError):
    """Picked extreme corners outside the image or not matching the target's faces."""


class DegenerateGeometryError(CalibrationError, ValueError):
    """Points that cannot determine a camera: coplanar for the DLT, fewer than 6, ..."""


class ImageSizeError(CalibrationError, ValueError):
    """Calibration images of one camera that differ in size."""


class CalibrationConvergenceError(CalibrationError):
    """The Levenberg–Marquardt refinement did not converge."""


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


class RecordFileError(InputFileError, IngestError):
    """A record file (CSV, TOML, JSON, DAVE-ML) that does not parse; names the file and line."""


class DatabaseConnectionError(DatabaseError):
    """The database cannot be opened or reached (missing file, driver, server)."""


class TagError(DatabaseError, ValueError):
    """A tag name that is not allowed or already taken (tags never move)."""


class RevertConflictError(DatabaseError):
    """A revert whose values were changed again by later commits."""


class IntegrityCheckError(DatabaseError):
    """The stored history violates one of its invariants (see ``Database.verify``)."""


class CheckDataError(DatabaseError, ValueError):
    """A DAVE-ML file whose embedded ``checkData`` is not reproduced by its tables."""


# ------------------------------------------------------- regression, workflow
class RegressionFailure(AerodbError, AssertionError):
    """Values outside the tolerance of a reference table."""


class WorkflowError(AerodbError, RuntimeError):
    """The study workflow cannot run."""
