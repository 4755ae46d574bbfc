"""Fluent XY plot files (Plots > XY Plot > Write to File)::

    (title "Static Pressure")
    (labels "Position" "Static Pressure")

    ((xy/key/label "wall-body")
    0.000000	-1234.5
    ...
    )

One block per surface or zone; each becomes a :class:`Profile` labelled with
the block's key label, in the file's order (Fluent writes face or node order:
use :meth:`Profile.sorted`).  Tabs or spaces, CRLF line ends and labels with
spaces are accepted; gzip too.

Units and kind: Fluent writes its display units, assumed SI (Pa, m); "Static
Pressure" is gauge (relative to the operating pressure, given by
``operating_pressure`` when known), "Absolute Pressure" absolute.  The x label
gives the coordinate: ``X``/``Y``/``Z`` or ``x-coordinate``... -> that axis,
anything else (``Position``, curve length) -> ``"distance"``.
"""

from __future__ import annotations

import os
import re
import shlex

from ..errors import FormatError, MissingFieldError, TruncatedFileError
from ..surface import Profile, SourceInfo
from ._common import check_file, parse_rows, read_text, require_complete_last_line

__all__ = ["read_xy"]

_BLOCK_RE = re.compile(r'^\(\(xy/key/label\s+"(.*)"\s*\)\s*$')


def _coordinate(label: str) -> str:
    s = label.strip().lower()
    for c in ("x", "y", "z"):
        if s in (c, f"{c}-coordinate", f"{c} coordinate", f"{c} (m)", f"{c}-coordinate (m)"):
            return c
    return "distance"


def read_xy(
    path: str | os.PathLike[str],
    *,
    pressure_field: str | None = None,
    operating_pressure: float | None = None,
) -> list[Profile]:
    """All curves of a Fluent XY file as Profiles.

    Parameters
    ----------
    path : path-like
        The ``.xy`` file.
    pressure_field : str, optional
        Expected y label (e.g. ``"Static Pressure"``); a different label raises
        :class:`MissingFieldError`.  Default: whatever the file plots.
    operating_pressure : float, optional
        Fluent's operating pressure [Pa] for gauge quantities.
    """
    p = check_file(path)
    text = read_text(p)
    lines = text.splitlines()
    title = ""
    labels: list[str] = []
    blocks: list[tuple[str, int, list[tuple[int, str]]]] = []
    current: tuple[str, int, list[tuple[int, str]]] | None = None
    for i, raw in enumerate(lines):
        ln = raw.strip()
        if not ln:
            continue
        if current is None:
            if ln.startswith("(title"):
                title = _quoted(ln, p, i + 1)[0] if '"' in ln else ""
            elif ln.startswith("(labels"):
                labels = _quoted(ln, p, i + 1)
            elif ln.startswith("((xy/key/label"):
                m = _BLOCK_RE.match(ln)
                if m is None:
                    raise FormatError(p, "bad curve header", line=i + 1, text=raw)
                current = (m.group(1), i + 1, [])
            else:
                raise FormatError(
                    p, "expected (title ...), (labels ...) or ((xy/key/label ...)",
                    line=i + 1, text=raw,
                )
        elif ln == ")":
            blocks.append(current)
            current = None
        else:
            current[2].append((i + 1, ln))
    if current is not None:
        raise TruncatedFileError(
            p, f"curve {current[0]!r} (from line {current[1]}) has no closing ')'",
            line=len(lines), hint="the file was cut off", check="closing parenthesis",
        )
    require_complete_last_line(text, p)
    if not blocks:
        raise FormatError(p, "no ((xy/key/label ...) curve found", hint="is it a Fluent XY file?")
    xlabel = labels[0] if labels else "Position"
    ylabel = labels[1] if len(labels) > 1 else title
    if pressure_field is not None and pressure_field.lower() not in (
        ylabel.lower(), title.lower()
    ):
        raise MissingFieldError(
            f"{p}: the file plots {ylabel!r}, not {pressure_field!r}"
        )
    absolute = "absolute" in ylabel.lower()
    kind = "absolute" if absolute else "gauge"
    offset = 0.0 if absolute or operating_pressure is None else float(operating_pressure)
    meta = {"title": title, "labels": labels, "units": "Fluent display units (assumed SI)"}
    if not absolute:
        meta["pressure_note"] = (
            "gauge, relative to Fluent's operating pressure"
            + ("" if operating_pressure is not None else " (unknown: pass operating_pressure=)")
        )
    columns = [_coordinate(xlabel), "pressure" if "pressure" in ylabel.lower() else ylabel]
    out = []
    for name, line, rows in blocks:
        arr = parse_rows(rows, p, ncols=2, what="columns (x y)", names=columns) if rows else None
        if arr is None:
            raise FormatError(p, f"curve {name!r} has no points", line=line)
        src = SourceInfo(p, "fluent-xy", None, "ANSYS Fluent", meta)
        out.append(
            Profile(
                x=arr[:, 0], pressure=arr[:, 1], label=name, coordinate=_coordinate(xlabel),
                pressure_kind=kind, pressure_offset=offset, source=src,  # type: ignore[arg-type]
            )
        )
    return out


def _quoted(line: str, path, lineno: int) -> list[str]:
    try:
        return shlex.split(line.strip()[1:-1])[1:]
    except ValueError as exc:
        raise FormatError(path, f"bad quoting ({exc})", line=lineno, text=line) from exc
