"""The console: everything one running instance owns, built from Settings (no globals).

``Console.open`` migrates the database, brings the machine to a safe state by marking runs that
were live when the last instance died as interrupted, loads the built-in profiles, and creates
the run manager. ``close`` stops the live run under control before anything else goes away.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from prometheus_client import CollectorRegistry
from sqlalchemy import Engine
from sqlalchemy.orm import Session, sessionmaker

from engine.build import build_hexapod
from engine.kinematics import Hexapod
from engine.limits import LimitMonitor, load_limits
from engine.limits.config import LIMITS_FILE_ENV
from engine.machine_config import MachineConfig, load_machine

from . import paths
from .db import make_engine, make_sessionmaker, upgrade_to_head
from .live import Hub
from .metrics import make_registry
from .runs.manager import RunManager
from .services import profiles as profile_service
from .settings import Settings
from .store import runs as run_store
from .viz import LiveScene

if TYPE_CHECKING:
    from engine.can import CanConfig  # python-can is imported only when a CAN kind runs

log = logging.getLogger(__name__)


def machine_for(settings: Settings) -> tuple[MachineConfig, CanConfig | None]:
    """The machine file at the rate this console runs it: the machine file's (or the override)
    for the simulator; the CAN control rate, checked against the bus budget, for the CAN kinds."""
    machine = load_machine(str(settings.machine_file) if settings.machine_file else None)
    if settings.machine in ("can-emulated", "can"):
        from engine.can import can_machine_config, load_can_config  # python-can only for CAN

        can = load_can_config(str(settings.can_file) if settings.can_file else None)
        return can_machine_config(machine, can, rate_hz=settings.control_rate_hz), can
    if settings.control_rate_hz is not None:
        rates = machine.rates.model_copy(update={"control_rate_hz": settings.control_rate_hz})
        machine = machine.model_copy(update={"rates": rates})
    return machine, None


def machine_limits_status(machine: MachineConfig, hexapod: Hexapod) -> list[dict[str, Any]]:
    """The machine (outer) limit layer as the status bar lists it: name, kind, action, enabled
    and thresholds per channel (engine/data/limits-default.yaml)."""
    outer = load_limits(None)
    monitor = LimitMonitor(
        outer,
        None,
        home_nut_m=hexapod.home_lengths,
        stroke_m=machine.actuator.stroke_m,
        non_finite_action=outer.watchdog.non_finite.action,
    )
    return monitor.status()


@dataclass
class Console:
    settings: Settings
    db: Engine
    sessions: sessionmaker[Session]
    machine: MachineConfig
    hexapod: Hexapod
    hub: Hub
    runs: RunManager
    interrupted: list[int]
    metrics: CollectorRegistry = field(default_factory=CollectorRegistry)
    limits: list[dict[str, Any]] = field(default_factory=list)
    scene: LiveScene | None = None

    @classmethod
    def open(cls, settings: Settings) -> Console:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        db = make_engine(settings.database_url, sqlite_synchronous=settings.sqlite_synchronous)
        try:
            return cls._open(settings, db)
        except BaseException:  # e.g. a CAN rate the bus cannot carry: leave no connection open
            db.dispose()
            raise

    @classmethod
    def _open(cls, settings: Settings, db: Engine) -> Console:
        upgrade_to_head(db)
        sessions = make_sessionmaker(db)
        machine, can = machine_for(settings)
        hexapod, _ = build_hexapod(machine)
        if settings.limits_file is not None:
            # the engine processes of the runs read it too (engine.limits.load_limits); a bad
            # file stops the console here with a ConfigError naming the field
            os.environ[LIMITS_FILE_ENV] = str(settings.limits_file)
            load_limits(None)
        with sessions() as s:
            interrupted = run_store.mark_interrupted(s, settings.station)
            s.commit()
        if interrupted:
            log.warning(
                "runs %s were live when the console stopped: marked interrupted", interrupted
            )
        hub = Hub()
        scene = None
        if settings.viser_enabled:
            scene = LiveScene(
                hexapod,
                force_limit_n=machine.actuator.force_limit_n,
                control_rate_hz=machine.rates.control_rate_hz,
                host=settings.viser_host,
                port=settings.viser_port,
            ).start()
        console = cls(
            settings=settings,
            db=db,
            sessions=sessions,
            machine=machine,
            hexapod=hexapod,
            hub=hub,
            runs=RunManager(
                station=settings.station,
                machine=machine,
                sessions=sessions,
                hub=hub,
                commit_interval_s=settings.commit_interval_s,
                checkpoint_interval_s=settings.checkpoint_interval_s,
                frame_hz=settings.live_rate_hz,
                rt_priority=settings.engine_rt_priority,
                can=can,
                observer=scene,
            ),
            interrupted=interrupted,
            scene=scene,
        )
        console.metrics = make_registry(console)
        console.limits = machine_limits_status(machine, hexapod)
        with sessions() as s:
            profile_service.sync_builtins(s, console.profile_dirs())
            s.commit()
        return console

    def profile_dirs(self) -> list[Path]:
        return [*self.settings.profiles_dirs, *paths.profile_dirs()]

    def specimen_dirs(self) -> list[Path]:
        return [d / "specimens" for d in self.profile_dirs()]

    def close(self) -> None:
        self.runs.stop_all()
        if self.scene is not None:
            self.scene.stop()
        self.db.dispose()
