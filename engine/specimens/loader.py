"""Specimen files: find by name, load and validate, build the model the plant integrates."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from ..config_files import read_yaml_mapping
from ..errors import ConfigError
from .base import FractureCriterion, Specimen
from .config import SpecimenConfig
from .linear import LinearSpecimen
from .plastic import ElastoPlasticSpecimen
from .schedule import StiffnessSchedule

SPECIMEN_SUFFIX = ".yaml"


def _format_errors(err: ValidationError, source: str) -> str:
    lines = [f"{source}: invalid specimen file"]
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"]) or "(root)"
        msg = e["msg"].removeprefix("Value error, ")
        lines.append(f"  {loc}: {msg}")
    return "\n".join(lines)


def specimen_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> SpecimenConfig:
    """Validate a parsed specimen file.

    Raises:
        ConfigError: one ``loc: msg`` line per problem, naming the field and the limit.
    """
    try:
        return SpecimenConfig.model_validate(dict(data))
    except ValidationError as err:
        raise ConfigError(_format_errors(err, source)) from err


def load_specimen(path: str | Path) -> SpecimenConfig:
    """Read and validate one specimen YAML file."""
    return specimen_from_dict(read_yaml_mapping(path, "specimen file"), str(path))


def available_specimens(search_dirs: Sequence[Path]) -> list[str]:
    """Built-in names (file stems) found in ``search_dirs``, sorted, without duplicates."""
    names = {p.stem for d in search_dirs if d.is_dir() for p in d.glob(f"*{SPECIMEN_SUFFIX}")}
    return sorted(names)


def find_specimen(name_or_path: str | Path, search_dirs: Sequence[Path]) -> Path:
    """Resolve a built-in name (``<dir>/<name>.yaml``, first dir wins) or an existing file path.

    Raises:
        ConfigError: neither a file nor a known name; the message lists the available names.
    """
    candidate = Path(name_or_path)
    if candidate.is_file():
        return candidate
    name = str(name_or_path)
    if "/" not in name and "\\" not in name:
        stem = name.removesuffix(SPECIMEN_SUFFIX)
        for d in search_dirs:
            path = Path(d) / f"{stem}{SPECIMEN_SUFFIX}"
            if path.is_file():
                return path
    names = ", ".join(available_specimens(search_dirs)) or "(none)"
    where = ", ".join(str(d) for d in search_dirs) or "(no search directories)"
    raise ConfigError(
        f"specimen: {name!r} is neither a file nor a built-in specimen; available: {names} "
        f"(searched {where})"
    )


def build_specimen(cfg: SpecimenConfig) -> Specimen:
    """The factory: a linear (diagonal or coupled), an elastic–plastic or a fatigue specimen."""
    schedule = StiffnessSchedule([(e.start_s, e.end_s, e.factor) for e in cfg.schedule])
    fracture = None
    if cfg.fracture is not None:
        f = cfg.fracture
        fracture = FractureCriterion(
            plastic_limit=f.plastic_limit_array,
            max_force=f.max_force_array,
            residual_factor=f.residual_factor,
            duration_s=f.duration_s,
        )
    if cfg.fatigue is not None:
        from ..fatigue.specimen import FatigueSpecimen  # engine.fatigue imports this package

        g = cfg.geometry
        if g.gauge_length_m is None or g.diameter_m is None:  # SpecimenConfig checks this
            raise ConfigError(f"{cfg.name}: fatigue needs gauge_length_m and diameter_m")
        return FatigueSpecimen.from_config(
            cfg.fatigue,
            np.diag(cfg.stiffness_matrix),
            gauge_length_m=g.gauge_length_m,
            diameter_m=g.diameter_m,
            damping_s=cfg.damping_s,
            schedule=schedule,
            fracture=fracture,
        )
    if cfg.plastic is None:
        return LinearSpecimen(
            cfg.stiffness_matrix, damping_s=cfg.damping_s, schedule=schedule, fracture=fracture
        )
    return ElastoPlasticSpecimen(
        np.diag(cfg.stiffness_matrix),
        cfg.plastic.yield_force,
        cfg.plastic.hardening_ratio,
        damping_s=cfg.damping_s,
        schedule=schedule,
        fracture=fracture,
    )
