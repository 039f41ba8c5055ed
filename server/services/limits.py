"""A run's limits (its inner, specimen layer): set with the run or changed before it starts, and
the override of a latched trip (reset). Each needs a reason and leaves an audit record with the
old and the new values, who and why.

The machine (outer) layer comes from the machine's limits file and is not changed through the
API; a run's layer can only tighten it (engine.limits).
"""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from engine.limits import RunLimits

from ..db.models import Run
from ..errors import Conflict, Invalid
from ..store import audit

CHANGEABLE = ("created",)  # the engine checks a started run's limits every tick: fixed then


def as_document(limits: RunLimits | None) -> dict[str, Any] | None:
    """The stored form of a run's limits (None: the run adds none to the machine's)."""
    return limits.model_dump(mode="json", by_alias=True) if limits is not None else None


def require_reason(reason: str, what: str) -> str:
    """The reason, stripped; Invalid (422 naming ``reason``) if there is none."""
    if not reason.strip():
        raise Invalid(f"reason: {what} needs a reason (the audit trail keeps it)", field="reason")
    return reason.strip()


def record(
    s: Session,
    run_id: int,
    *,
    actor: str,
    reason: str,
    old: dict[str, Any] | None,
    new: dict[str, Any] | None,
) -> None:
    audit.record(
        s, actor, "run.limits", f"run:{run_id}", reason=reason, detail={"old": old, "new": new}
    )


def change(s: Session, run: Run, limits: RunLimits | None, *, reason: str, actor: str) -> Run:
    """Replace a run's limits before it starts (None: remove them); audited with old and new.

    Raises:
        Invalid: no reason.
        Conflict: the run has started (its limits are in the engine's loop).
    """
    why = require_reason(reason, "a limit change")
    if run.state not in CHANGEABLE:
        raise Conflict(
            f"run {run.id} is {run.state}: its limits are fixed once it starts "
            "(create a new run to test with other limits)"
        )
    old, new = run.limits, as_document(limits)
    run.limits = new
    record(s, run.id, actor=actor, reason=why, old=old, new=new)
    return run
