"""Records the loop makes every tick: slots dataclasses, immutable by convention, not frozen.

A frozen dataclass's ``__init__`` sets each field through ``object.__setattr__``, ~0.13 µs a field
on the project's VM: for the nine records of a tick (a reading, the estimated state, the control
output, poses, leg states, the truth) that was ~10 µs of the tick (docs/tick-cost.md). These
records are built once and never written to afterwards; :func:`tick_record` makes them plain
slots dataclasses that pickle as frozen slots dataclasses do (the list of field values), so a
checkpoint written while they were frozen still restores.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any, TypeVar, dataclass_transform

T = TypeVar("T")


@dataclass_transform()
def tick_record(cls: type[T]) -> type[T]:
    """``@dataclass(slots=True)``, pickled as ``@dataclass(frozen=True, slots=True)``."""
    made: type[T] = dataclass(slots=True)(cls)
    names = tuple(f.name for f in fields(made))  # type: ignore[arg-type]

    def getstate(self: Any) -> list[Any]:
        return [getattr(self, name) for name in names]

    def setstate(self: Any, state: list[Any]) -> None:
        for name, value in zip(names, state, strict=True):
            setattr(self, name, value)

    methods: dict[str, Callable[..., Any]] = {"__getstate__": getstate, "__setstate__": setstate}
    for name, method in methods.items():
        method.__qualname__ = f"{made.__qualname__}.{name}"
        setattr(made, name, method)
    return made
