"""Step-halving study of the closed loop (issue #2's open criterion): one profile variant run at
several plant substep counts, the p95 following error of each, and how much the recorded wrench
moves from one step size to the next.

    .venv/bin/python benchmarks/step_halving.py                      # six-component sine, 1,2,4
    .venv/bin/python benchmarks/step_halving.py --substeps 4,8,16 --interpolation linear
    .venv/bin/python benchmarks/step_halving.py --specimen paper-steel --controller pid
    .venv/bin/python benchmarks/step_halving.py --gains '{"feedback_filter_hz": 40}'
    .venv/bin/python benchmarks/step_halving.py --substeps 4,8,16 --interpolation linear \
        --state-timing previous --gains '{"bandwidth_ratio": 0.3}'   # docs/step-halving.md's R

It prints, per run, the end reason and p95 |cmd − meas| / A per wrench channel; then, for each
pair of successive step counts, the RMS and p99 of |Δ| / A of the measured (``meas_*``, eq. 4)
and the simulated true (``true_*``) wrench. The criterion is < 0.5 % for both. The run is
assembled as ``hexatest simulate`` assembles it (seed 0, SimulatedTime pacing).
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from pathlib import Path

import numpy as np

from engine import channels as ch
from engine.analysis import dof_figures
from engine.build import ControllerSettings, EstimatorSettings, build_machine, build_run
from engine.control import PidGains
from engine.machine_config import load_machine
from engine.profile import load_profile
from engine.specimens import load_specimen
from engine.units import WRENCH_NAMES

ROOT = Path(__file__).resolve().parent.parent
TOLERANCE = 0.005


def run(args: argparse.Namespace, substeps: int) -> tuple[str, np.ndarray, np.ndarray]:
    machine = load_machine(args.machine)
    actuator = machine.actuator.model_copy(update={"setpoint_interpolation": args.interpolation})
    rates = machine.rates.model_copy(update={"plant_substeps": substeps})
    machine = machine.model_copy(update={"actuator": actuator, "rates": rates})
    profile = load_profile(ROOT / "profiles" / f"{args.profile}.yaml")
    name = args.specimen or profile.specimen_for(args.variant)
    specimen = load_specimen(ROOT / "profiles" / "specimens" / f"{name}.yaml")
    program = profile.program(args.variant)
    sim = build_machine("sim", machine, specimen=specimen, seed=0)
    gains = PidGains(**json.loads(args.gains))
    estimator = EstimatorSettings(
        state_timing=args.state_timing, oversampled_cells=not args.no_oversampling
    )
    settings = ControllerSettings(kind=args.controller, gains=gains, estimator=estimator)
    loop = build_run(sim, program, settings)
    loop.submit("start")
    summary = loop.run()
    amplitudes = np.zeros(6)
    for info in program.channel_info():
        amplitudes[info.dof_index] = info.amplitude
    return summary.end_reason, np.concatenate(loop.recorder.drain()), amplitudes


def percent(values: np.ndarray) -> str:
    return " ".join(f"{n} {100 * v:8.3f}" for n, v in zip(WRENCH_NAMES, values, strict=True))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--profile", default="six-component")
    parser.add_argument("--variant", default="sine")
    parser.add_argument("--specimen", help="a profiles/specimens name (default: the profile's)")
    parser.add_argument("--controller", choices=("adaptive", "pid"), default="adaptive")
    parser.add_argument("--machine", type=Path, help="machine file (default: the packaged one)")
    parser.add_argument("--substeps", default="1,2,4", help="comma-separated plant substep counts")
    parser.add_argument("--interpolation", choices=("hold", "linear"), default="hold")
    parser.add_argument("--gains", default="{}", help="PidGains overrides as JSON")
    parser.add_argument("--state-timing", choices=("auto", "present", "previous"), default="auto")
    parser.add_argument(
        "--no-oversampling",
        action="store_true",
        help="with --state-timing previous: the strut law and eq. (4) on the tick's samples only",
    )
    args = parser.parse_args(argv)
    counts = [int(n) for n in args.substeps.split(",")]
    runs: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for n in counts:
        start = time.perf_counter()
        reason, data, amplitudes = run(args, n)
        p95 = np.array([f.error_p95 for f in dof_figures(data, amplitudes)])
        print(f"substeps {n:3d} ({time.perf_counter() - start:5.1f} s, {reason}, "
              f"t_end {data[-1, 0]:.3f} s)\n  p95 % of A   {percent(p95)}", flush=True)  # fmt: skip
        runs[n] = (data, amplitudes)
    converged = True
    for a, b in itertools.pairwise(counts):
        (da, amplitudes), (db, _) = runs[a], runs[b]
        rows = min(len(da), len(db))
        print(f"{a} vs {b} substeps, |Δ|/A %:")
        for prefix in ("meas", "true"):
            diff = np.abs(da[:rows, ch.span(prefix)] - db[:rows, ch.span(prefix)]) / amplitudes
            rms, p99 = np.sqrt(np.mean(diff**2, axis=0)), np.percentile(diff, 99, axis=0)
            print(f"  {prefix} RMS    {percent(rms)}\n  {prefix} p99    {percent(p99)}")
            converged &= bool(np.all(rms < TOLERANCE) and np.all(p99 < TOLERANCE))
    print(f"criterion (< {100 * TOLERANCE} % for every pair): {'met' if converged else 'not met'}")
    return 0 if converged else 1


if __name__ == "__main__":
    sys.exit(main())
