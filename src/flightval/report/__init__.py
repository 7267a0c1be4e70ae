"""Reports: the document model and its HTML/Markdown/text forms (``document``), and the
tables and report of a scenario run (``run_report``: ``build_report``, ``terminal_summary``).

The run side is imported on demand (``from flightval.report.run_report import ...``) so that
the document model stays light for the modules that only format tables.
"""

from flightval.report.document import (
    MISSING,
    Link,
    Report,
    ReportSection,
    ReportTable,
    format_table,
    text_table,
)

__all__ = [
    "MISSING",
    "Link",
    "Report",
    "ReportSection",
    "ReportTable",
    "format_table",
    "text_table",
]
