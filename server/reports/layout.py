"""The display-ready building blocks of a report, shared by the HTML and the PDF renderer."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Table:
    """A table of display strings; ``marked`` rows are emphasised (limit trips, faults)."""

    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str = ""
    marked: frozenset[int] = frozenset()


@dataclass(frozen=True)
class Section:
    """One report section: key-value fields, tables, preformatted text, plots, in that order.

    ``note`` is a short sentence shown under the title.
    """

    key: str
    title: str
    fields: tuple[tuple[str, str], ...] = ()
    tables: tuple[Table, ...] = ()
    text: str = ""
    plots: tuple[tuple[str, bytes], ...] = ()
    note: str = ""


@dataclass(frozen=True)
class ReportContent:
    """The whole report: a title, a subtitle line and the sections in order."""

    title: str
    subtitle: str
    sections: tuple[Section, ...]
