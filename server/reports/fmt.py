"""Text for the rendered report: numbers, dates and SI values in the units an engineer reads.

The only place in the report package where SI values become display strings.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from datetime import UTC, datetime
from typing import Any

import numpy as np
import yaml

from engine.units import WRENCH_NAMES, display_stiffness, display_wrench

DASH = "—"  # a field that does not apply or is not known
M_PER_MM = 1e-3
M2_PER_MM2 = 1e-6


def missing(value: Any) -> bool:
    """None, an empty string or a NaN."""
    return value is None or value == "" or (isinstance(value, float) and math.isnan(value))


def num(value: float | None, digits: int = 4) -> str:
    """A number to ``digits`` significant digits, or the dash: 2e5 → '200000', 3.5e-5 → '3.5e-05'.

    Plain notation between 1e-3 and 1e7, where a reader takes in positions faster than exponents.
    """
    if missing(value):
        return DASH
    x = float(value)
    if x == 0 or 1e-3 <= abs(x) < 1e7:
        return np.format_float_positional(x, precision=digits, fractional=False, trim="-")
    return f"{x:.{digits}g}"


def pct(fraction: float | None, digits: int = 2) -> str:
    """A fraction as a percentage: 0.0119 → '1.19 %'."""
    return DASH if missing(fraction) else f"{100 * fraction:.{digits}f} %"


def when(moment: datetime | None) -> str:
    """A timestamp in UTC to the second (naive timestamps are taken as UTC)."""
    if moment is None:
        return DASH
    if moment.tzinfo is not None:
        moment = moment.astimezone(UTC)
    return moment.strftime("%Y-%m-%d %H:%M:%S UTC")


def dof_index(name: str) -> int:
    """Index 0-5 of a wrench channel name (Fx … Mz)."""
    return WRENCH_NAMES.index(name)


def wrench(value: float | None, i: int, digits: int = 4) -> str:
    """A force or moment in kN or N·m: 20000 N on Fz → '20 kN'."""
    if missing(value):
        return DASH
    shown, unit = display_wrench(float(value), i)
    return f"{num(shown, digits)} {unit}"


def stiffness(value: float | None, i: int) -> str:
    """A stiffness in N/mm or N·m/rad."""
    if missing(value):
        return DASH
    shown, unit = display_stiffness(float(value), i)
    return f"{num(shown)} {unit}"


def geometry_item(key: str, value: Any) -> tuple[str, str]:
    """A geometry entry with its unit suffix turned into a label and mm: gauge_length_m → mm."""
    if isinstance(value, int | float) and key.endswith("_m2"):
        return key[:-3].replace("_", " "), f"{value / M2_PER_MM2:.4g} mm²"
    if isinstance(value, int | float) and key.endswith("_m"):
        return key[:-2].replace("_", " "), f"{value / M_PER_MM:.4g} mm"
    return key.replace("_", " "), DASH if missing(value) else str(value)


def geometry_text(geometry: Mapping[str, Any]) -> str:
    """All geometry entries on one line, or the dash."""
    items = [geometry_item(k, v) for k, v in geometry.items() if not missing(v)]
    return "; ".join(f"{k} {v}" for k, v in items) or DASH


def flatten(doc: Mapping[str, Any], prefix: str = "") -> Iterator[tuple[str, str]]:
    """Nested settings as dotted keys: {'gains': {'kp': 0.35}} → ('gains.kp', '0.35')."""
    for key, value in doc.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            yield from flatten(value, f"{name}.")
        elif isinstance(value, list | tuple):
            yield name, ", ".join(num(v) if isinstance(v, float) else str(v) for v in value)
        elif isinstance(value, float):
            yield name, num(value, 6)
        else:
            yield name, DASH if missing(value) else str(value)


def yaml_text(doc: Mapping[str, Any]) -> str:
    """A document as YAML in its own key order, the way profile files are written."""
    return yaml.safe_dump(dict(doc), sort_keys=False, allow_unicode=True, width=96)
