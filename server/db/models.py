"""The console's schema (SQLAlchemy 2.x); ``migrations/`` must match it (``alembic check``).

Tables:
    profiles / profile_versions  a profile is a name; editing it adds a version, runs point at one.
    specimens                    the lab's specimen records (ID, material, geometry; sim model).
    runs                         one test run: what ran, on which machine, how it ended.
    sample_blocks                every control tick of a run, in binary blocks (see samples.py).
    cycle_blocks                 per-cycle summaries per channel, packed in blocks of cycles.
    cycle_waveforms              the cycles whose full samples are stored.
    events                       state changes, limit trips, faults of a run.
    audit_log                    append-only record of who did what (triggers refuse edits).
    users / api_keys             people who log in (argon2 hashes) and automation keys (SHA-256).
    revoked_tokens               login tokens ended by logout (by jti) until they would expire.
    run_checkpoints              the state to resume a long run from after a crash (one per run).
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any, ClassVar

from sqlalchemy import (
    JSON,
    BigInteger,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    MetaData,
    String,
    Text,
    UniqueConstraint,
    text,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

NAMING_CONVENTION = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


def utcnow() -> datetime:
    return datetime.now(UTC)


class Base(DeclarativeBase):
    metadata = MetaData(naming_convention=NAMING_CONVENTION)
    type_annotation_map: ClassVar[dict[Any, Any]] = {dict[str, Any]: JSON, list[Any]: JSON}


Timestamp = DateTime(timezone=True)


class Profile(Base):
    __tablename__ = "profiles"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(80), unique=True)
    builtin: Mapped[bool] = mapped_column(Boolean, default=False)
    archived: Mapped[bool] = mapped_column(Boolean, default=False)
    created_at: Mapped[datetime] = mapped_column(Timestamp, default=utcnow)


class ProfileVersion(Base):
    __tablename__ = "profile_versions"
    __table_args__ = (UniqueConstraint("profile_id", "version"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    profile_id: Mapped[int] = mapped_column(ForeignKey("profiles.id"), index=True)
    version: Mapped[int] = mapped_column(Integer)
    document: Mapped[dict[str, Any]] = mapped_column(JSON)
    content_hash: Mapped[str] = mapped_column(String(64))
    reason: Mapped[str] = mapped_column(Text, default="")
    author: Mapped[str] = mapped_column(String(80), default="")
    created_at: Mapped[datetime] = mapped_column(Timestamp, default=utcnow)


class Specimen(Base):
    __tablename__ = "specimens"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    code: Mapped[str] = mapped_column(String(80), unique=True)
    material: Mapped[str] = mapped_column(String(120), default="")
    geometry: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    notes: Mapped[str] = mapped_column(Text, default="")
    model: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    created_at: Mapped[datetime] = mapped_column(Timestamp, default=utcnow)


# States in which a run holds its station's machine (server/store/runs.py HOLDING).
# A latched trip (held, cleared, unloading) still holds it: nothing else may move it until reset.
HOLDING_STATES = (
    "starting",
    "armed",
    "running",
    "paused",
    "stopping",
    "held",
    "cleared",
    "unloading",
)
_HOLDING_SQL = "state IN (" + ", ".join(f"'{s}'" for s in HOLDING_STATES) + ")"


class Run(Base):
    __tablename__ = "runs"
    # One run holds a station's machine at a time, whichever console asks: the database is the
    # arbiter (a partial unique index; SQLite and PostgreSQL both have them).
    __table_args__ = (
        Index(
            "uq_runs_station_holding",
            "station",
            unique=True,
            sqlite_where=text(_HOLDING_SQL),
            postgresql_where=text(_HOLDING_SQL),
        ),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    station: Mapped[str] = mapped_column(String(64), index=True)
    machine_kind: Mapped[str] = mapped_column(String(32))
    machine_name: Mapped[str] = mapped_column(String(120))
    control_rate_hz: Mapped[float] = mapped_column(Float)
    profile_version_id: Mapped[int] = mapped_column(ForeignKey("profile_versions.id"), index=True)
    variant: Mapped[str] = mapped_column(String(80))
    specimen_id: Mapped[int | None] = mapped_column(ForeignKey("specimens.id"), nullable=True)
    specimen_model: Mapped[dict[str, Any]] = mapped_column(JSON)
    controller: Mapped[dict[str, Any]] = mapped_column(JSON)
    limits: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)  # run (inner) layer
    pacing: Mapped[str] = mapped_column(String(16))
    seed: Mapped[int] = mapped_column(Integer, default=0)
    operator: Mapped[str] = mapped_column(String(80), default="")
    state: Mapped[str] = mapped_column(String(16), index=True)
    created_at: Mapped[datetime] = mapped_column(Timestamp, default=utcnow, index=True)
    started_at: Mapped[datetime | None] = mapped_column(Timestamp, nullable=True)
    ended_at: Mapped[datetime | None] = mapped_column(Timestamp, nullable=True)
    end_reason: Mapped[str] = mapped_column(Text, default="")
    duration_s: Mapped[float] = mapped_column(Float, default=0.0)
    program_duration_s: Mapped[float] = mapped_column(Float, default=0.0)
    cycles_target: Mapped[int] = mapped_column(BigInteger, default=0)
    cycles_done: Mapped[int] = mapped_column(BigInteger, default=0)
    rows: Mapped[int] = mapped_column(BigInteger, default=0)
    ticks: Mapped[int] = mapped_column(BigInteger, default=0)
    dropped_blocks: Mapped[int] = mapped_column(Integer, default=0)
    missed_deadlines: Mapped[int] = mapped_column(Integer, default=0)
    channels: Mapped[list[Any]] = mapped_column(JSON)
    summary: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)


class SampleBlock(Base):
    __tablename__ = "sample_blocks"
    __table_args__ = (UniqueConstraint("run_id", "seq"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id"), index=True)
    seq: Mapped[int] = mapped_column(Integer)
    first_row: Mapped[int] = mapped_column(BigInteger)
    n_rows: Mapped[int] = mapped_column(Integer)
    t_start: Mapped[float] = mapped_column(Float)
    t_end: Mapped[float] = mapped_column(Float)
    codec: Mapped[str] = mapped_column(String(16))
    data: Mapped[bytes] = mapped_column(LargeBinary)


class CycleBlock(Base):
    """The summaries of up to ``server.store.cycles.BLOCK`` consecutive cycles of one channel.

    Cycles ``first_cycle`` … ``first_cycle + n - 1``, packed as columns in ``data`` (float64
    times, float32 values, shuffled and zlib-compressed: ``server/store/cycles.py``). A fatigue
    run reaches 10^7 cycles: ~16 B a cycle this way (0.16 GB), 115 B as a row per cycle. The writer
    rewrites a run's last block while it fills.
    """

    __tablename__ = "cycle_blocks"
    __table_args__ = (UniqueConstraint("run_id", "channel", "first_cycle"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id"))
    channel: Mapped[str] = mapped_column(String(8))
    first_cycle: Mapped[int] = mapped_column(BigInteger)
    n: Mapped[int] = mapped_column(Integer)
    codec: Mapped[str] = mapped_column(String(16))
    data: Mapped[bytes] = mapped_column(LargeBinary)


class CycleWaveform(Base):
    """A cycle whose full samples are stored (a fatigue run's logged and final cycles)."""

    __tablename__ = "cycle_waveforms"

    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id"), primary_key=True)
    channel: Mapped[str] = mapped_column(String(8), primary_key=True)
    cycle: Mapped[int] = mapped_column(BigInteger, primary_key=True)


class RunCheckpoint(Base):
    """The latest checkpoint of a run (engine.checkpoint), replaced by each newer one.

    It is committed in the same transaction as the sample blocks and cycles it covers (the
    writer holds back what comes after it), so the stored data always end exactly where the
    checkpoint does: a resumed run continues from there without a repeated or missing cycle.
    """

    __tablename__ = "run_checkpoints"

    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id"), primary_key=True)
    taken_at: Mapped[datetime] = mapped_column(Timestamp, default=utcnow)
    program_time_s: Mapped[float] = mapped_column(Float)
    state: Mapped[str] = mapped_column(String(16))
    cycles_done: Mapped[int] = mapped_column(BigInteger)
    rows: Mapped[int] = mapped_column(BigInteger)  # stored sample rows it covers
    next_seq: Mapped[int] = mapped_column(Integer)  # the next sample block's seq
    loop_state: Mapped[bytes] = mapped_column(LargeBinary)
    log_state: Mapped[bytes | None] = mapped_column(LargeBinary, nullable=True)


class Event(Base):
    __tablename__ = "events"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    run_id: Mapped[int] = mapped_column(ForeignKey("runs.id"), index=True)
    t: Mapped[float] = mapped_column(Float)
    at: Mapped[datetime] = mapped_column(Timestamp, default=utcnow)
    kind: Mapped[str] = mapped_column(String(32), index=True)
    message: Mapped[str] = mapped_column(Text)
    data: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)


class AuditEntry(Base):
    __tablename__ = "audit_log"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    at: Mapped[datetime] = mapped_column(Timestamp, default=utcnow, index=True)
    actor: Mapped[str] = mapped_column(String(80), index=True)
    action: Mapped[str] = mapped_column(String(64), index=True)
    target: Mapped[str] = mapped_column(String(120), default="", index=True)
    reason: Mapped[str] = mapped_column(Text, default="")
    detail: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)


# -- users, roles and API keys (server/auth) ------------------------------------------------
class User(Base):
    """A person who logs in; ``role`` is one of server.auth.Role (viewer < … < admin)."""

    __tablename__ = "users"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    username: Mapped[str] = mapped_column(String(80), unique=True)
    password_hash: Mapped[str] = mapped_column(String(255))  # argon2id, PHC string
    role: Mapped[str] = mapped_column(String(16))
    active: Mapped[bool] = mapped_column(Boolean, default=True)
    created_at: Mapped[datetime] = mapped_column(Timestamp, default=utcnow)
    created_by: Mapped[str] = mapped_column(String(80), default="")
    last_login_at: Mapped[datetime | None] = mapped_column(Timestamp, nullable=True)


class ApiKey(Base):
    """An automation client's key: only its SHA-256 is stored; ``prefix`` identifies it."""

    __tablename__ = "api_keys"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(80))
    prefix: Mapped[str] = mapped_column(String(16))
    key_hash: Mapped[str] = mapped_column(String(64), unique=True)
    role: Mapped[str] = mapped_column(String(16))  # the key's scope: at most its owner's role
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id"), index=True)
    created_by: Mapped[str] = mapped_column(String(80))
    created_at: Mapped[datetime] = mapped_column(Timestamp, default=utcnow)
    expires_at: Mapped[datetime | None] = mapped_column(Timestamp, nullable=True)
    revoked_at: Mapped[datetime | None] = mapped_column(Timestamp, nullable=True)
    last_used_at: Mapped[datetime | None] = mapped_column(Timestamp, nullable=True)


class RevokedToken(Base):
    """A login token ended by logout, by its ``jti``; the row is pruned once the token expires."""

    __tablename__ = "revoked_tokens"

    jti: Mapped[str] = mapped_column(String(64), primary_key=True)
    user_id: Mapped[int] = mapped_column(Integer)
    expires_at: Mapped[datetime] = mapped_column(Timestamp, index=True)
    revoked_at: Mapped[datetime] = mapped_column(Timestamp, default=utcnow)
