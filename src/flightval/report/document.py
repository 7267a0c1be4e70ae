"""Self-contained reports (HTML with embedded PNG figures, or Markdown beside them).

A report is a title and a list of sections; a section has paragraphs, tables and figures.
The HTML form embeds every figure (base64), so the one file can be mailed or archived.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["Report", "ReportSection", "ReportTable", "format_table", "text_table"]


@dataclass(frozen=True)
class ReportTable:
    """A table: column headers and rows of cells (numbers are formatted with ``floatfmt``)."""

    headers: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]
    caption: str = ""
    floatfmt: str = ".4g"


@dataclass(frozen=True)
class ReportSection:
    """One section of a report."""

    title: str
    paragraphs: tuple[str, ...] = ()
    tables: tuple[ReportTable, ...] = ()
    figures: tuple[Path, ...] = ()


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
        lines = [f"# {self.title}", "", f"**{self.verdict}**", ""]
        for section in self.sections:
            lines += [f"## {section.title}", ""]
            lines += [p + "\n" for p in section.paragraphs]
            for table in section.tables:
                if table.caption:
                    lines.append(f"*{table.caption}*\n")
                lines.append(_markdown_table(table))
                lines.append("")
            for fig in section.figures:
                rel = _relative(fig, base)
                lines.append(f"![{Path(fig).stem}]({rel})\n")
        return "\n".join(lines)

    def to_html(self) -> str:
        parts = [
            "<!DOCTYPE html><html><head><meta charset='utf-8'>",
            f"<title>{html.escape(self.title)}</title>",
            "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
            "table{border-collapse:collapse;margin:0.5em 0 1.5em}"
            "td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}"
            "th{background:#eee}td:first-child{text-align:left}"
            "img{max-width:100%;border:1px solid #ddd;margin:0.5em 0}"
            ".fail{color:#b00;font-weight:bold}.pass{color:#070;font-weight:bold}</style>",
            "</head><body>",
            f"<h1>{html.escape(self.title)}</h1>",
            f"<p class='{'pass' if 'PASS' in self.verdict else 'fail'}'>"
            f"{html.escape(self.verdict)}</p>",
        ]
        for section in self.sections:
            parts.append(f"<h2>{html.escape(section.title)}</h2>")
            parts += [f"<p>{html.escape(p)}</p>" for p in section.paragraphs]
            for table in section.tables:
                parts.append(_html_table(table))
            for fig in section.figures:
                data = base64.b64encode(Path(fig).read_bytes()).decode("ascii")
                parts.append(
                    f"<figure><img alt='{html.escape(Path(fig).stem)}' "
                    f"src='data:image/png;base64,{data}'><figcaption>"
                    f"{html.escape(Path(fig).name)}</figcaption></figure>"
                )
        parts.append("</body></html>")
        return "\n".join(parts)


def _cell(value: Any, floatfmt: str) -> str:
    if isinstance(value, float):
        return format(value, floatfmt)
    if value is None:
        return "-"
    return str(value)


def _html_table(table: ReportTable) -> str:
    def css(cell: str) -> str:
        return " class='fail'" if cell == "FAIL" else (" class='pass'" if cell == "PASS" else "")

    head = "".join(f"<th>{html.escape(h)}</th>" for h in table.headers)
    body = []
    for row in table.rows:
        cells = [_cell(v, table.floatfmt) for v in row]
        body.append("<tr>" + "".join(f"<td{css(c)}>{html.escape(c)}</td>" for c in cells) + "</tr>")
    caption = f"<caption>{html.escape(table.caption)}</caption>" if table.caption else ""
    return f"<table>{caption}<tr>{head}</tr>{''.join(body)}</table>"


def _markdown_table(table: ReportTable) -> str:
    rows = [[_cell(v, table.floatfmt) for v in row] for row in table.rows]
    lines = ["| " + " | ".join(table.headers) + " |", "|" + "---|" * len(table.headers)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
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
