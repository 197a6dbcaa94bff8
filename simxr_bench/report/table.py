"""One table of the report: plain data that the writers render (md, html, CSV)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Table:
    """Measured rows (cells: numbers, strings, None, or :class:`~.intervals.Estimate`), then
    the paper's published rows under their own columns."""

    key: str
    title: str
    columns: list[str]
    rows: list[list] = field(default_factory=list)  # measured
    paper_columns: list[str] = field(default_factory=list)
    paper_rows: list[list] = field(default_factory=list)  # published
    note: str = ""
