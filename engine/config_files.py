"""Reading the engine's YAML files (machine, CAN, limits, specimen, profile) and reporting what
is wrong.

What the loaders share is here: the file is read, and it must be YAML and a mapping, or
:class:`ConfigError` says which of the three it is not; validation by a pydantic model reports
one ``loc: msg`` line per problem (:func:`format_validation_error`); a packaged default file is
loaded from ``engine/data`` (:func:`load_config`).
"""

from __future__ import annotations

from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from .errors import ConfigError


def parse_yaml_mapping(text: str, source: str, what: str) -> dict[str, Any]:
    """The YAML ``text`` as a mapping; ConfigError if it is not YAML or not a mapping."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f"{source}: not valid YAML: {err}") from err
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: a {what} is a mapping")
    return data


def read_yaml_mapping(path: str | Path, what: str) -> dict[str, Any]:
    """Read ``path`` and parse it as a YAML mapping (see :func:`parse_yaml_mapping`)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"{path}: cannot read {what} ({err.strerror})") from err
    return parse_yaml_mapping(text, str(path), what)


M = TypeVar("M", bound=BaseModel)


def format_validation_error(err: ValidationError, source: str, what: str) -> str:
    """One ``loc: msg`` line per error under a ``source: invalid <what>`` header.

    Cross-field checks of a model validator arrive as one root error whose message already holds
    ``loc: msg`` lines; those are emitted as they are.
    """
    lines = [f"{source}: invalid {what}"]
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"])
        if not loc and e["type"] == "value_error":
            lines.extend(f"  {line}" for line in str(e["ctx"]["error"]).splitlines())
        else:
            lines.append(f"  {loc or '(root)'}: {e['msg']}")
    return "\n".join(lines)


def validate_config(model: type[M], data: Mapping[str, Any], source: str, what: str) -> M:
    """``data`` validated by ``model``; ConfigError naming every field that is wrong."""
    try:
        return model.model_validate(dict(data))
    except ValidationError as err:
        raise ConfigError(format_validation_error(err, source, what)) from err


def load_config(model: type[M], path: str | Path | None, packaged: str, what: str) -> M:
    """The file at ``path`` validated by ``model``, or the packaged ``engine/data/<packaged>``."""
    if path is None:
        text = resources.files("engine.data").joinpath(packaged).read_text()
        return validate_config(model, parse_yaml_mapping(text, packaged, what), packaged, what)
    return validate_config(model, read_yaml_mapping(path, what), str(path), what)
