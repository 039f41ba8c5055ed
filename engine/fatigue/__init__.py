"""Fatigue: cyclic material laws, life curves, cycle counting, damage, the fatigue specimen,
and the pure helpers a fatigue test needs (cycle-logging schedule, stable cycle, end of test,
the per-tick end-of-test monitor and peak/valley compensation of the command), and block
loading: block programs and spectra and their Miner life.

Public names live here so the modules behind them can move. Import order matters: ``config``
(plain pydantic, imported by :mod:`engine.specimens.config`) comes before ``specimen`` (which
imports :mod:`engine.specimens.base`).
"""

from __future__ import annotations

from .blocks import (
    BlockLevel,
    BlockLifePrediction,
    order_levels,
    predict_block_life,
    program_levels,
)
from .compensation import CompensationSettings, CycleCorrection, PeakValleyCompensation
from .config import FatigueConfig, FatigueMaterialConfig, SofteningConfig
from .counting import CountedCycle, OnlineRainflow, Reversal, ReversalDetector, count_block
from .damage import CycleDamage, MinerDamage, Softening
from .endoftest import EndCriteria, EndOfTest, EndReason, StableCycleDetector
from .life import LifeModel, LifeModelKind, MeanStressCorrection
from .logplan import CycleLogPlan, LogSchedule
from .masing import MasingMaterial
from .material import FatigueMaterial, RambergOsgood
from .monitor import FatigueMonitor, MonitoredCycle
from .recording import WaveformLog, WaveformLogSpec
from .specimen import FatigueSpecimen
from .windows import CycleWindows, PeriodicSpan, SpanIndex, Window, periodic_spans, span_index

__all__ = [
    "BlockLevel",
    "BlockLifePrediction",
    "CompensationSettings",
    "CountedCycle",
    "CycleCorrection",
    "CycleDamage",
    "CycleLogPlan",
    "CycleWindows",
    "EndCriteria",
    "EndOfTest",
    "EndReason",
    "FatigueConfig",
    "FatigueMaterial",
    "FatigueMaterialConfig",
    "FatigueMonitor",
    "FatigueSpecimen",
    "LifeModel",
    "LifeModelKind",
    "LogSchedule",
    "MasingMaterial",
    "MeanStressCorrection",
    "MinerDamage",
    "MonitoredCycle",
    "OnlineRainflow",
    "PeakValleyCompensation",
    "PeriodicSpan",
    "RambergOsgood",
    "Reversal",
    "ReversalDetector",
    "Softening",
    "SofteningConfig",
    "SpanIndex",
    "StableCycleDetector",
    "WaveformLog",
    "WaveformLogSpec",
    "Window",
    "count_block",
    "order_levels",
    "periodic_spans",
    "predict_block_life",
    "program_levels",
    "span_index",
]
