"""Test profiles are data: a YAML file validated by pydantic into a :class:`Profile`.

A profile names the paper case it reproduces, its duration, the specimen and one or more
*variants* (e.g. the same test with sine, triangle or rectangular waves). A variant lists the
loaded channels (``Fx .. Mz``, SI: N and N·m); each channel is one segment or a list of segments
(see :mod:`engine.commands` for the waveform conventions). A variant's ``control:`` maps a
channel to its control mode (:mod:`engine.modes`): ``force`` (the default), ``displacement``
(the channel then commands DOF i of the platform pose from its unloaded pose, m or rad) or
``strain`` (δ/L over the specimen's ``geometry.gauge_length_m``, translational DOFs only);
e.g. ``control: {Fz: strain}`` with ``Mz`` left in force is an axial–torsional E2207 test.
``Profile.program`` turns a variant into the :class:`~engine.commands.Program` the run loop
samples.

Two options serve fatigue tests. A periodic segment may say ``compensation: peak_valley``: the
run then corrects its command amplitude and mean cycle by cycle so that the measured peaks and
valleys reach the programmed ones (:mod:`engine.fatigue.compensation`; ``none``, the default,
switches it off). An optional ``fatigue:`` section names the cycled channel and the end-of-test
criteria (:class:`engine.fatigue.EndCriteria`: stable cycle, stiffness drop or displacement
growth, cycles target, runout — 10^7 cycles unless given); ``Profile.end_of_test`` builds the
monitor that ends the run with the criterion as the end reason. Its ``log:`` says which cycles
keep their full waveform (``waveforms: "1-2-5"``, ``final_cycles: 3``); ``Profile.waveform_log``
builds the filter (:mod:`engine.fatigue.recording`) that a fatigue run's samples go through.
``duration_s`` must leave room for the runout: the program clock is only the backstop.

Block loading and load spectra (:mod:`engine.blockspec`, :mod:`engine.fatigue.blocks`): a
channel's last item may be ``waveform: blocks`` (constant-amplitude blocks in the order given)
or ``waveform: spectrum`` (a table of levels ordered low-high-low, …); it becomes one pass of
block segments that the channel repeats (``repeat`` passes, or until the run ends).

A profile may recommend its controller, as a method carries its tuning: ``controller:`` holds
:class:`engine.settings.ControllerSettings` (``kind: pid`` or ``adaptive``, gains, nominal
stiffness, ``estimator: {adaptation: unloading}``, …). A run that names no controller runs on it
(``Profile.controller_settings``); without the section, on the adaptive controller's defaults.
The HCF profiles name the fixed-gain PID: on their bar, plastic in the first loading, the
adaptive controller's RLS adaptation chatters at every reversal.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StringConstraints,
    ValidationError,
    field_validator,
    model_validator,
)

from . import commands
from .blockspec import BlocksSpec, SpectrumSpec
from .config_files import format_validation_error, read_yaml_mapping
from .errors import ConfigError
from .fatigue.compensation import (
    CompensationMode,
    CompensationSettings,
    PeakValleyCompensation,
)
from .fatigue.endoftest import EndCriteria
from .fatigue.monitor import FatigueMonitor
from .fatigue.recording import WaveformLog, WaveformLogSpec
from .fatigue.windows import span_index
from .modes import ControlMode, normalise_modes
from .settings import ControllerSettings
from .waveforms import MAX_FREQUENCY_HZ

PROFILE_SUFFIX = ".yaml"

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Frequency = Annotated[float, Field(gt=0, le=MAX_FREQUENCY_HZ)]
Slug = Annotated[str, StringConstraints(pattern=r"^[a-z0-9]+(?:[-_][a-z0-9]+)*$")]
WrenchName = Literal["Fx", "Fy", "Fz", "Mx", "My", "Mz"]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


# --- segments (one per waveform, tagged by ``waveform``) ---------------------------------------


class _PeriodicSpec(_Model):
    amplitude: NonNegative
    frequency_hz: Frequency
    mean: float = 0.0
    phase_deg: float = 0.0
    duration_s: Positive | None = None
    cycles: Positive | None = None
    # peak_valley: correct the command cycle by cycle so the measured peaks and valleys reach
    # mean ± amplitude. Left out of dumps when off, so existing documents keep their form.
    compensation: CompensationMode = Field("none", exclude_if=lambda v: v == "none")

    @model_validator(mode="after")
    def _one_length(self) -> _PeriodicSpec:
        if self.duration_s is not None and self.cycles is not None:
            raise ValueError("give duration_s or cycles, not both")
        if self.compensation == "peak_valley" and self.amplitude == 0.0:
            raise ValueError("compensation: peak_valley needs an amplitude > 0")
        return self

    def _kwargs(self) -> dict[str, Any]:
        return self.model_dump(exclude={"waveform", "compensation"})


class SineSpec(_PeriodicSpec):
    """``mean + amplitude·sin(2π f τ + phase)``."""

    waveform: Literal["sine"]

    def to_segment(self) -> commands.Sine:
        return commands.Sine(**self._kwargs())


class TriangleSpec(_PeriodicSpec):
    """Triangle with the sine's phase: from the mean going up, peak at a quarter period."""

    waveform: Literal["triangle"]

    def to_segment(self) -> commands.Triangle:
        return commands.Triangle(**self._kwargs())


class SquareSpec(_PeriodicSpec):
    """Rectangular wave, +amplitude on the first half period; ``rise_time_s`` > 0: linear edges."""

    waveform: Literal["square"]
    rise_time_s: NonNegative = 0.0

    @model_validator(mode="after")
    def _rise_below_half_period(self) -> SquareSpec:
        if self.rise_time_s > 0.5 / self.frequency_hz:
            half_period = 0.5 / self.frequency_hz
            raise ValueError(
                f"rise_time_s={self.rise_time_s} exceeds half a period ({half_period:g} s)"
            )
        return self

    def to_segment(self) -> commands.Square:
        return commands.Square(**self._kwargs())


class RampSpec(_Model):
    """Linear from the previous segment's end value (or ``start``) to ``to`` over ``duration_s``."""

    waveform: Literal["ramp"]
    to: float
    duration_s: Positive
    start: float | None = None

    def to_segment(self) -> commands.Ramp:
        return commands.Ramp(to=self.to, duration_s=self.duration_s, start=self.start)


class HoldSpec(_Model):
    """Keep the previous segment's end value (or ``value``); open-ended when last and no length."""

    waveform: Literal["hold"]
    duration_s: Positive | None = None
    value: float | None = None

    def to_segment(self) -> commands.Hold:
        return commands.Hold(duration_s=self.duration_s, value=self.value)


SegmentSpec = Annotated[
    SineSpec | TriangleSpec | SquareSpec | RampSpec | HoldSpec | BlocksSpec | SpectrumSpec,
    Field(discriminator="waveform"),
]
BLOCK_SPECS = (BlocksSpec, SpectrumSpec)


# --- the fatigue section ------------------------------------------------------------------------


class FatigueSpec(EndCriteria):
    """``fatigue:``: the cycled channel and the end-of-test criteria (``control: strain`` needs
    the channel in strain or displacement control, ``force`` in force control)."""

    channel: WrenchName = "Fz"
    # which cycles keep their full waveform (every cycle keeps its summary); left out of dumps
    # when default, so existing documents keep their form
    log: WaveformLogSpec = Field(
        default_factory=WaveformLogSpec, exclude_if=lambda v: v == WaveformLogSpec()
    )

    def criteria(self) -> EndCriteria:
        return EndCriteria(**self.model_dump(exclude={"channel", "log"}))


# --- variants and the profile ------------------------------------------------------------------


class VariantSpec(_Model):
    """One way of running the profile: the loaded channels, optionally another specimen."""

    description: str = ""
    specimen: Annotated[str, Field(min_length=1)] | None = None
    channels: Annotated[dict[WrenchName, list[SegmentSpec]], Field(min_length=1)]
    # channel → control mode; unlisted channels are force-controlled. Left out of dumps when
    # empty, so existing documents keep their form.
    control: dict[WrenchName, ControlMode] = Field(default_factory=dict, exclude_if=lambda v: not v)

    @field_validator("control")
    @classmethod
    def _valid_modes(cls, value: dict[str, ControlMode]) -> dict[str, ControlMode]:
        normalise_modes(value)  # strain on a rotation is refused with the channel named
        return value

    @field_validator("channels", mode="before")
    @classmethod
    def _single_segment_is_a_list(cls, value: Any) -> Any:
        # `Fz: {waveform: sine, ...}` is shorthand for a one-segment list.
        if isinstance(value, dict):
            return {k: [v] if isinstance(v, dict) else v for k, v in value.items()}
        return value

    @model_validator(mode="after")
    def _blocks_last(self) -> VariantSpec:
        for ch, segs in self.channels.items():
            for i, seg in enumerate(segs[:-1]):
                if isinstance(seg, BLOCK_SPECS):
                    raise ValueError(
                        f"channels.{ch}.{i}: {seg.waveform} must be the channel's last segment "
                        "(it repeats to the end of the program)"
                    )
        return self

    def segments(self) -> dict[str, list[commands.Segment]]:
        """Channel → its command segments (a blocks or spectrum item: one pass of blocks)."""
        out: dict[str, list[commands.Segment]] = {}
        for name, segs in self.channels.items():
            out[name] = []
            for s in segs:
                out[name].extend(
                    s.to_segments() if isinstance(s, BLOCK_SPECS) else [s.to_segment()]
                )
        return out

    def repeats(self) -> dict[str, commands.Repeat]:
        """Channel → the repeat of its blocks or spectrum (the last item)."""
        return {
            name: commands.Repeat(first=len(segs) - 1, passes=segs[-1].repeat)
            for name, segs in self.channels.items()
            if isinstance(segs[-1], BLOCK_SPECS)
        }

    def item_index(self, channel: str, segment: int) -> int:
        """The index in the file's list of the item a program segment comes from."""
        return min(segment, len(self.channels[channel]) - 1)  # type: ignore[index]

    def compensated_segments(self) -> dict[str, list[int]]:
        """Channel → indices of its program segments with ``compensation: peak_valley``."""
        out: dict[str, list[int]] = {}
        for name, segs in self.channels.items():
            idx: list[int] = []
            for i, s in enumerate(segs):
                if getattr(s, "compensation", "none") == "none":
                    continue
                n = len(s.to_segments()) if isinstance(s, BLOCK_SPECS) else 1
                idx.extend(range(i, i + n))  # a blocks item is last: its blocks follow on
            if idx:
                out[name] = idx
        return out


class Profile(_Model):
    """A whole profile file (see ``profiles/*.yaml``)."""

    name: Slug
    title: str = ""
    description: str = ""
    reference: str = ""
    duration_s: Positive
    specimen: Annotated[str, Field(min_length=1)] | None = None
    default_variant: str
    variants: Annotated[dict[Slug, VariantSpec], Field(min_length=1)]
    fatigue: FatigueSpec | None = Field(None, exclude_if=lambda v: v is None)
    controller: ControllerSettings | None = Field(
        None,
        exclude_if=lambda v: v is None,
        description="the controller a run takes unless it names one (default: the adaptive "
        "controller's defaults)",
    )

    @model_validator(mode="after")
    def _consistent(self) -> Profile:
        problems: list[str] = []
        if self.default_variant not in self.variants:
            problems.append(
                f"default_variant: {self.default_variant!r} is not a variant; "
                f"variants are {', '.join(self.variants)}"
            )
        for vname, variant in self.variants.items():
            repeats = variant.repeats()
            for ch, segs in variant.segments().items():
                for i, msg in commands.timing_problems(segs, self.duration_s, repeats.get(ch)):
                    j = variant.item_index(ch, i)
                    problems.append(f"variants.{vname}.channels.{ch}.{j}: {msg}")
            problems.extend(self._mode_problems(vname, variant))
        if not problems and self.fatigue is not None:
            problems.extend(self._fatigue_problems(self.fatigue))
        if problems:
            raise ValueError("\n".join(problems))
        return self

    def _mode_problems(self, vname: str, variant: VariantSpec) -> list[str]:
        """Peak/valley compensation is for force channels; the fatigue section's control must
        be the cycled channel's (strain control: strain or displacement)."""
        out: list[str] = []
        control: dict[str, ControlMode] = {str(k): m for k, m in variant.control.items()}
        for ch, idx in variant.compensated_segments().items():
            mode = control.get(ch, "force")
            if mode != "force":
                out.append(
                    f"variants.{vname}.channels.{ch}.{variant.item_index(ch, idx[0])}"
                    ".compensation: peak_valley "
                    f"corrects force peaks; {ch} is in {mode} control"
                )
        if self.fatigue is not None:
            ch = self.fatigue.channel
            mode = variant.control.get(ch, "force")
            if (mode == "force") != (self.fatigue.control == "force"):
                out.append(
                    f"fatigue.control: {self.fatigue.control} control, but the cycled channel "
                    f"{ch} is in {mode} control in variant {vname} (variants.{vname}.control)"
                )
        return out

    def _fatigue_problems(self, fatigue: FatigueSpec) -> list[str]:
        """The cycled channel must cycle in every variant, long enough for the runout."""
        out: list[str] = []
        ch, runout = fatigue.channel, fatigue.runout_cycles
        for vname in self.variants:
            spans = span_index(self.program(vname), ch)
            if not spans:
                out.append(
                    f"variants.{vname}.channels: fatigue.channel {ch} needs a periodic segment "
                    "(sine, triangle or square) in every variant"
                )
                continue
            n = spans.windows_before(self.duration_s)
            if n < runout:
                out.append(
                    f"duration_s: {self.duration_s:g} s holds {n} cycles of {ch} in variant "
                    f"{vname}, fewer than fatigue.runout_cycles ({runout}): the program would "
                    "end before the runout"
                )
        return out

    @property
    def variant_names(self) -> tuple[str, ...]:
        return tuple(self.variants)

    def variant(self, name: str | None = None) -> VariantSpec:
        """The named variant, or the default one when ``name`` is None.

        Raises:
            ConfigError: no such variant (the message lists the available ones).
        """
        key = self.default_variant if name is None else name
        try:
            return self.variants[key]
        except KeyError:
            raise ConfigError(
                f"profile {self.name}: unknown variant {key!r}; "
                f"available: {', '.join(self.variants)}"
            ) from None

    def specimen_for(self, variant: str | None = None) -> str | None:
        """The specimen a variant runs on: its own override, else the profile's."""
        return self.variant(variant).specimen or self.specimen

    def controller_settings(self) -> ControllerSettings:
        """The controller a run of this profile takes unless it names one."""
        return self.controller if self.controller is not None else ControllerSettings()

    def program(self, variant: str | None = None) -> commands.Program:
        """The command program of a variant (the default one when ``variant`` is None)."""
        v = self.variant(variant)
        control: dict[str, ControlMode] = {str(k): m for k, m in v.control.items()}
        return commands.Program(
            v.segments(), duration_s=self.duration_s, control=control, repeat=v.repeats()
        )

    def compensation(
        self, variant: str | None = None, settings: CompensationSettings | None = None
    ) -> PeakValleyCompensation | None:
        """The peak/valley compensation of a variant (None when no segment asks for it)."""
        segments = self.variant(variant).compensated_segments()
        if not segments:
            return None
        return PeakValleyCompensation(self.program(variant), segments, settings)

    def end_of_test(self, variant: str | None = None) -> FatigueMonitor | None:
        """The fatigue end-of-test monitor of a variant (None without a ``fatigue`` section)."""
        if self.fatigue is None:
            return None
        return FatigueMonitor(self.program(variant), self.fatigue.channel, self.fatigue.criteria())

    def waveform_log(self, variant: str | None = None) -> WaveformLog | None:
        """What a fatigue run of a variant stores (None without a ``fatigue`` section: every
        recorded row is stored)."""
        if self.fatigue is None:
            return None
        log = self.fatigue.log
        return WaveformLog(
            self.program(variant),
            self.fatigue.channel,
            log.schedule(),
            final_cycles=log.final_cycles,
        )

    @classmethod
    def json_schema(cls) -> dict[str, Any]:
        """JSON Schema of a profile file, for editors and the UI."""
        schema = cls.model_json_schema()
        # Validation normalises a lone segment into a list before the type check, so the schema
        # pydantic derives says "array" only; the file format also allows the single mapping.
        channels = schema["$defs"]["VariantSpec"]["properties"]["channels"]
        as_list = channels["additionalProperties"]
        channels["additionalProperties"] = {"anyOf": [as_list["items"], as_list]}
        return schema


def profile_from_dict(data: dict[str, Any], source: str = "<dict>") -> Profile:
    """Validate a parsed profile; raises ConfigError with one ``loc: msg`` line per problem."""
    try:
        return Profile.model_validate(data)
    except ValidationError as err:
        raise ConfigError(format_validation_error(err, source, "profile file")) from err


def load_profile(path: str | Path) -> Profile:
    """Read and validate a profile file.

    Raises:
        ConfigError: the file cannot be read, is not YAML, or is not a valid profile.
    """
    return profile_from_dict(read_yaml_mapping(path, "profile file"), str(path))


def available_profiles(search_dirs: Sequence[Path]) -> list[str]:
    """Names of the built-in profiles (``<dir>/<name>.yaml``), first directory wins, sorted."""
    names: set[str] = set()
    for d in search_dirs:
        if d.is_dir():
            names.update(p.stem for p in d.glob(f"*{PROFILE_SUFFIX}") if p.is_file())
    return sorted(names)


def find_profile(name_or_path: str | Path, search_dirs: Sequence[Path]) -> Path:
    """Resolve a built-in profile name to ``<dir>/<name>.yaml`` (first hit), or accept a path.

    Anything with a directory part or a ``.yaml``/``.yml`` suffix is taken as a path and must
    exist; a bare name is looked up in ``search_dirs`` first, then tried as a path.

    Raises:
        ConfigError: nothing found; the message lists the available names.
    """
    p = Path(name_or_path)
    if len(p.parts) > 1 or p.suffix in (".yaml", ".yml"):
        if p.is_file():
            return p
        raise ConfigError(f"profile file {p} not found")
    for d in search_dirs:
        candidate = d / f"{p.name}{PROFILE_SUFFIX}"
        if candidate.is_file():
            return candidate
    if p.is_file():
        return p
    names = available_profiles(search_dirs) or ["(none)"]
    dirs = ", ".join(str(d) for d in search_dirs) or "(no directories)"
    raise ConfigError(
        f"unknown profile {str(name_or_path)!r}; available: {', '.join(names)} (searched {dirs})"
    )
