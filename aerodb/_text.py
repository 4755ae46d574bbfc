"""Reading text inputs as UTF-8: the one place that decodes a text file of :mod:`aerodb`.

Every text input of the package (record files, calibration JSON, layout,
target and picks TOML, ``case.toml``, ``.cihx`` headers) is UTF-8.  A file that
is not gives an :class:`~aerodb.errors.InputFileError` (or the subclass the
caller passes) that names the file, the line and the byte offset of the first
byte that does not decode, and says how to fix it; never a raw
:class:`UnicodeDecodeError`.

A UTF-8 byte-order mark is accepted and dropped (spreadsheets write one).

For outputs, :func:`escape_controls` and :func:`first_line` make text safe to
show on a terminal, in a log line or a report: control characters become
visible escapes, so a message cannot forge a line or move the cursor.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

from aerodb.errors import InputFileError

__all__ = [
    "UTF8_HINT",
    "control_chars",
    "decode_utf8",
    "escape_controls",
    "first_line",
    "json_text",
    "read_utf8",
]

UTF8_HINT = (
    "save the file as UTF-8 (e.g. `iconv -f latin1 -t utf-8 FILE > FILE.utf8`), "
    "or re-write it with the tool that made it"
)
"""What to do about a file that is not UTF-8."""

_BOM = b"\xef\xbb\xbf"


def decode_utf8(
    data: bytes,
    path: str | os.PathLike[str] | None,
    *,
    what: str = "file",
    error: type[InputFileError] = InputFileError,
    offset: int = 0,
) -> str:
    """Decode ``data`` as UTF-8 (a leading byte-order mark dropped).

    Parameters
    ----------
    data : bytes
    path : path-like or None
        The file, for the message.
    what : str
        What the file is ("calibration file", "case file"), for the message.
    error : type
        :class:`~aerodb.errors.InputFileError` or a subclass of it to raise.
    offset : int
        Byte offset of ``data`` in the file (when ``data`` is a part of it), so
        that the position named is the file's.

    Raises
    ------
    InputFileError
        ``data`` is not UTF-8: the byte offset (0-based, in the file) and the
        line of the first undecodable byte are named.
    """
    body = data[3:] if data.startswith(_BOM) else data
    skip = len(data) - len(body)
    try:
        return body.decode("utf-8")
    except UnicodeDecodeError as exc:
        pos = offset + skip + exc.start
        line = data[: skip + exc.start].count(b"\n") + 1
        if offset:
            line = None  # the caller knows lines of the whole file, not of this part
        bad = body[exc.start : exc.start + 1]
        raise error(
            path,
            f"{what} is not UTF-8 text: byte 0x{bad.hex()} at byte offset {pos} "
            f"does not decode ({exc.reason})",
            line=line,
            hint=UTF8_HINT,
        ) from None


def read_utf8(
    path: str | os.PathLike[str],
    *,
    what: str = "file",
    error: type[InputFileError] = InputFileError,
) -> str:
    """Return the text of a UTF-8 file.

    Raises
    ------
    InputFileError
        (or ``error``) The file cannot be read (the OS's reason), or it is not
        UTF-8 (the byte offset and line named, see :func:`decode_utf8`).
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise error(p, f"cannot read the {what}: {exc.strerror or exc}") from None
    return decode_utf8(data, p, what=what, error=error)


# ---------------------------------------------------------------- output hygiene
_CONTROLS = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029]")


def control_chars(text: str, *, allow: str = "\t\n\r") -> list[str]:
    """The distinct control characters of ``text`` (C0, DEL, C1, U+2028/9) not in ``allow``."""
    return sorted({c for c in _CONTROLS.findall(text) if c not in allow})


def escape_controls(text: str, *, allow: str = "") -> str:
    """``text`` with its control characters (except those in ``allow``) as visible escapes.

    ``"a\\x1bb\\n"`` → ``"a\\\\x1bb\\\\n"``: what a terminal, a log line or a
    report shows instead of acting on the character.  Tab, newline and carriage
    return become ``\\\\t``, ``\\\\n``, ``\\\\r``; others ``\\\\xNN`` or ``\\\\uNNNN``.
    """

    def esc(m: re.Match[str]) -> str:
        c = m.group()
        if c in allow:
            return c
        named = {"\t": "\\t", "\n": "\\n", "\r": "\\r"}.get(c)
        if named:
            return named
        return f"\\x{ord(c):02x}" if ord(c) < 0x100 else f"\\u{ord(c):04x}"

    return _CONTROLS.sub(esc, text)


def json_text(doc: object, **kwargs: object) -> str:
    """``json.dumps(doc, ensure_ascii=False, allow_nan=False, **kwargs)``, safe to show.

    JSON escapes the C0 controls itself; DEL, the C1 controls (``\\x9b`` is a
    terminal's CSI) and the line separators U+2028/U+2029 are escaped here too
    (``\\u009b``), which reads back to the same string.
    """
    kwargs.setdefault("allow_nan", False)
    text = json.dumps(doc, ensure_ascii=False, **kwargs)  # type: ignore[arg-type]
    return _JSON_MORE.sub(lambda m: f"\\u{ord(m.group()):04x}", text)


_JSON_MORE = re.compile("[\x7f-\x9f\u2028\u2029]")


def first_line(text: str) -> str:
    """The first line of ``text`` (any line break ends it), control characters escaped."""
    line = re.split("\r\n|[\n\r\x0b\x0c\x1c-\x1e\x85\u2028\u2029]", text, maxsplit=1)[0]
    more = " …" if line != text.rstrip() and text.strip() != line.strip() else ""
    return escape_controls(line) + more
