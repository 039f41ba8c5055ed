"""The CAN path on a plant that resolves the platform's leg modes (the open risk for hardware).

The default simulated plant takes one implicit-Euler step per tick, which damps the platform's
300–700 Hz leg modes numerically; a real machine does not. With 8 substeps and the drives'
linear set-point interpolation (docs/step-halving.md) the in-process simulator needs the
oversampled cells and ``state_timing: previous`` to stay stable. The CAN drives deliver one
cell sample per cycle, so the master's estimator is the one-sample one, and the paper's cases
fail over the bus. Measured (session 11, seed 0, 510 Hz, 8 substeps, linear):

- 5.1 triangle, p95 following error Fz / Mx / Mz: 2.70 / 5.05 / 12.51 % of A over the bus;
  2.72 / 5.50 / 13.74 % in the in-process simulator with the same one-sample estimator;
- 5.2 sine, after/before the drop: Fx 13.9×, Mx 307× over the bus (the simulator's one-sample
  estimator trips the machine's Mz limit).

The bus is not the cause; the estimator fed one sample per tick is. What would address it: the
drives' PDOs carrying a filtered cell value (a load-cell amplifier's anti-aliasing filter, with
the estimator aligned to it), within the bus budget of the engineering notes.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from engine.machine_config import MachineConfig
from server.outputs import run_figures
from server.simulate import simulate

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def resolved_machine_file(
    machine_config: MachineConfig, tmp_path_factory: pytest.TempPathFactory
) -> Path:
    cfg = machine_config.resolved_plant(8)
    path = tmp_path_factory.mktemp("machine") / "machine-resolved.yaml"
    path.write_text(yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False))
    return path


@pytest.mark.xfail(
    strict=True,
    reason="engine/CAN: one cell sample per cycle on a resolved plant (module docstring): "
    "5.1 triangle p95 Fz/Mx/Mz 2.70/5.05/12.51 % over the bus",
)
def test_case_5_1_triangle_over_can_on_a_resolved_plant(resolved_machine_file: Path) -> None:
    data, summary, ctx = simulate(
        "tension-bending-torsion",
        variant="triangle",
        specimen_ref=None,
        controller="adaptive",
        machine_file=str(resolved_machine_file),
        seed=0,
        machine_kind="can-emulated",
    )
    assert summary.end_reason == "program completed"
    figs = run_figures(data, ctx["program"], ctx["specimen_schedule"])
    p95 = {f["dof"]: f["error_p95"] for f in figs["dofs"]}
    assert all(v < 0.04 for v in p95.values()), p95
