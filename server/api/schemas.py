"""Request and response bodies: separate Create / Update / Public models per resource."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, computed_field

from engine.build import ControllerSettings
from engine.limits import RunLimits

Name = Annotated[str, Field(min_length=1, max_length=80)]
Reason = Annotated[str, Field(max_length=500)]  # required where it is: checked by the service


class _In(BaseModel):
    model_config = ConfigDict(extra="forbid")


class _Out(BaseModel):
    model_config = ConfigDict(from_attributes=True)


# -- profiles ------------------------------------------------------------------------------
class ProfileWrite(_In):
    document: dict[str, Any] = Field(description="the profile (see GET /api/profiles/schema)")
    reason: Annotated[str, Field(max_length=500)] = ""


class ProfileVersionPublic(_Out):
    version: int
    created_at: datetime
    author: str
    reason: str
    content_hash: str


class ProfilePublic(BaseModel):
    name: str
    builtin: bool
    archived: bool
    version: int
    title: str
    variants: list[str]
    duration_s: float
    controller: dict[str, Any] | None = Field(
        None, description="the controller its runs take unless they name one (null: the default)"
    )
    updated_at: datetime


class ProfileDetail(ProfilePublic):
    document: dict[str, Any]


# -- specimens -----------------------------------------------------------------------------
class SpecimenCreate(_In):
    code: Name = Field(description="the lab's specimen ID")
    material: Annotated[str, Field(max_length=120)] = ""
    geometry: dict[str, Any] = Field(default_factory=dict, description="e.g. gauge_length_m")
    notes: Annotated[str, Field(max_length=5000)] = ""
    model: str | dict[str, Any] | None = Field(
        None, description="simulator model: a built-in name or a specimen document"
    )


class SpecimenPublic(_Out):
    id: int
    code: str
    material: str
    geometry: dict[str, Any]
    notes: str
    model: dict[str, Any] | None
    created_at: datetime


# -- runs ----------------------------------------------------------------------------------
class RunCreate(_In):
    profile: Name
    version: Annotated[int, Field(ge=1, le=2**31 - 1)] | None = Field(
        None, description="default: latest"
    )
    variant: Annotated[str, Field(min_length=1, max_length=80)] | None = None
    specimen_id: Annotated[int, Field(ge=1, le=2**31 - 1)] | None = None
    specimen_model: Annotated[str, Field(min_length=1, max_length=120)] | None = Field(
        None, description="built-in simulator specimen (default: the profile's)"
    )
    controller: ControllerSettings | None = Field(
        None,
        description="the run's controller, whole (default: the profile's `controller:`, "
        "else the adaptive controller's defaults)",
    )
    limits: RunLimits | None = Field(
        None, description="the run's (specimen) limits, inside the machine's; off by default"
    )
    reason: Reason = Field("", description="why these limits (required with ``limits``)")
    operator: Annotated[str, Field(max_length=80)] = ""
    pacing: Literal["realtime", "fast"] | None = Field(
        None, description="follow the wall clock (default) or run as fast as possible (sim)"
    )
    seed: Annotated[int, Field(ge=0, le=2**31 - 1)] = 0
    station: (
        Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9._-]+$")] | None
    ) = Field(None, description="the station to run on (default: this console's)")
    start: bool = Field(False, description="start at once")


class LimitsChange(_In):
    """New limits for a run that has not started (null: none beyond the machine's)."""

    limits: RunLimits | None
    reason: Reason = Field("", description="required: the audit trail keeps it")


class Override(_In):
    """Reset of a latched limit trip: the operator's reason is required and audited."""

    reason: Reason = Field("", description="required: why it is safe to go on")


class FatigueProgress(BaseModel):
    channel: str
    runout_cycles: int
    cycles_target: int | None = None


class Progress(BaseModel):
    state: str
    elapsed_s: float
    program_time_s: float
    program_duration_s: float
    percent: float
    eta_s: float | None
    cycles_done: int
    cycles_target: int
    missed_deadlines: int = 0
    lateness: dict[str, float] = Field(default_factory=dict)
    fatigue: FatigueProgress | None = None  # a fatigue run: cycles are its progress


class RunPublic(_Out):
    id: int
    station: str
    machine_kind: str
    machine_name: str
    control_rate_hz: float
    profile: str
    profile_version: int
    variant: str
    specimen_id: int | None
    controller: dict[str, Any]
    limits: dict[str, Any] | None = None
    pacing: str
    seed: int
    operator: str
    state: str
    created_at: datetime
    started_at: datetime | None
    ended_at: datetime | None
    end_reason: str
    duration_s: float
    program_duration_s: float
    cycles_done: int
    cycles_target: int
    rows: int
    ticks: int
    dropped_blocks: int
    missed_deadlines: int
    progress: Progress | None = None


class CheckpointPublic(BaseModel):
    """The checkpoint an interrupted run can be recovered from."""

    taken_at: datetime
    program_time_s: float
    state: str
    cycles_done: int
    rows: int
    bytes: int


class RunDetail(RunPublic):
    specimen_model: dict[str, Any]
    summary: dict[str, Any]
    channels: list[str]
    checkpoint: CheckpointPublic | None = None  # a fatigue run's latest (recover from it)


class RunPage(BaseModel):
    total: int
    items: list[RunPublic]


class EventPublic(_Out):
    id: int
    t: float
    at: datetime
    kind: str
    message: str
    data: dict[str, Any]


class CyclePublic(_Out):
    channel: str
    cycle: int
    t_start: float
    t_end: float
    peak: float
    valley: float
    cmd_peak: float
    cmd_valley: float
    disp_peak: float
    disp_valley: float
    stiffness: float | None  # N/m or N·m/rad: range over the displacement range
    energy: float  # J: the hysteresis loop's area ∮F dx
    waveform: bool = False  # its full samples are stored (fatigue runs: the logged cycles)

    @computed_field  # type: ignore[prop-decorator]
    @property
    def mean(self) -> float:
        return 0.5 * (self.peak + self.valley)

    @computed_field  # type: ignore[prop-decorator]
    @property
    def range(self) -> float:
        return self.peak - self.valley


class AuditPublic(_Out):
    id: int
    at: datetime
    actor: str
    action: str
    target: str
    reason: str
    detail: dict[str, Any]


class MachinePublic(BaseModel):
    station: str
    kind: str
    name: str
    control_rate_hz: float
    connected: bool
    live_run: int | None
    stream_clients: int
    limits: list[dict[str, Any]] = Field(
        default_factory=list,
        description="machine limits: name, kind, enabled, action, tripped (latched in the run)",
    )
    tripped: list[str] = Field(
        default_factory=list,
        description="limits latched in the live run, both layers (machine.*, run.*), until reset",
    )


class AuditPage(BaseModel):
    total: int
    items: list[AuditPublic]


# -- users, login, API keys ----------------------------------------------------------------
Username = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9._@-]+$")]
Password = Annotated[str, Field(min_length=8, max_length=256)]
RoleName = Literal["viewer", "operator", "engineer", "admin"]


class LoginBody(_In):
    username: Annotated[str, Field(min_length=1, max_length=64)]
    password: Annotated[str, Field(min_length=1, max_length=256)]


class UserPublic(_Out):
    id: int
    username: str
    role: RoleName
    active: bool
    created_at: datetime
    created_by: str
    last_login_at: datetime | None


class TokenPublic(BaseModel):
    access_token: str
    token_type: Literal["bearer"] = "bearer"
    expires_in: int
    expires_at: int
    user: UserPublic


class Me(BaseModel):
    username: str
    role: RoleName
    via: Literal["token", "key"]
    key_prefix: str
    expires_at: int | None


class UserCreate(_In):
    username: Username
    password: Password
    role: RoleName = "viewer"


class UserUpdate(_In):
    role: RoleName | None = None
    active: bool | None = None
    password: Password | None = None


class KeyCreate(_In):
    name: Name = Field(description="what the key is for (e.g. the lab script's name)")
    role: RoleName | None = Field(None, description="the key's scope; default and at most yours")
    expires_in_days: Annotated[int, Field(ge=1, le=3650)] | None = None


class KeyPublic(_Out):
    id: int
    name: str
    prefix: str
    role: RoleName
    created_by: str
    created_at: datetime
    expires_at: datetime | None
    revoked_at: datetime | None
    last_used_at: datetime | None


class KeyCreated(KeyPublic):
    key: str = Field(description="the key itself: shown once, store it now")
