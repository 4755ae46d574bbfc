"""Reading a text file for the record readers, with the errors they share."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from aerodb.errors import IngestError, RecordFileError

__all__ = ["finite_number", "load_json", "read_text"]


def read_text(path: str | Path, *, encoding: str = "utf-8") -> str:
    """Return the text of a file; a missing, unreadable or non-UTF-8 file is a RecordFileError."""
    try:
        return Path(path).read_text(encoding=encoding)
    except OSError as exc:
        raise RecordFileError(path, f"cannot read: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise RecordFileError(path, f"not UTF-8 text ({exc.reason})") from None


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
