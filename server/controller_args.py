"""The controller's command-line options, shared by ``hexatest simulate`` and ``hexatest run``:
both replace the profile's controller (its ``controller:``) only where they name one."""

from __future__ import annotations

from typing import Any


def add_controller_arguments(p: Any) -> None:
    p.add_argument(
        "--controller",
        choices=["pid", "adaptive"],
        help="default: the profile's controller (its `controller:`), else adaptive",
    )
    p.add_argument(
        "--adaptation",
        choices=["rls", "unloading"],
        help="what the adaptive controller follows: rls, the RLS stiffness (the paper's); "
        "unloading, the chord stiffness of each elastic unloading branch (specimens that yield "
        "in every cycle: LCF, HCF's first cycles). Default: the profile's, else rls; given "
        "alone, it selects the adaptive controller",
    )
