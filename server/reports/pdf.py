"""The PDF report (reportlab platypus): the same sections, tables and plots as the HTML one.

Text is set in DejaVu Sans, which matplotlib ships, so the symbols of the report (→, −, ·, µ, ≥)
print on every machine without a system font.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

import matplotlib
from reportlab.lib import colors
from reportlab.lib.pagesizes import A4
from reportlab.lib.styles import ParagraphStyle, StyleSheet1, getSampleStyleSheet
from reportlab.lib.units import mm
from reportlab.lib.utils import ImageReader
from reportlab.pdfbase import pdfmetrics
from reportlab.pdfbase.ttfonts import TTFont
from reportlab.platypus import (
    Flowable,
    Image,
    KeepTogether,
    Paragraph,
    Preformatted,
    SimpleDocTemplate,
    Spacer,
    Table,
    TableStyle,
)

from . import layout
from .content import build_content
from .model import RunReport

FONTS = {"Sans": "DejaVuSans.ttf", "Sans-Bold": "DejaVuSans-Bold.ttf", "Mono": "DejaVuSansMono.ttf"}
MARGIN = 16 * mm
WIDTH = A4[0] - 2 * MARGIN
GRID = colors.HexColor("#bbbbbb")
HEAD = colors.HexColor("#eeeeee")
MARKED = colors.HexColor("#fde2e2")


def _register_fonts() -> None:
    fonts = Path(matplotlib.get_data_path()) / "fonts" / "ttf"
    registered = set(pdfmetrics.getRegisteredFontNames())
    for name, file in FONTS.items():
        if name not in registered:
            pdfmetrics.registerFont(TTFont(name, str(fonts / file)))
    pdfmetrics.registerFontFamily("Sans", normal="Sans", bold="Sans-Bold")


def _styles() -> StyleSheet1:
    base = getSampleStyleSheet()
    out = StyleSheet1()
    for name, parent, size, font in (
        ("title", "Title", 16, "Sans-Bold"),
        ("h2", "Heading2", 12, "Sans-Bold"),
        ("body", "Normal", 9, "Sans"),
        ("note", "Normal", 8, "Sans"),
        ("cell", "Normal", 7.5, "Sans"),
        ("head", "Normal", 7.5, "Sans-Bold"),
        ("mono", "Code", 7, "Mono"),
    ):
        out.add(
            ParagraphStyle(
                name, parent=base[parent], fontName=font, fontSize=size, leading=size * 1.25
            )
        )
    out["note"].textColor = colors.HexColor("#444444")
    out["h2"].spaceBefore = 10
    return out


def _p(text: str, style: ParagraphStyle) -> Paragraph:
    return Paragraph(escape(text), style)


def _widths(columns: tuple[str, ...], rows: tuple[tuple[str, ...], ...]) -> list[float]:
    """Column widths in proportion to their longest cell (capped), filling the page width."""
    weights = [
        min(40, max(len(c), *(len(r[j]) for r in rows if j < len(r)))) + 4 if rows else 10
        for j, c in enumerate(columns)
    ]
    return [WIDTH * w / sum(weights) for w in weights]


def _grid(data: list[list[Any]], widths: list[float], header: bool) -> Table:
    table = Table(data, colWidths=widths, repeatRows=1 if header else 0)
    style = [
        ("GRID", (0, 0), (-1, -1), 0.4, GRID),
        ("VALIGN", (0, 0), (-1, -1), "TOP"),
        ("TOPPADDING", (0, 0), (-1, -1), 1.5),
        ("BOTTOMPADDING", (0, 0), (-1, -1), 1.5),
    ]
    if header:
        style.append(("BACKGROUND", (0, 0), (-1, 0), HEAD))
    table.setStyle(TableStyle(style))
    return table


def _table(t: layout.Table, st: StyleSheet1) -> list[Flowable]:
    data = [[_p(c, st["head"]) for c in t.columns]]
    data += [[_p(cell, st["cell"]) for cell in row] for row in t.rows]
    grid = _grid(data, _widths(t.columns, t.rows), header=True)
    grid.setStyle(TableStyle([("BACKGROUND", (0, n + 1), (-1, n + 1), MARKED) for n in t.marked]))
    caption = [_p(t.caption, st["note"])] if t.caption else []
    return [*caption, grid, Spacer(1, 3 * mm)]


def _fields(fields: tuple[tuple[str, str], ...], st: StyleSheet1) -> Table:
    data = [[_p(k, st["cell"]), _p(v, st["cell"])] for k, v in fields]
    return _grid(data, [0.28 * WIDTH, 0.72 * WIDTH], header=False)


def _plot(title: str, png: bytes, st: StyleSheet1) -> Flowable:
    w, h = ImageReader(io.BytesIO(png)).getSize()
    width = min(WIDTH, 170 * mm)
    image = Image(io.BytesIO(png), width=width, height=width * h / w)
    return KeepTogether([image, _p(title, st["note"]), Spacer(1, 3 * mm)])


def _section(s: layout.Section, st: StyleSheet1) -> list[Flowable]:
    out: list[Flowable] = [_p(s.title, st["h2"])]
    if s.fields:
        out += [_fields(s.fields, st), Spacer(1, 2 * mm)]
    if s.note:
        out.append(_p(s.note, st["note"]))
    for t in s.tables:
        out += _table(t, st)
    if s.text:
        out.append(Preformatted(s.text, st["mono"]))
    out += [_plot(title, png, st) for title, png in s.plots]
    return out


def render_content_pdf(content: layout.ReportContent, run_id: int | str) -> bytes:
    """Lay out already built report content as an A4 PDF."""
    _register_fonts()
    st = _styles()
    buf = io.BytesIO()

    def footer(canvas: Any, doc: Any) -> None:
        canvas.saveState()
        canvas.setFont("Sans", 7.5)
        text = f"hexatest · run {run_id} · {content.title} · page {doc.page}"
        canvas.drawString(MARGIN, 9 * mm, text)
        canvas.restoreState()

    doc = SimpleDocTemplate(
        buf,
        pagesize=A4,
        leftMargin=MARGIN,
        rightMargin=MARGIN,
        topMargin=MARGIN,
        bottomMargin=MARGIN,
        title=content.title,
        author="hexatest",
        subject=f"run {run_id}",
    )
    story: list[Flowable] = [_p(content.title, st["title"]), _p(content.subtitle, st["body"])]
    for s in content.sections:
        story += _section(s, st)
    doc.build(story, onFirstPage=footer, onLaterPages=footer)
    return buf.getvalue()


def render_pdf(report: RunReport, *, plots: bool = True) -> bytes:
    """The run report as PDF bytes (A4).

    Args:
        report: the run.
        plots: include the plots (needs ``report.data``).
    """
    return render_content_pdf(build_content(report, plots=plots), report.run_id)
