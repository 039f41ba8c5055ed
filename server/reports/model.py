"""The report model: everything a run report shows, in SI units, independent of the output format.

The API and the CLI fill a :class:`RunReport` from the store; :func:`render_html` and
:func:`render_pdf` turn the same model into the two documents.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Station:
    """The machine the run ran on."""

    name: str
    kind: str  # "sim", "can-emulated", "can"
    control_rate_hz: float


@dataclass(frozen=True)
class SpecimenInfo:
    """The specimen as recorded for the run.

    ``geometry`` keys carry their unit in the name (``gauge_length_m``, ``diameter_m``,
    ``area_m2``); ``stiffness`` is the nominal diagonal [kx, ky, kz, krx, kry, krz] in N/m and
    N·m/rad, when known.
    """

    id: str
    material: str = ""
    geometry: Mapping[str, Any] = field(default_factory=dict)
    notes: str = ""
    stiffness: Sequence[float] | None = None


@dataclass(frozen=True)
class ProfileInfo:
    """The exact profile version the run executed (``document`` is the profile file as a dict)."""

    name: str
    version: int
    document: Mapping[str, Any]
    variant: str | None = None

    @property
    def variant_name(self) -> str | None:
        """The variant that ran: the given one, else the document's default."""
        return self.variant or self.document.get("default_variant")

    def channels(self) -> dict[str, list[dict[str, Any]]]:
        """Loaded channel → its segments (as dicts) for the variant that ran; {} if unknown."""
        variant = self.document.get("variants", {}).get(self.variant_name or "", {})
        raw = variant.get("channels", {}) if isinstance(variant, Mapping) else {}
        return {k: [v] if isinstance(v, Mapping) else list(v) for k, v in raw.items()}


@dataclass(frozen=True, eq=False)
class FatigueResult:
    """What a fatigue run adds to its report (SI: N, m, Pa).

    Attributes:
        channel: the cycled channel ("Fz").
        control: "force" (an S–N point) or "strain" (an ε–N point).
        cycles: cycles run: the end-of-test monitor's count when it ended the test, else the
            last summarised cycle.
        end_kind: the end criterion (runout, stiffness-drop, …), None if the test did not end
            by one (stopped, tripped).
        trend: summaries of the channel's cycles, log-spaced over the test (cycle, peak,
            valley, disp_peak, disp_valley, stiffness, energy).
        loops: (cycle, displacement, load) of some cycles whose full samples are stored.
        life: the specimen's :class:`engine.fatigue.LifeModel`, None when it has no fatigue law.
        area_m2: the stress area; gauge_length_m: the strain gauge length (None: unknown).
    """

    channel: str
    control: str
    cycles: int
    end_kind: str | None
    trend: Sequence[Mapping[str, Any]] = ()
    loops: Sequence[tuple[int, NDArray[np.float64], NDArray[np.float64]]] = ()
    life: Any = None
    area_m2: float | None = None
    gauge_length_m: float | None = None

    @property
    def failed(self) -> bool:
        return self.end_kind not in (None, "runout", "cycles-target")


@dataclass(frozen=True, eq=False)
class RunReport:
    """One run, ready to render.

    Attributes:
        run_id: the run's ID in the store.
        title: report title (e.g. the profile title and the specimen).
        station: the machine.
        specimen: the specimen.
        profile: the exact profile version.
        controller: controller settings as stored (kind, gains, nominal stiffness, estimator).
        operator: who ran the test.
        created_at: when the run was created.
        started_at: when it started (None if it never did).
        ended_at: when it ended.
        end_state: final state (finished, aborted, fault).
        end_reason: why it ended ("program completed", a limit trip, a fault).
        figures: the result figures of ``server.outputs.run_figures`` (``dofs``, and ``drop``,
            ``before_drop``, ``after_drop`` for a stiffness drop).
        data: samples (rows × engine.channels.NAMES, SI), possibly decimated; None: no plots.
        cycles: per-cycle summaries: cycle, channel, peak, valley, mean, range (SI).
        events: t [s], kind, message.
        audit: at, actor, action, detail.
        control_mode: "force" (this machine's wrench control), or "strain"/"displacement".
        environment: test environment as reported (e.g. temperature, humidity), if given.
        failure_criterion: the criterion that defines failure, if the test has one.
        fatigue: the fatigue results (a run whose profile has a ``fatigue`` section).
        cycles_total: cycle rows stored, when ``cycles`` holds only some of them.
    """

    run_id: int | str
    title: str
    station: Station
    specimen: SpecimenInfo
    profile: ProfileInfo
    controller: Mapping[str, Any]
    operator: str
    created_at: datetime | None
    started_at: datetime | None
    ended_at: datetime | None
    end_state: str
    end_reason: str
    figures: Mapping[str, Any]
    data: NDArray[np.float64] | None = None
    cycles: Sequence[Mapping[str, Any]] = ()
    events: Sequence[Mapping[str, Any]] = ()
    audit: Sequence[Mapping[str, Any]] = ()
    control_mode: str = "force"
    environment: Mapping[str, str] = field(default_factory=dict)
    failure_criterion: str | None = None
    fatigue: FatigueResult | None = None
    cycles_total: int | None = None
