"""What happens when a run ends: the final state, the end reason and the result figures."""

from __future__ import annotations

import math
from datetime import UTC, datetime
from typing import TYPE_CHECKING, Any

from sqlalchemy.orm import Session, sessionmaker

from ..outputs import run_figures
from ..store import checkpoints as checkpoint_store
from ..store import profiles as profile_store
from ..store import runs as run_store
from ..store import samples as sample_store
from .spec import program_of

if TYPE_CHECKING:
    from .manager import ActiveRun

MAX_FIGURE_ROWS = 300_000  # longer runs: figures from every k-th row


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float (a figure over no samples) as None.

    JSON has no NaN: PostgreSQL's json type refuses it, and an API response carrying one is not
    JSON. A run aborted after a few ticks has figures over empty masks.
    """
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    return value


def _end_state(done: dict[str, Any]) -> str:
    state = str(done.get("end_state", "fault"))
    return state if state in run_store.ENDED else "fault"


def finish_run(sessions: sessionmaker[Session], a: ActiveRun, done: dict[str, Any]) -> None:
    with sessions() as s:
        run = run_store.get(s, a.run_id)
        assert run is not None
        found = profile_store.by_id(s, run.profile_version_id)
        assert found is not None
        figures: dict[str, Any] = {}
        cycles_done = a.counter.done
        if a.fatigue is not None:  # the end-of-test monitor's count, with the end reason's
            cycles_done = max(cycles_done, int(done.get("cycles_done", 0) or 0))
        rows = sample_store.stored_rows(s, a.run_id)
        if rows:
            stride = max(1, math.ceil(rows / MAX_FIGURE_ROWS))
            data = sample_store.load_all(s, a.run_id, len(run.channels), stride=stride)
            _, program = program_of(found[1].document, run.variant)
            schedule = run.specimen_model.get("schedule", [])
            try:
                figures = run_figures(data, program, schedule)
            except Exception as err:  # a report without figures beats a lost run
                figures = {"error": f"{type(err).__name__}: {err}"}
            figures["stride"] = stride
        summary = {
            "figures": figures,
            "lateness": done.get("lateness", {}),
            "engine_rows": done.get("rows"),
            "stored_rows": rows,
            "cycles_done": cycles_done,
            "cycles_target": a.counter.target,
        }
        interruptions = [e.data for e in run_store.events(s, a.run_id, kind="interruption")]
        if interruptions:
            summary["interruptions"] = interruptions
        if a.fatigue is not None:  # what the log plan stored (engine.fatigue.recording)
            summary["fatigue"] = {
                **a.fatigue,
                "waveform_cycles": sample_store.waveform_cycles(s, a.run_id),
                "sample_bytes": sample_store.stored_bytes(s, a.run_id),
            }
        run_store.set_fields(
            s,
            a.run_id,
            state=_end_state(done),
            end_reason=str(done.get("end_reason", "")),
            ended_at=datetime.now(UTC),
            ticks=int(done.get("ticks", 0) or 0),
            rows=rows,
            dropped_blocks=int(done.get("dropped_blocks", 0) or 0),
            missed_deadlines=int(done.get("missed_deadlines", 0) or 0),
            duration_s=float(done.get("duration_s", 0.0) or 0.0),
            cycles_done=cycles_done,
            cycles_target=a.counter.target,  # the live status had it; the row must keep it
            summary=json_safe(summary),
        )
        if _end_state(done) != "interrupted":
            checkpoint_store.discard(s, a.run_id)  # ended: nothing to resume
        s.commit()
