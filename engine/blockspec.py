"""Profile schema of block loading and load spectra: a channel segment ``waveform: blocks`` or
``waveform: spectrum`` (pydantic, validated into :mod:`engine.fatigue.blocks`).

Blocks, the sequence as given::

    - waveform: blocks
      frequency_hz: 20.0          # every block's, unless a block gives its own
      shape: sine                 # or triangle (the cycles' waveform)
      compensation: peak_valley   # per level (engine.fatigue.compensation)
      repeat: null                # passes of the sequence; null: until failure or runout
      blocks:
        - {amplitude: 23040.0, mean: 28160.0, cycles: 1000}
        - {amplitude: 28150.0, mean: 34405.6, cycles: 100}

A spectrum, a table of levels with the cycles each has per pass, ordered (``order``:
``low-high-low`` by default; see :mod:`engine.fatigue.blocks` for the orders and why)::

    - waveform: spectrum
      frequency_hz: 20.0
      scale: 62555.6              # the levels are fractions of this (N); leave out: absolute
      order: low-high-low
      levels:
        - {max: 1.00, min: 0.10, cycles: 4}
        - {max: 0.90, min: 0.09, cycles: 60}

A level is ``amplitude`` (and ``mean``; left out: the mean of the row before it as written, 0 for
the first) or ``max`` and ``min``; ``cycles`` is a whole number. Either item must be its channel's
last segment: the channel repeats it (:class:`engine.commands.Repeat`) ``repeat`` times, then
the program ends (``duration_s`` must then end with the last pass), or until the run ends.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .commands import PeriodicSegment
from .fatigue.blocks import BlockLevel, BlockOrder, BlockShape, block_segments, order_levels
from .fatigue.compensation import CompensationMode
from .waveforms import MAX_FREQUENCY_HZ

Positive = Annotated[float, Field(gt=0)]
Frequency = Annotated[float, Field(gt=0, le=MAX_FREQUENCY_HZ)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class LevelSpec(_Model):
    """One row: ``amplitude`` [``mean``] or ``max`` and ``min``; ``cycles`` per pass."""

    # the forms not used are left out of dumps
    amplitude: Positive | None = Field(None, exclude_if=lambda v: v is None)
    mean: float | None = Field(None, exclude_if=lambda v: v is None)
    max: float | None = Field(None, exclude_if=lambda v: v is None)
    min: float | None = Field(None, exclude_if=lambda v: v is None)
    cycles: Annotated[int, Field(ge=1)]
    frequency_hz: Frequency | None = Field(None, exclude_if=lambda v: v is None)

    @model_validator(mode="after")
    def _one_form(self) -> LevelSpec:
        extremes = self.max is not None or self.min is not None
        if self.amplitude is not None and extremes:
            raise ValueError("give amplitude (and mean) or max and min, not both")
        if self.amplitude is None and not extremes:
            raise ValueError("give amplitude (and mean) or max and min")
        if extremes:
            if self.max is None or self.min is None:
                raise ValueError("max and min go together")
            if self.mean is not None:
                raise ValueError("max and min fix the mean; leave mean out")
            if not self.max > self.min:
                raise ValueError(f"max={self.max:g} must be above min={self.min:g}")
        return self

    def level(self, previous_mean: float, scale: float, frequency_hz: float) -> BlockLevel:
        """The row as a level (``previous_mean`` in absolute units, values × ``scale``)."""
        f = self.frequency_hz or frequency_hz
        if self.max is not None and self.min is not None:
            amp, mean = 0.5 * (self.max - self.min), 0.5 * (self.max + self.min)
            return BlockLevel(amp * scale, mean * scale, self.cycles, f)
        assert self.amplitude is not None
        mean = previous_mean if self.mean is None else self.mean * scale
        return BlockLevel(self.amplitude * scale, mean, self.cycles, f)


class _BlockProgramSpec(_Model):
    frequency_hz: Frequency
    shape: BlockShape = "sine"
    # the rows are fractions of this; None: absolute values
    scale: Positive | None = Field(None, exclude_if=lambda v: v is None)
    repeat: Annotated[int, Field(ge=1)] | None = None  # passes; None: until the run ends
    # peak_valley: per level (engine.fatigue.compensation); left out of dumps when off
    compensation: CompensationMode = Field("none", exclude_if=lambda v: v == "none")

    def _rows(self) -> list[LevelSpec]:
        raise NotImplementedError

    def table(self) -> list[BlockLevel]:
        """The rows as levels, in the order written."""
        out: list[BlockLevel] = []
        mean = 0.0
        for row in self._rows():
            b = row.level(mean, self.scale or 1.0, self.frequency_hz)
            out.append(b)
            mean = b.mean  # the next row's, when it leaves its mean out
        return out

    def pass_levels(self) -> list[BlockLevel]:
        """One pass, in the order played."""
        return self.table()

    def to_segments(self) -> list[PeriodicSegment]:
        return block_segments(self.pass_levels(), self.shape)


class BlocksSpec(_BlockProgramSpec):
    """``waveform: blocks``: constant-amplitude blocks in the order given, repeated."""

    waveform: Literal["blocks"]
    blocks: Annotated[list[LevelSpec], Field(min_length=1)]

    def _rows(self) -> list[LevelSpec]:
        return self.blocks


class SpectrumSpec(_BlockProgramSpec):
    """``waveform: spectrum``: a table of levels, ordered into a pass, repeated."""

    waveform: Literal["spectrum"]
    levels: Annotated[list[LevelSpec], Field(min_length=1)]
    order: BlockOrder = "low-high-low"
    seed: int | None = Field(None, exclude_if=lambda v: v is None)  # order: random only

    @model_validator(mode="after")
    def _seeded(self) -> SpectrumSpec:
        if self.order == "random" and self.seed is None:
            raise ValueError("order: random needs a seed (the same seed plays the same order)")
        if self.order != "random" and self.seed is not None:
            raise ValueError(f"seed is for order: random; order is {self.order}")
        return self

    def _rows(self) -> list[LevelSpec]:
        return self.levels

    def pass_levels(self) -> list[BlockLevel]:
        return order_levels(self.table(), self.order, self.seed)
