"""Test profiles are data: a YAML file validated by pydantic into a :class:`Profile`.

A profile names the paper case it reproduces, its duration, the specimen and one or more
*variants* (e.g. the same test with sine, triangle or rectangular waves). A variant lists the
loaded channels (``Fx .. Mz``, SI: N and N·m); each channel is one segment or a list of segments
(see :mod:`engine.commands` for the waveform conventions). ``Profile.program`` turns a variant into
the :class:`~engine.commands.Program` the run loop samples.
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
from .config_files import format_validation_error, read_yaml_mapping
from .errors import ConfigError

MAX_FREQUENCY_HZ = 100.0  # well above what a ball-screw hexapod follows at full load; typo guard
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

    @model_validator(mode="after")
    def _one_length(self) -> _PeriodicSpec:
        if self.duration_s is not None and self.cycles is not None:
            raise ValueError("give duration_s or cycles, not both")
        return self

    def _kwargs(self) -> dict[str, Any]:
        return self.model_dump(exclude={"waveform"})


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
    SineSpec | TriangleSpec | SquareSpec | RampSpec | HoldSpec, Field(discriminator="waveform")
]


# --- variants and the profile ------------------------------------------------------------------


class VariantSpec(_Model):
    """One way of running the profile: the loaded channels, optionally another specimen."""

    description: str = ""
    specimen: Annotated[str, Field(min_length=1)] | None = None
    channels: Annotated[dict[WrenchName, list[SegmentSpec]], Field(min_length=1)]

    @field_validator("channels", mode="before")
    @classmethod
    def _single_segment_is_a_list(cls, value: Any) -> Any:
        # `Fz: {waveform: sine, ...}` is shorthand for a one-segment list.
        if isinstance(value, dict):
            return {k: [v] if isinstance(v, dict) else v for k, v in value.items()}
        return value

    def segments(self) -> dict[str, list[commands.Segment]]:
        return {name: [s.to_segment() for s in segs] for name, segs in self.channels.items()}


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

    @model_validator(mode="after")
    def _consistent(self) -> Profile:
        problems: list[str] = []
        if self.default_variant not in self.variants:
            problems.append(
                f"default_variant: {self.default_variant!r} is not a variant; "
                f"variants are {', '.join(self.variants)}"
            )
        for vname, variant in self.variants.items():
            for ch, segs in variant.segments().items():
                for i, msg in commands.timing_problems(segs, self.duration_s):
                    problems.append(f"variants.{vname}.channels.{ch}.{i}: {msg}")
        if problems:
            raise ValueError("\n".join(problems))
        return self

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

    def program(self, variant: str | None = None) -> commands.Program:
        """The command program of a variant (the default one when ``variant`` is None)."""
        return commands.Program(self.variant(variant).segments(), duration_s=self.duration_s)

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
