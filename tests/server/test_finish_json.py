"""A run's stored summary is JSON: figures over no samples are null, not NaN."""

from __future__ import annotations

import json

import numpy as np

from server.runs.finish import json_safe


def test_non_finite_figures_become_null_at_any_depth() -> None:
    summary = {
        "figures": {"dofs": [{"dof": "Fz", "stiffness_error_max": np.float64("nan")}]},
        "lateness": {"max_s": float("inf")},
        "rows": 32,
        "label": "aborted by operator",
        "pair": (1.0, float("-inf")),
    }
    safe = json_safe(summary)
    assert safe["figures"]["dofs"][0]["stiffness_error_max"] is None
    assert safe["lateness"]["max_s"] is None
    assert safe["pair"] == [1.0, None]
    assert (safe["rows"], safe["label"]) == (32, "aborted by operator")
    json.loads(json.dumps(safe, allow_nan=False))  # strict JSON, as PostgreSQL's json type is
