"""Reading a text file for the record readers, with the errors they share.

The decoding is :func:`aerodb._text.read_utf8` (one UTF-8 policy for every text
input of the package); here its errors are :class:`~aerodb.errors.RecordFileError`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from aerodb._text import read_utf8
from aerodb.errors import IngestError, RecordFileError

__all__ = ["finite_number", "load_json", "read_text"]


def read_text(path: str | Path) -> str:
    """Return the text of a UTF-8 file (a byte-order mark dropped).

    A missing, unreadable or non-UTF-8 file is a RecordFileError; the latter
    names the byte offset and the line of the first byte that does not decode.
    """
    return read_utf8(path, what="record file", error=RecordFileError)


def load_json(path: str | Path) -> Any:
    """Parse a JSON file; invalid JSON is a RecordFileError naming the line."""
    text = read_text(path)
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise RecordFileError(path, f"invalid JSON: {exc.msg}", line=exc.lineno) from None


def finite_number(raw: Any, where: str, what: str) -> float | None:
    """``raw`` as a finite float (``None`` stays ``None``); anything else is an IngestError."""
    if raw is None:
        return None
    try:
        x = float(raw)
    except (TypeError, ValueError):
        raise IngestError(f"{where}: {what} must be a number, got {raw!r}") from None
    if not math.isfinite(x):
        raise IngestError(f"{where}: {what} is not finite")
    return x
