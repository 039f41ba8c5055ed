"""Fatigue: cyclic material laws, life curves, cycle counting, damage, the fatigue specimen,
and the pure helpers a fatigue test needs (cycle-logging schedule, stable cycle, end of test).

Public names live here so the modules behind them can move. Import order matters: ``config``
(plain pydantic, imported by :mod:`engine.specimens.config`) comes before ``specimen`` (which
imports :mod:`engine.specimens.base`).
"""

from __future__ import annotations

from .config import FatigueConfig, FatigueMaterialConfig, SofteningConfig
from .counting import CountedCycle, OnlineRainflow, Reversal, ReversalDetector, count_block
from .damage import CycleDamage, MinerDamage, Softening
from .endoftest import EndCriteria, EndOfTest, EndReason, StableCycleDetector
from .life import LifeModel, LifeModelKind, MeanStressCorrection
from .logplan import CycleLogPlan, LogSchedule
from .masing import MasingMaterial
from .material import FatigueMaterial, RambergOsgood
from .specimen import FatigueSpecimen

__all__ = [
    "CountedCycle",
    "CycleDamage",
    "CycleLogPlan",
    "EndCriteria",
    "EndOfTest",
    "EndReason",
    "FatigueConfig",
    "FatigueMaterial",
    "FatigueMaterialConfig",
    "FatigueSpecimen",
    "LifeModel",
    "LifeModelKind",
    "LogSchedule",
    "MasingMaterial",
    "MeanStressCorrection",
    "MinerDamage",
    "OnlineRainflow",
    "RambergOsgood",
    "Reversal",
    "ReversalDetector",
    "Softening",
    "SofteningConfig",
    "StableCycleDetector",
    "count_block",
]
