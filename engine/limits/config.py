"""The limits file, validated by pydantic: what is limited, where, and what a trip does.

Two layers, nested as on the commercial consoles: the **machine** limits (outer: what protects the
frame, the drives and the load cells; ``engine/data/limits-default.yaml``) and the **run** limits
(inner: what protects this specimen; passed per run, ``build_run(..., limits=RunLimits(...))``).
Both layers are checked every tick, so an inner limit can only tighten the outer one.

Units are SI (N, N·m, m, rad). Six-wide lists are ``[Fx, Fy, Fz, Mx, My, Mz]`` for the wrench,
``[x, y, z, rx, ry, rz]`` for displacement, legs 1…6 for the leg channels; ``null`` means "no
limit on that channel". A limit does nothing until ``enabled``.

Actions form a ladder, ``indicate < hold < stop < disable`` (see :mod:`engine.limits`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..config_files import load_config, validate_config

Action = Literal["indicate", "hold", "stop", "disable"]
ACTIONS: tuple[Action, ...] = ("indicate", "hold", "stop", "disable")
RANK: dict[str, int] = {a: i for i, a in enumerate(ACTIONS)}  # the ladder

Six = Annotated[tuple[float | None, ...], Field(min_length=6, max_length=6)]
SixPositive = Annotated[
    tuple[Annotated[float, Field(gt=0)] | None, ...], Field(min_length=6, max_length=6)
]
Ticks = Annotated[int, Field(ge=1, le=100_000)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Bounds(_Model):
    """A band on a six-wide channel group: ``lower ≤ x ≤ upper`` and ``|x| ≤ abs``."""

    enabled: bool = False
    lower: Six | None = None
    upper: Six | None = None
    abs_: SixPositive | None = Field(None, alias="abs")
    action: Action = "stop"
    persistence_ticks: Ticks = Field(1, description="ticks outside before it trips")

    @model_validator(mode="after")
    def _consistent(self) -> Bounds:
        if self.lower is not None and self.upper is not None:
            for i, (lo, hi) in enumerate(zip(self.lower, self.upper, strict=True)):
                if lo is not None and hi is not None and not lo < hi:
                    raise ValueError(f"channel {i + 1}: lower {lo} must be below upper {hi}")
        if self.enabled and all(
            v is None or all(x is None for x in v) for v in (self.lower, self.upper, self.abs_)
        ):
            raise ValueError("an enabled limit needs a threshold (lower, upper or abs)")
        return self


class StrokeLimit(_Model):
    """Nut position within home ± (stroke/2 − margin) on every leg (the stroke is the machine's)."""

    enabled: bool = False
    margin_m: Annotated[float, Field(ge=0)] = 0.005
    action: Action = "hold"
    persistence_ticks: Ticks = 1


class FollowingError(_Model):
    """|commanded − measured wrench| per DOF, ignored until it lasts ``persistence_ticks``."""

    enabled: bool = False
    abs_: SixPositive = Field((None,) * 6, alias="abs")
    action: Action = "hold"
    persistence_ticks: Ticks = 10


class SpecimenProtect(_Model):
    """A small force window while a specimen is mounted and no test runs (state ARMED)."""

    enabled: bool = False
    abs_: SixPositive = Field((500.0, 500.0, 500.0, 10.0, 10.0, 10.0), alias="abs")
    action: Action = "hold"
    persistence_ticks: Ticks = 1


class BreakDetect(_Model):
    """Specimen break in force control, from measured signals only.

    On a DOF that carries a real command (``|F_cmd| ≥ min_command`` and ``≥ gate`` × the run's
    peak ``|F_cmd|`` on it), the measured force is *following* once ``F·sign(F_cmd) ≥ follow ×
    |F_cmd|``. A break is a following DOF whose measured force collapses below ``collapse ×
    |F_cmd|`` for ``persistence_ticks`` in a row: the specimen no longer answers the load, and
    the force loop would drive the actuators to their end stops. A command reversal (measured
    force of the opposite sign) or an unloaded DOF ends *following*, so the lag of a square-wave
    step is not a break.
    """

    enabled: bool = False
    min_command: SixPositive = (500.0, 500.0, 500.0, 5.0, 5.0, 5.0)
    gate: Annotated[float, Field(ge=0, lt=1)] = 0.3
    follow: Annotated[float, Field(gt=0, le=1)] = 0.5
    collapse: Annotated[float, Field(gt=0, lt=1)] = 0.1
    action: Action = "hold"
    persistence_ticks: Ticks = 20

    @model_validator(mode="after")
    def _collapse_below_follow(self) -> BreakDetect:
        if not self.collapse < self.follow:
            raise ValueError(f"collapse {self.collapse} must be below follow {self.follow}")
        return self


class LimitSet(_Model):
    """One layer of limits (machine or run)."""

    wrench: Bounds = Bounds()  # force and moment: the measured wrench on the specimen
    displacement: Bounds = Bounds()  # displacement and rotation of the platform
    leg_stroke: StrokeLimit = StrokeLimit()
    leg_force: Bounds = Bounds()  # tared load cells
    following_error: FollowingError = FollowingError()
    specimen_protect: SpecimenProtect = SpecimenProtect()
    break_detect: BreakDetect = BreakDetect()


WatchAction = Literal["hold", "stop"]


class DeadlineWatch(_Model):
    enabled: bool = True
    count: Ticks = Field(50, description="missed control deadlines in a row before it trips")
    late_after_periods: Annotated[float, Field(gt=0)] = 1.0
    action: WatchAction = "stop"


class StaleWatch(_Model):
    enabled: bool = True
    count: Ticks = Field(10, description="ticks without the reading's timestamp advancing")
    action: WatchAction = "hold"


class NonFiniteWatch(_Model):
    """Always on: a command is never computed from a non-finite value."""

    action: WatchAction = "hold"


class WatchdogConfig(_Model):
    deadlines: DeadlineWatch = DeadlineWatch()
    stale: StaleWatch = StaleWatch()
    non_finite: NonFiniteWatch = NonFiniteWatch()


class MachineLimits(LimitSet):
    """The machine's (outer) layer, with the watchdog."""

    watchdog: WatchdogConfig = WatchdogConfig()


class RunLimits(LimitSet):
    """A run's (inner, specimen) layer: everything off unless the run's setup enables it."""


class LimitsFile(_Model):
    """The ``limits:`` section (its own file now; it can move into the machine file as is)."""

    limits: MachineLimits


MACHINE_OFF = MachineLimits(
    watchdog=WatchdogConfig(deadlines=DeadlineWatch(enabled=False), stale=StaleWatch(enabled=False))
)
"""No limits and no watchdog beyond the non-finite guard (which is always on)."""


def limits_from_dict(data: dict[str, Any], source: str = "<dict>") -> MachineLimits:
    """Validate a parsed limits file; raises ConfigError naming the field."""
    return validate_config(LimitsFile, data, source, "limits file").limits


LIMITS_FILE_ENV = "HEXATEST_LIMITS_FILE"


def load_limits(path: str | Path | None = None) -> MachineLimits:
    """Load a limits file; with ``path`` None the site's (``HEXATEST_LIMITS_FILE``, for the
    console, its status bar and every run's engine process alike) or else the default shipped
    with the package."""
    if path is None:
        path = os.environ.get(LIMITS_FILE_ENV) or None
    return load_config(LimitsFile, path, "limits-default.yaml", "limits file").limits
