"""A report written three ways: self-contained HTML, figures as PNG and SVG, Markdown.

:class:`Report` collects headings, paragraphs, tables (DataFrames) and
matplotlib figures in order; :meth:`Report.write` saves

* ``index.html``: one file, figures embedded as base64 PNG, no external links;
* ``figures/<name>.png`` and ``figures/<name>.svg``;
* ``summary.md``: the same text and tables, figures linked.

The write is atomic per file (written to a temporary name, then renamed).
"""

from __future__ import annotations

import base64
import html
import io
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.figure import Figure

from aerodb._text import escape_controls
from aerodb.errors import ArgumentError

__all__ = ["Report"]

_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.45; }
h1 { border-bottom: 2px solid #446; padding-bottom: .2em; }
h2 { margin-top: 2em; border-bottom: 1px solid #ccd; }
.table-wrap { overflow-x: auto; max-width: 100%; margin: 1em 0; }
table { border-collapse: collapse; font-size: 0.9em; }
nav.toc { background: #f7f7fb; border: 1px solid #dde; padding: .4em 1em; margin: 1em 0; }
nav.toc ul { margin: .2em 0; padding-left: 1.2em; }
th, td { border: 1px solid #ccd; padding: .25em .6em; text-align: right; }
th { background: #eef; }
td:first-child, th:first-child { text-align: left; }
figure { margin: 1.2em 0; }
figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: .9em; color: #444; }
.verdict-pass { color: #060; font-weight: bold; }
.verdict-fail { color: #a00; font-weight: bold; }
code { background: #f4f4f8; padding: 0 .2em; }
.note { color: #555; font-size: .9em; }
"""


@dataclass
class _Item:
    kind: Literal["heading", "paragraph", "table", "figure", "verdict"]
    payload: object
    extra: dict = field(default_factory=dict)


def _esc(text: str) -> str:
    """HTML-escaped text with its control characters shown as escapes (``\\x1b``): HTML
    cannot hold them, and a report must show what the data held, not act on it.
    """
    return html.escape(escape_controls(str(text), allow="\t\n\r"))


def _fmt(v: object, digits: int) -> str:
    if isinstance(v, float):
        if math.isnan(v):
            return "–"
        return f"{v:.{digits}g}"
    return str(v)


class Report:
    """An ordered document of headings, paragraphs, tables and figures.

    Parameters
    ----------
    title : str
        Title of the report.
    """

    def __init__(self, title: str, *, paths: dict[str | Path, str] | None = None) -> None:
        """``paths``: folders whose absolute names the page must not show (the machine's),
        each with what to show instead, e.g. ``{case_dir: "", render_cache: "<renders>/"}``:
        a path under the case then reads relative to the case.
        """
        self.title = title
        self.items: list[_Item] = []
        self._names: set[str] = set()
        roots = sorted(((str(Path(p).resolve()), v) for p, v in (paths or {}).items()),
                       key=lambda kv: -len(kv[0]))  # the longest root first
        self._roots = roots

    def _rel(self, text: str) -> str:
        """``text`` with every registered absolute folder replaced by its label."""
        for root, label in self._roots:
            text = text.replace(root + os.sep, label).replace(root, label.rstrip("/") or ".")
        return text

    def heading(self, text: str, level: int = 2) -> None:
        """Add a heading (level 2 or 3)."""
        self.items.append(_Item("heading", text, {"level": level}))

    def paragraph(self, text: str, *, note: bool = False) -> None:
        """Add a paragraph of plain text (escaped in HTML)."""
        self.items.append(_Item("paragraph", text, {"note": note}))

    def verdict(self, passed: bool, text: str) -> None:
        """Add a pass/fail line."""
        self.items.append(_Item("verdict", text, {"passed": passed}))

    def table(self, df: pd.DataFrame, caption: str = "", *, digits: int = 4,
              index: bool = True) -> None:
        """Add a table; floats shown with ``digits`` significant digits."""
        self.items.append(_Item("table", df.copy(), {"caption": caption, "digits": digits,
                                                     "index": index}))

    def figure(self, fig: Figure, name: str, caption: str) -> None:
        """Add a figure saved as ``figures/<name>.png|svg``; the figure is closed after writing."""
        if name in self._names:
            msg = f"duplicate figure name {name!r}"
            raise ArgumentError(msg)
        self._names.add(name)
        self.items.append(_Item("figure", fig, {"name": name, "caption": caption}))

    # ----------------------------------------------------------------- output
    def _table_html(self, item: _Item) -> str:
        df: pd.DataFrame = item.payload.map(lambda v: self._rel(v) if isinstance(v, str) else v)
        d = item.extra["digits"]
        cols = list(df.columns)
        head = "".join(f"<th>{_esc(str(c))}</th>" for c in cols)
        if item.extra["index"]:
            head = f"<th>{_esc(str(df.index.name or ''))}</th>" + head
        rows = []
        for idx, row in df.iterrows():
            cells = "".join(f"<td>{_esc(_fmt(v, d))}</td>" for v in row)
            if item.extra["index"]:
                cells = f"<td>{_esc(str(idx))}</td>" + cells
            rows.append(f"<tr>{cells}</tr>")
        cap = self._rel(item.extra["caption"])
        caption = f"<caption>{_esc(cap)}</caption>" if cap else ""
        body = "".join(rows)
        return f"<table>{caption}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"

    def _table_md(self, item: _Item) -> str:
        df: pd.DataFrame = item.payload.map(lambda v: self._rel(v) if isinstance(v, str) else v)
        d = item.extra["digits"]
        cols = ([str(df.index.name or "")] if item.extra["index"] else []) + [str(c) for c in df]
        lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
        for idx, row in df.iterrows():
            vals = ([str(idx)] if item.extra["index"] else []) + [_fmt(v, d) for v in row]
            lines.append("| " + " | ".join(v.replace("|", "\\|") for v in vals) + " |")
        cap = self._rel(item.extra["caption"])
        return (f"*{cap}*\n\n" if cap else "") + "\n".join(lines)

    def _anchors(self) -> dict[int, str]:
        """An HTML id per heading (its position in :attr:`items`), unique, from its text."""
        out: dict[int, str] = {}
        seen: set[str] = set()
        for k, item in enumerate(self.items):
            if item.kind != "heading":
                continue
            base = "".join(c if c.isalnum() else "-" for c in str(item.payload).lower())
            base = "-".join(p for p in base.split("-") if p) or "section"
            name, n = base, 2
            while name in seen:
                name, n = f"{base}-{n}", n + 1
            seen.add(name)
            out[k] = name
        return out

    def _toc_html(self, anchors: dict[int, str]) -> str:
        """The table of contents: every heading of level 2 and 3, linked to its anchor."""
        rows = []
        for k, name in anchors.items():
            item = self.items[k]
            if item.extra["level"] in (2, 3):
                pad = ' style="margin-left:1.2em"' if item.extra["level"] == 3 else ""
                rows.append(f'<li{pad}><a href="#{name}">{_esc(item.payload)}</a></li>')
        if not rows:
            return ""
        return f'<nav class="toc"><strong>Contents</strong><ul>{"".join(rows)}</ul></nav>'

    def write(self, out_dir: str | Path) -> dict[str, Path]:
        """Write the HTML page, the figures (PNG, SVG) and the Markdown summary.

        Returns
        -------
        dict
            ``{"html": path, "markdown": path, "figures": [paths...]}``
        """
        out = Path(out_dir)
        figdir = out / "figures"
        figdir.mkdir(parents=True, exist_ok=True)
        body, md = [f"<h1>{_esc(self.title)}</h1>"], [f"# {self.title}", ""]
        written: list[Path] = []
        anchors = self._anchors()
        body.append(self._toc_html(anchors))
        for k, item in enumerate(self.items):
            if item.kind == "heading":
                lvl = item.extra["level"]
                body.append(f'<h{lvl} id="{anchors[k]}">{_esc(item.payload)}</h{lvl}>')
                md += ["#" * lvl + " " + item.payload, ""]
            elif item.kind == "paragraph":
                cls = ' class="note"' if item.extra["note"] else ""
                text = self._rel(item.payload)
                body.append(f"<p{cls}>{_esc(text)}</p>")
                md += [text, ""]
            elif item.kind == "verdict":
                ok = item.extra["passed"]
                cls = "verdict-pass" if ok else "verdict-fail"
                body.append(f'<p class="{cls}">{_esc(item.payload)}</p>')
                md += [f"**{item.payload}**", ""]
            elif item.kind == "table":  # wide tables scroll sideways, never off the page
                body.append(f'<div class="table-wrap">{self._table_html(item)}</div>')
                md += [self._table_md(item), ""]
            else:
                fig: Figure = item.payload
                name, cap = item.extra["name"], self._rel(item.extra["caption"])
                png = io.BytesIO()
                fig.savefig(png, format="png")
                _atomic_write(figdir / f"{name}.png", png.getvalue())
                svg = io.BytesIO()
                fig.savefig(svg, format="svg")
                _atomic_write(figdir / f"{name}.svg", svg.getvalue())
                plt.close(fig)
                written += [figdir / f"{name}.png", figdir / f"{name}.svg"]
                b64 = base64.b64encode(png.getvalue()).decode("ascii")
                body.append(
                    f'<figure id="fig-{_esc(name)}"><img alt="{_esc(cap)}" '
                    f'src="data:image/png;base64,{b64}"><figcaption>{_esc(cap)}'
                    "</figcaption></figure>"
                )
                md += [f"![{cap}](figures/{name}.png)", "", f"*{cap}*", ""]
        page = (
            "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{_esc(self.title)}</title><style>{_CSS}</style></head><body>"
            + "\n".join(body) + "</body></html>\n"
        )
        _atomic_write(out / "index.html", page.encode("utf-8"))
        md_text = escape_controls("\n".join(md) + "\n", allow="\t\n\r")
        _atomic_write(out / "summary.md", md_text.encode("utf-8"))
        return {"html": out / "index.html", "markdown": out / "summary.md", "figures": written}


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "wb") as fh:
        fh.write(data)
    os.replace(tmp, path)
