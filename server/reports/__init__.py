"""Per-run reports in HTML and PDF, both rendered from one :class:`RunReport`.

``build_content`` turns the model (SI) into display-ready sections once; ``render_html`` and
``render_pdf`` lay those sections out. Build the content once and call the ``render_content_*``
functions to get both documents without drawing the plots twice.
"""

from .content import build_content
from .html import render_content_html, render_html
from .layout import ReportContent, Section, Table
from .model import ProfileInfo, RunReport, SpecimenInfo, Station
from .pdf import render_content_pdf, render_pdf

__all__ = [
    "ProfileInfo",
    "ReportContent",
    "RunReport",
    "Section",
    "SpecimenInfo",
    "Station",
    "Table",
    "build_content",
    "render_content_html",
    "render_content_pdf",
    "render_html",
    "render_pdf",
]
