"""The HTML report: one self-contained file (plots inline as base64 PNG, CSS inline)."""

from __future__ import annotations

import base64

import jinja2

from .content import build_content
from .layout import ReportContent
from .model import RunReport
from .template import HTML_TEMPLATE


def _environment() -> jinja2.Environment:
    env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined)
    env.filters["b64"] = lambda data: base64.b64encode(data).decode("ascii")
    return env


def render_content_html(content: ReportContent, run_id: int | str) -> str:
    """Lay out already built report content as HTML."""
    template = _environment().from_string(HTML_TEMPLATE)
    return template.render(content=content, run_id=run_id)


def render_html(report: RunReport, *, plots: bool = True) -> str:
    """The run report as one self-contained HTML document.

    Args:
        report: the run.
        plots: include the plots (needs ``report.data``).
    """
    return render_content_html(build_content(report, plots=plots), report.run_id)
