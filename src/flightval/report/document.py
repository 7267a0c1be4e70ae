"""Self-contained reports (HTML with embedded figures, or Markdown beside them).

A report is a title, a verdict line and a list of sections; a section has paragraphs, links,
tables, figures and subsections. A section with an ``anchor`` can be linked to (``#anchor``);
a ``collapsible`` one is an HTML ``<details>`` block (a heading in Markdown). The HTML form
embeds every figure once (PNG re-encoded with a small palette, or SVG, as ``data:`` URIs) and
uses no external script, style sheet or font, so the one file opens offline and can be mailed
or archived.
"""

from __future__ import annotations

import base64
import html
import io
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "MISSING",
    "Link",
    "Report",
    "ReportSection",
    "ReportTable",
    "embed_image",
    "format_table",
    "text_table",
]

#: Files a section embeds as figures (others are not images: link them instead).
_IMAGE_SUFFIXES = (".png", ".svg")

#: A cell that reads as a number (right-aligned): 1.2, -3e-05, ≥ 45, ∞.
_NUMBER = re.compile(r"^[≥≤<>]?\s*[-−+]?(\d|∞)[\d.e+\-−]*\s*$")

#: What a table prints where a value does not apply (None, NaN).
MISSING = "–"


@dataclass(frozen=True)
class Link:
    """A table cell or section link: the text shown and the target (``#anchor`` or a path
    relative to the report)."""

    text: str
    href: str

    def __str__(self) -> str:
        return self.text


@dataclass(frozen=True)
class ReportTable:
    """A table: column headers (units in brackets) and rows of cells.

    Floats are formatted with ``floatfmt``; None and NaN print as :data:`MISSING`; a
    :class:`Link` cell is a hyperlink in HTML and Markdown.
    """

    headers: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]
    caption: str = ""
    floatfmt: str = ".4g"


@dataclass(frozen=True)
class ReportSection:
    """One section of a report.

    Attributes
    ----------
    title : heading (HTML ``<summary>`` when collapsible)
    paragraphs : plain-text paragraphs
    tables : tables, after the paragraphs
    figures : image files (PNG or SVG), after the tables
    anchor : id the section can be linked to (``#anchor``); "" for none
    collapsible : an HTML ``<details>`` block (closed unless ``open``); a heading in Markdown
    open : a collapsible section shown open
    links : links after the paragraphs (e.g. the MCAP logs, relative paths)
    subsections : nested sections, after the figures
    """

    title: str
    paragraphs: tuple[str, ...] = ()
    tables: tuple[ReportTable, ...] = ()
    figures: tuple[Path, ...] = ()
    anchor: str = ""
    collapsible: bool = False
    open: bool = False
    links: tuple[Link, ...] = ()
    subsections: tuple[ReportSection, ...] = ()


_STYLE = (
    "body{font-family:sans-serif;max-width:1150px;margin:1.5em auto;padding:0 1em;color:#222}"
    "table{border-collapse:collapse;margin:0.4em 0 1.2em;font-size:0.9em}"
    "caption{text-align:left;font-style:italic;padding:0.2em 0}"
    "td,th{border:1px solid #ccc;padding:2px 7px;text-align:left;vertical-align:top;"
    "overflow-wrap:break-word}"
    "th{background:#eee}td.n{text-align:right;white-space:nowrap}"
    "img{max-width:100%;border:1px solid #ddd;margin:0.3em 0}"
    "figure{margin:0.5em 0}figcaption{font-size:0.8em;color:#666}"
    "details{border:1px solid #ddd;border-radius:4px;padding:0.2em 0.8em;margin:0.4em 0}"
    "details>summary{cursor:pointer;font-weight:bold;padding:0.3em 0}"
    "details details{margin-left:0.5em}"
    ".fail{color:#b00;font-weight:bold}.pass{color:#070;font-weight:bold}"
    ".warn{color:#a60;font-weight:bold}.verdict{font-size:1.3em}"
)


#: Inline (no external script): following a link to a section inside closed ``<details>``
#: opens them, so the envelope map's links land on an open section.
_OPEN_TARGET = (
    "function flightvalOpen(){var e=document.getElementById(location.hash.slice(1));"
    "while(e){if(e.tagName==='DETAILS'){e.open=true;}e=e.parentElement;}}"
    "addEventListener('hashchange',flightvalOpen);"
    "addEventListener('DOMContentLoaded',flightvalOpen);"
)


@dataclass(frozen=True)
class Report:
    """A titled list of sections, with a verdict line at the top."""

    title: str
    verdict: str
    sections: tuple[ReportSection, ...] = field(default_factory=tuple)

    def write(self, path: Path, kind: str = "html") -> Path:
        """Write the report as 'html' (self-contained) or 'markdown'; returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        text = self.to_html() if kind == "html" else self.to_markdown(path.parent)
        path.write_text(text, encoding="utf-8")
        return path

    def to_markdown(self, base: Path) -> str:
        """The report as Markdown: collapsible sections become headings, figures are linked
        (paths relative to ``base``, the report's folder)."""
        lines = [f"# {self.title}", "", f"**{self.verdict}**", ""]
        seen: set[Path] = set()
        for section in self.sections:
            lines += _markdown_section(section, 2, base, seen)
        return "\n".join(lines)

    def to_html(self) -> str:
        """The report as one self-contained HTML page (figures embedded once)."""
        css = "pass" if self.verdict.startswith("PASS") else "fail"
        parts = [
            "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
            f"<title>{html.escape(self.title)}</title>",
            f"<style>{_STYLE}</style><script>{_OPEN_TARGET}</script></head><body>",
            f"<h1>{html.escape(self.title)}</h1>",
            f"<p class='verdict {css}'>{html.escape(self.verdict)}</p>",
        ]
        seen: set[Path] = set()
        for section in self.sections:
            parts += _html_section(section, 2, seen)
        parts.append("</body></html>")
        return "\n".join(parts)


def _html_section(section: ReportSection, level: int, seen: set[Path]) -> list[str]:
    ident = f" id='{html.escape(section.anchor)}'" if section.anchor else ""
    title = html.escape(section.title)
    if section.collapsible:
        parts = [f"<details{ident}{' open' if section.open else ''}><summary>{title}</summary>"]
    else:
        h = min(level, 6)
        parts = [f"<section{ident}><h{h}>{title}</h{h}>"]
    parts += [f"<p>{html.escape(p)}</p>" for p in section.paragraphs]
    if section.links:
        items = "".join(f"<li>{_html_link(lk)}</li>" for lk in section.links)
        parts.append(f"<ul>{items}</ul>")
    parts += [_html_table(t) for t in section.tables]
    for fig in section.figures:
        key = Path(fig).resolve()
        if key in seen or key.suffix.lower() not in _IMAGE_SUFFIXES:  # nothing drawn twice
            continue
        seen.add(key)
        parts.append(
            f"<figure><img alt='{html.escape(Path(fig).stem)}' src='{embed_image(fig)}'>"
            f"<figcaption>{html.escape(Path(fig).name)}</figcaption></figure>"
        )
    for sub in section.subsections:
        parts += _html_section(sub, level + 1, seen)
    parts.append("</details>" if section.collapsible else "</section>")
    return parts


def _markdown_section(section: ReportSection, level: int, base: Path, seen: set[Path]) -> list[str]:
    lines = []
    if section.anchor:
        lines.append(f'<a id="{section.anchor}"></a>\n')
    lines += [f"{'#' * min(level, 6)} {section.title}", ""]
    lines += [p + "\n" for p in section.paragraphs]
    if section.links:
        lines += [f"- [{lk.text}]({lk.href})" for lk in section.links]
        lines.append("")
    for table in section.tables:
        if table.caption:
            lines.append(f"*{table.caption}*\n")
        lines.append(_markdown_table(table))
        lines.append("")
    for fig in section.figures:
        key = Path(fig).resolve()
        if key in seen or key.suffix.lower() not in _IMAGE_SUFFIXES:
            continue
        seen.add(key)
        lines.append(f"![{Path(fig).stem}]({_relative(fig, base)})\n")
    for sub in section.subsections:
        lines += _markdown_section(sub, level + 1, base, seen)
    return lines


def embed_image(path: Path, max_width_px: int = 1000, colours: int = 32) -> str:
    """A figure as a ``data:`` URI: SVG as is, PNG re-encoded small (at most
    ``max_width_px`` wide, a palette of ``colours``, optimised), so the report stays small."""
    path = Path(path)
    raw = path.read_bytes()
    if path.suffix.lower() == ".svg":
        return "data:image/svg+xml;base64," + base64.b64encode(raw).decode("ascii")
    try:
        from PIL import Image

        with Image.open(io.BytesIO(raw)) as im:
            rgb = im.convert("RGB")
        if rgb.width > max_width_px:
            height = round(rgb.height * max_width_px / rgb.width)
            rgb = rgb.resize((max_width_px, height), Image.Resampling.LANCZOS)
        small = rgb.quantize(colors=colours, method=Image.Quantize.MEDIANCUT)
        buf = io.BytesIO()
        small.save(buf, "PNG", optimize=True)
        if buf.tell() < len(raw):
            raw = buf.getvalue()
    except (ImportError, OSError):  # Pillow missing or not an image it reads: embed as is
        pass
    return "data:image/png;base64," + base64.b64encode(raw).decode("ascii")


def _cell(value: Any, floatfmt: str) -> str:
    """A table cell as text: None and NaN print as :data:`MISSING`, ±inf as ∞."""
    if value is None:
        return MISSING
    if isinstance(value, Link):
        return value.text
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (float, np.floating)):
        x = float(value)
        if math.isnan(x):
            return MISSING
        if math.isinf(x):
            return "∞" if x > 0 else "−∞"
        return format(x, floatfmt)
    text = str(value)
    return MISSING if text in ("", "-", "nan", "None") else text


def _html_link(link: Link) -> str:
    return f"<a href='{html.escape(link.href)}'>{html.escape(link.text)}</a>"


def _html_table(table: ReportTable) -> str:
    def css(cell: str) -> str:
        word = cell.split(" ")[0].rstrip(":,")
        cls = {"FAIL": "fail", "PASS": "pass", "WARN": "warn"}.get(word, "")
        if _NUMBER.match(cell) or cell == MISSING:
            cls = (cls + " n").strip()
        return f" class='{cls}'" if cls else ""

    head = "".join(f"<th>{html.escape(h)}</th>" for h in table.headers)
    body = []
    for row in table.rows:
        cells = []
        for v in row:
            text = _cell(v, table.floatfmt)
            inner = _html_link(v) if isinstance(v, Link) else html.escape(text)
            cells.append(f"<td{css(text)}>{inner}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    caption = f"<caption>{html.escape(table.caption)}</caption>" if table.caption else ""
    return f"<table>{caption}<tr>{head}</tr>{''.join(body)}</table>"


def _markdown_table(table: ReportTable) -> str:
    def md(v: Any) -> str:
        text = _cell(v, table.floatfmt).replace("|", "\\|").replace("\n", " ")
        return f"[{text}]({v.href})" if isinstance(v, Link) else text

    lines = ["| " + " | ".join(table.headers) + " |", "|" + "---|" * len(table.headers)]
    lines += ["| " + " | ".join(md(v) for v in row) + " |" for row in table.rows]
    return "\n".join(lines)


def _relative(path: Path, base: Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(base.resolve()))
    except ValueError:
        return str(path)


def text_table(table: ReportTable) -> str:
    """The table as aligned terminal text."""
    rows: Sequence[list[Any]] = [[_cell(v, table.floatfmt) for v in r] for r in table.rows]
    return format_table(list(table.headers), [list(r) for r in rows])


def format_table(headers: list[str], rows: list[list[Any]], floatfmt: str = ".6g") -> str:
    """Plain-text table with aligned columns (for terminal output)."""

    def cell(value: Any) -> str:
        if isinstance(value, (float, np.floating)):
            return format(float(value), floatfmt)
        return str(value)

    body = [[cell(v) for v in row] for row in rows]
    widths = [max(len(h), *(len(r[i]) for r in body)) if body else len(h)
              for i, h in enumerate(headers)]  # fmt: skip
    lines = ["  ".join(h.ljust(w) for h, w in zip(headers, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in body]
    return "\n".join(lines)
