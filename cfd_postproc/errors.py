"""Exceptions of :mod:`cfd_postproc`.

Every error the package raises on bad input is a subclass of
:class:`CfdPostprocError` *and* of the matching built-in exception, so callers
can catch either.  Messages name the file (and line or field where there is
one), say what was expected and what to do.

Hierarchy::

    CfdPostprocError
    ├── FormatError (ValueError)            file content does not parse
    │   ├── TruncatedFileError              file ends early (or its last line is cut)
    │   ├── CountMismatchError              a declared count differs from what is there
    │   ├── EncodingError (UnicodeError)    a text file that is not UTF-8
    │   ├── CorruptDataError                base64, compression or a number is damaged
    │   └── ImplausibleValueError           a value outside the stated physical bounds
    ├── UnsupportedFormatError (ValueError) no reader for this file / format name
    ├── MissingFieldError (KeyError)        a required field/column is absent
    ├── NonFiniteDataError (ValueError)     NaN or inf in the data
    ├── UnknownPatchError (KeyError)        a patch/zone name that is not there
    ├── MissingConnectivityError (ValueError) integration needs faces or area vectors
    ├── OrientationError (ValueError)       inconsistent or inward face normals
    ├── ReferenceValueError (ValueError)    zero/negative reference area, length, q
    ├── InsufficientDataError (ValueError)  too few points/angles for a fit
    ├── ProfileError (ValueError)           profiles that cannot be combined
    └── CaseFileError (ValueError)          a case TOML with a missing/wrong key

:class:`OpenSurfaceWarning` is a warning, not an error: the pressure force on an
open surface depends on the reference pressure.
"""

from __future__ import annotations

from os import PathLike

__all__ = [
    "CaseFileError",
    "CfdPostprocError",
    "CorruptDataError",
    "CountMismatchError",
    "EncodingError",
    "FormatError",
    "ImplausibleValueError",
    "InsufficientDataError",
    "InvalidArgumentError",
    "MissingConnectivityError",
    "MissingFieldError",
    "NonFiniteDataError",
    "OpenSurfaceWarning",
    "OrientationError",
    "ProfileError",
    "ReferenceValueError",
    "TruncatedFileError",
    "UnknownPatchError",
    "UnsupportedFormatError",
]


class CfdPostprocError(Exception):
    """Base class of every error raised by :mod:`cfd_postproc`."""


class FormatError(CfdPostprocError, ValueError):
    """A file's content does not follow its format.

    Parameters
    ----------
    path : str or path-like
        The file.
    message : str
        What was found and what was expected.
    line : int, optional
        1-based line number of the offending line.
    text : str, optional
        The offending line (shortened to 120 characters in the message).
    hint : str, optional
        What the user can do about it.
    byte : int, optional
        0-based byte offset of the offending data (binary or encoded content).
    check : str, optional
        The name of the check that failed (``"declared count"``, ``"complete last
        line"``, ``"finite values"``, ``"bounds"``, ``"base64"``, ``"encoding"`` ...).
    """

    def __init__(
        self,
        path: str | PathLike[str] | None,
        message: str,
        *,
        line: int | None = None,
        text: str | None = None,
        hint: str | None = None,
        byte: int | None = None,
        check: str | None = None,
    ) -> None:
        self.path = None if path is None else str(path)
        self.line = line
        self.text = text
        self.hint = hint
        self.byte = byte
        self.check = check
        self.detail = message
        where = self.path if self.path is not None else "<input>"
        if line is not None:
            where = f"{where}, line {line}"
        if byte is not None:
            where = f"{where}, byte {byte}"
        msg = f"{where}: {message}" if check is None else f"{where}: {message} [check: {check}]"
        if text is not None:
            shown = text if len(text) <= 120 else text[:117] + "..."
            msg += f"\n    {shown!r}"
        if hint:
            msg += f"\n  {hint}"
        super().__init__(msg)

    def __reduce__(self):  # keep pickling (process pools) working
        return (
            _rebuild_format_error,
            (type(self), self.path, self.detail, self.line, self.text, self.hint, self.byte,
             self.check),
        )


def _rebuild_format_error(cls, path, detail, line, text, hint, byte=None, check=None):
    return cls(path, detail, line=line, text=text, hint=hint, byte=byte, check=check)


class TruncatedFileError(FormatError):
    """A file ends before its format says it should, or its last line is cut short."""


class CountMismatchError(FormatError):
    """A count the file declares (points, cells, rows, zone sizes) differs from its content."""


class EncodingError(FormatError, UnicodeError):
    """A text file that is not valid UTF-8 (the message names the byte and the fix)."""


class CorruptDataError(FormatError):
    """Damaged encoded content: bad base64, a compressed block that does not inflate to
    its declared size, or a number that does not parse strictly.
    """


class ImplausibleValueError(FormatError):
    """A value outside the physical bounds the reader states (coordinates, pressures,
    areas, force histories): a damaged file, not a result.
    """


class UnsupportedFormatError(CfdPostprocError, ValueError):
    """No reader handles this file or format name."""


class MissingFieldError(CfdPostprocError, KeyError):
    """A required field, column or array is absent."""

    def __str__(self) -> str:  # KeyError quotes its message; we want it plain
        return str(self.args[0]) if self.args else ""


class NonFiniteDataError(CfdPostprocError, ValueError):
    """NaN or infinite values where finite numbers are required."""


class UnknownPatchError(CfdPostprocError, KeyError):
    """A patch or zone name that the surface does not have."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class MissingConnectivityError(CfdPostprocError, ValueError):
    """The surface has neither faces nor face area vectors to integrate over."""


class OrientationError(CfdPostprocError, ValueError):
    """Face normals are inconsistent or point the wrong way."""


class ReferenceValueError(CfdPostprocError, ValueError):
    """A reference area, length, dynamic pressure or flow state is invalid."""


class InsufficientDataError(CfdPostprocError, ValueError):
    """Too few points, faces or angles for the requested computation."""


class ProfileError(CfdPostprocError, ValueError):
    """Profiles that cannot be used or combined as asked."""


class CaseFileError(CfdPostprocError, ValueError):
    """A case file with a missing, unknown or ill-typed key."""


class InvalidArgumentError(CfdPostprocError, ValueError):
    """An argument that is not valid: given to a reader (a time that is not there, a
    non-positive density, an unknown case type) or to a constructor (arrays of the wrong
    shape, connectivity that points past the points).
    """


class InvalidArgumentTypeError(InvalidArgumentError, TypeError):
    """An argument of the wrong type (or a write to a read-only mapping)."""


class MissingInputError(CfdPostprocError, FileNotFoundError):
    """A file or folder that is not there (the message names it)."""


class NotAFileError(CfdPostprocError, IsADirectoryError):
    """A folder where a file was expected."""


class MissingDependencyError(CfdPostprocError, ImportError):
    """An optional package a reader needs is not installed (the message says which)."""


class UnknownConfigurationError(CfdPostprocError, KeyError):
    """A configuration (variant) name that the study does not have."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class OpenSurfaceWarning(UserWarning):
    """The integrated surface is not closed: the result depends on ``p_ref``."""
