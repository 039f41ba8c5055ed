"""Console settings: environment (``HEXATEST_*``) and an optional settings file, read at the edge.

``Settings`` is built by the command line (``hexatest serve``) or a test and passed down; nothing
below reads the environment. The embedded default is the simulated machine with an SQLite file in
``./data``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, SecretStr, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

MachineKind = Literal["sim", "can-emulated", "can"]
Pacing = Literal["realtime", "fast"]


class Settings(BaseSettings):
    """Everything a console instance needs to start.

    Every field can be set as ``HEXATEST_<FIELD>`` in the environment or in the settings file
    named by ``HEXATEST_SETTINGS_FILE`` (dotenv format).
    """

    model_config = SettingsConfigDict(env_prefix="HEXATEST_", extra="forbid", frozen=True)

    data_dir: Path = Field(Path("data"), description="folder for the database and run files")
    database_url: str = Field(
        "", description="SQLAlchemy URL; empty: sqlite:///<data_dir>/hexatest.db"
    )
    station: str = Field("station-1", min_length=1, max_length=64, pattern=r"^[A-Za-z0-9._-]+$")
    machine: MachineKind = Field(
        "sim", description="machine kind: sim, can-emulated (emulated drives) or can (real)"
    )
    can_file: Path | None = Field(None, description="CAN YAML for CAN kinds (default: built-in)")
    limits_file: Path | None = Field(
        None, description="the machine's limits and watchdog YAML (default: built-in)"
    )
    machine_file: Path | None = Field(None, description="machine YAML (default: the built-in)")
    control_rate_hz: float | None = Field(
        None, gt=0, le=5000, description="override the machine file's control rate"
    )
    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    viser_port: int = Field(8080, ge=0, le=65535, description="3-D view port (0: any free)")
    viser_enabled: bool = Field(True, description="serve the live 3-D view (viser)")
    viser_host: str = Field("127.0.0.1", description="interface the 3-D view listens on")
    engine_rt_priority: int = Field(
        50, ge=0, le=99, description="SCHED_FIFO priority of the paced engine process; 0: off"
    )
    default_pacing: Pacing = Field("realtime", description="runs follow the wall clock or go fast")
    sqlite_synchronous: Literal["NORMAL", "FULL", "EXTRA"] = Field(
        "FULL", description="SQLite synchronous pragma (WAL mode); FULL survives power loss"
    )
    commit_interval_s: float = Field(0.1, gt=0, le=5, description="sample writer commit period")
    checkpoint_interval_s: float = Field(
        5.0, gt=0, le=60, description="fatigue runs: a resumable checkpoint at least this often"
    )
    profiles_dirs: tuple[Path, ...] = Field(
        (), description="extra profile folders searched before the built-in profiles/"
    )
    export_max_rows: int = Field(
        5_000_000, ge=1, description="largest sample export in rows (413 beyond: use t0/t1/every)"
    )
    log_format: Literal["text", "json"] = Field(
        "text", description="console logs as text lines or as JSON objects (one per line)"
    )
    log_level: Literal["DEBUG", "INFO", "WARNING", "ERROR"] = "INFO"
    live_rate_hz: float = Field(30.0, ge=5, le=120, description="live frames per second")
    # -- users, tokens and origins (server/auth, docs/security.md) --
    auth_secret: SecretStr = Field(
        SecretStr(""), description="login-token key (32+ chars); empty: <data_dir>/auth-secret"
    )
    token_ttl_s: int = Field(1800, ge=900, le=3600, description="login token lifetime [s]")
    cors_origins: tuple[str, ...] = Field((), description="origins allowed by CORS (exact)")
    ws_origins: tuple[str, ...] = Field(
        (), description="extra origins allowed on /ws/live (besides the console's own)"
    )
    login_rate_per_min: int = Field(10, ge=1, description="logins a minute per address and user")
    export_rate_per_min: int = Field(30, ge=1, description="data/report downloads a minute")

    @model_validator(mode="after")
    def _default_database(self) -> Settings:
        if not self.database_url:
            url = f"sqlite:///{(self.data_dir / 'hexatest.db').as_posix()}"
            object.__setattr__(self, "database_url", url)
        return self


def load_settings(env_file: Path | None = None, **overrides: object) -> Settings:
    """Settings from the environment, an optional dotenv file, then explicit overrides."""
    return Settings(_env_file=env_file, **overrides)  # type: ignore[call-arg]
