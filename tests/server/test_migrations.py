"""Alembic: models and migrations agree; upgrade/downgrade on a database that holds data."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from alembic import command
from sqlalchemy import Engine, inspect, text
from sqlalchemy.exc import DatabaseError, IntegrityError

from server.db import make_engine, make_sessionmaker, upgrade_to_head
from server.db.migrate import alembic_config
from server.store import cycles as cycle_store


@pytest.fixture
def engine(database_url: str) -> Iterator[Engine]:
    e = make_engine(database_url)
    try:
        yield e
    finally:
        e.dispose()


def _engine(tmp_path: Path):
    return make_engine(f"sqlite:///{tmp_path / 'm.db'}")


def test_models_match_migrations(engine: Engine) -> None:
    upgrade_to_head(engine)
    cfg = alembic_config(engine.url.render_as_string(hide_password=False))
    command.check(cfg)  # raises if autogenerate would emit any operation


def test_upgrade_downgrade_with_data(engine: Engine) -> None:
    upgrade_to_head(engine)
    with engine.begin() as c:
        c.execute(
            text(
                "INSERT INTO profiles (name, builtin, archived, created_at) "
                "VALUES ('p', false, false, '2026-01-01')"
            )
        )
        c.execute(
            text(
                "INSERT INTO audit_log (at, actor, action, target, reason, detail) "
                "VALUES ('2026-01-01', 'a', 'x', '', '', '{}')"
            )
        )
    cfg = alembic_config(engine.url.render_as_string(hide_password=False))
    command.downgrade(cfg, "base")
    assert "profiles" not in inspect(engine).get_table_names()
    upgrade_to_head(engine)
    tables = set(inspect(engine).get_table_names())
    assert {"runs", "sample_blocks", "events", "audit_log", "cycle_blocks"} <= tables
    assert "cycles" not in tables  # 0008 packed them into cycle_blocks
    upgrade_to_head(engine)  # idempotent


def test_sqlite_pragmas(tmp_path: Path) -> None:
    engine = _engine(tmp_path)
    upgrade_to_head(engine)
    with engine.connect() as c:
        assert c.execute(text("PRAGMA journal_mode")).scalar() == "wal"
        assert c.execute(text("PRAGMA synchronous")).scalar() == 2  # FULL
        assert c.execute(text("PRAGMA foreign_keys")).scalar() == 1
    engine.dispose()


def _refuses_edits(engine) -> None:
    for stmt in ("UPDATE audit_log SET actor='b'", "DELETE FROM audit_log"):
        with pytest.raises(DatabaseError, match="append-only"), engine.begin() as c:
            c.execute(text(stmt))


def test_audit_log_is_append_only(engine: Engine) -> None:
    upgrade_to_head(engine)
    with engine.begin() as c:
        c.execute(
            text(
                "INSERT INTO audit_log (at, actor, action, target, reason, detail) "
                "VALUES ('2026-01-01', 'a', 'x', '', '', '{}')"
            )
        )
    _refuses_edits(engine)


def test_one_holding_run_per_station_is_a_database_constraint(engine: Engine) -> None:
    """Two consoles on one database: the database, not a process lock, refuses a second
    live run on a station."""
    upgrade_to_head(engine)
    cols = (
        "station, machine_kind, machine_name, control_rate_hz, profile_version_id, variant, "
        "specimen_model, controller, pacing, seed, operator, state, created_at, end_reason, "
        "duration_s, program_duration_s, cycles_target, cycles_done, rows, ticks, "
        "dropped_blocks, missed_deadlines, channels, summary"
    )

    def insert(c, station: str, state: str) -> None:
        c.execute(
            text(
                f"INSERT INTO runs ({cols}) VALUES (:st, 'sim', 'm', 1000, 1, 'v', '{{}}', '{{}}', "
                f"'fast', 0, '', :state, '2026-01-01', '', 0, 0, 0, 0, 0, 0, 0, 0, '[]', '{{}}')"
            ),
            {"st": station, "state": state},
        )

    with engine.begin() as c:
        c.execute(
            text(
                "INSERT INTO profiles (id, name, builtin, archived, created_at) "
                "VALUES (1, 'p', false, false, '2026-01-01')"
            )
        )
        c.execute(
            text(
                "INSERT INTO profile_versions (id, profile_id, version, document, "
                "content_hash, reason, author, created_at) "
                "VALUES (1, 1, 1, '{}', 'h', '', '', '2026-01-01')"
            )
        )
        insert(c, "a", "running")
        insert(c, "a", "finished")
        insert(c, "a", "created")
        insert(c, "b", "running")
    with pytest.raises(IntegrityError), engine.begin() as c:
        insert(c, "a", "starting")


def _run_row(c, run_id: int) -> None:
    """A profile, its version and a run (the rows a run's data point at)."""
    c.execute(
        text(
            "INSERT INTO profiles (id, name, builtin, archived, created_at) "
            "VALUES (1, 'p', false, false, '2026-01-01')"
        )
    )
    c.execute(
        text(
            "INSERT INTO profile_versions (id, profile_id, version, document, "
            "content_hash, reason, author, created_at) "
            "VALUES (1, 1, 1, '{}', 'h', '', '', '2026-01-01')"
        )
    )
    c.execute(
        text(
            "INSERT INTO runs (id, station, machine_kind, machine_name, control_rate_hz, "
            "profile_version_id, variant, specimen_model, controller, pacing, seed, operator, "
            "state, created_at, end_reason, duration_s, program_duration_s, cycles_target, "
            "cycles_done, rows, ticks, dropped_blocks, missed_deadlines, channels, summary) "
            "VALUES (:id, 'a', 'sim', 'm', 1000, 1, 'v', '{}', '{}', 'fast', 0, '', 'finished', "
            "'2026-01-01', '', 0, 0, 0, 0, 0, 0, 0, 0, '[]', '{}')"
        ),
        {"id": run_id},
    )


def _old_cycles(n: int) -> list[dict[str, object]]:
    """Cycle rows as revision 0007 stored them: Fz 1…n with a gap, a few Mx, some flags."""
    rng = np.random.default_rng(8)
    numbers = [("Fz", k) for k in range(1, n + 1) if not 1500 <= k < 1510] + [
        ("Mx", k) for k in range(1, 6)
    ]
    rows = []
    for channel, k in numbers:
        peak, valley = 62_555.6 + rng.normal(0, 5), 6_255.6 + rng.normal(0, 5)
        rows.append({
            "channel": channel, "cycle": k, "t_start": 1.0 + 0.05 * (k - 1),
            "t_end": 1.0 + 0.05 * k, "peak": peak, "valley": valley, "cmd_peak": 62_555.6,
            "cmd_valley": 6_255.6, "disp_peak": 3.1e-4 + rng.normal(0, 1e-8),
            "disp_valley": 3.1e-5, "stiffness": None if k % 700 == 0 else 2.02e8,
            "energy": rng.normal(0.4, 0.1), "waveform": k in (1, 2, 5, 10, 1000, n),
        })  # fmt: skip
    return rows


def test_0008_packs_the_cycle_rows_into_blocks_and_back(engine: Engine) -> None:
    """Upgrading a database with cycle rows (revision 0007) packs them into blocks the readers
    return as they were (float32 values), across block boundaries and a gap; the downgrade
    unpacks them back into rows."""
    cfg = alembic_config(engine.url.render_as_string(hide_password=False))
    command.upgrade(cfg, "0007")
    old = _old_cycles(2 * cycle_store.BLOCK + 100)
    with engine.begin() as c:
        _run_row(c, 7)
        c.execute(
            text(
                "INSERT INTO cycles (run_id, channel, cycle, t_start, t_end, peak, valley, "
                "cmd_peak, cmd_valley, disp_peak, disp_valley, stiffness, energy, waveform) "
                "VALUES (7, :channel, :cycle, :t_start, :t_end, :peak, :valley, :cmd_peak, "
                ":cmd_valley, :disp_peak, :disp_valley, :stiffness, :energy, :waveform)"
            ),
            old,
        )
    upgrade_to_head(engine)
    with engine.connect() as c:
        blocks = c.execute(
            text("SELECT channel, first_cycle, n FROM cycle_blocks ORDER BY channel, first_cycle")
        ).all()
    # Fz: 1…1024, 1025…1499 (the gap ends a block), 1510…2148; Mx: 1…5
    assert [tuple(b) for b in blocks] == [
        ("Fz", 1, 1024), ("Fz", 1025, 475), ("Fz", 1510, 639), ("Mx", 1, 5)
    ]  # fmt: skip
    with make_sessionmaker(engine)() as s:
        got = cycle_store.read(s, 7, limit=10_000)
        assert cycle_store.waveform_count(s, 7) == 6 + 3  # Fz's six; Mx's 1, 2 and 5
    want = sorted(old, key=lambda r: (r["cycle"], r["channel"]))
    assert [(c.cycle, c.channel) for c in got] == [(r["cycle"], r["channel"]) for r in want]
    for c, r in zip(got, want, strict=True):
        assert (c.t_start, c.t_end, c.waveform) == (r["t_start"], r["t_end"], r["waveform"])
        assert c.peak == float(np.float32(r["peak"]))
        assert c.energy == float(np.float32(r["energy"]))
        assert (c.stiffness is None) == (r["stiffness"] is None)
    command.downgrade(cfg, "0007")
    with engine.connect() as c:
        back = c.execute(
            text(
                "SELECT channel, cycle, t_start, peak, stiffness, waveform FROM cycles "
                "ORDER BY cycle, channel"
            )
        ).all()
        assert "cycle_blocks" not in inspect(engine).get_table_names()
    assert [(b.channel, b.cycle, b.t_start, bool(b.waveform)) for b in back] == [
        (r["channel"], r["cycle"], r["t_start"], r["waveform"]) for r in want
    ]
    assert [b.peak for b in back] == [float(np.float32(r["peak"])) for r in want]
    assert [b.stiffness is None for b in back] == [r["stiffness"] is None for r in want]
