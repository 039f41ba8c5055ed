"""Timing of the closed loop over the emulated CAN bus (issue #6, part 6).

The unchanged run loop drives the CAN machine (master, python-can virtual bus, emulated CiA 402
drives backed by the simulated plant, all in this process) through a paper profile, paced to the
wall clock at the CAN control rate. Prints the achieved cycle rate, the lateness distribution of
the ticks against their absolute schedule, missed deadlines and cycles with late feedback; the
unpaced run shows the headroom.

    .venv/bin/python benchmarks/bench_can.py            # or: make bench-can
    .venv/bin/python benchmarks/bench_can.py --rate 400 --profile six-component --variant sine
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from engine.build import ControllerSettings, build_machine, build_run
from engine.can import bus_budget, can_machine_config, load_can_config
from engine.machine_config import load_machine
from engine.pacing import SimulatedTime, WallClock
from engine.profile import find_profile, load_profile
from engine.specimens import find_specimen, load_specimen
from server import paths
from server.simulate import settings_for_rate


def run(profile: str, variant: str, rate: float | None, can_file: str | None, paced: bool) -> None:
    prof = load_profile(find_profile(profile, paths.profile_dirs()))
    program = prof.program(variant)
    specimen = load_specimen(
        find_specimen(prof.specimen_for(variant) or "paper-steel", paths.specimen_dirs())
    )
    can_cfg = load_can_config(can_file)
    cfg = can_machine_config(load_machine(), can_cfg, rate_hz=rate)
    hz = cfg.rates.control_rate_hz
    machine = build_machine("can-emulated", cfg, specimen=specimen, can=can_cfg)
    settings = settings_for_rate(ControllerSettings(), hz)
    pacer = WallClock(1.0 / hz, keep_lateness=True) if paced else SimulatedTime()
    stamps: list[float] = []
    loop = build_run(
        machine,
        program,
        settings,
        pacer=pacer,
        on_tick=lambda *_: stamps.append(time.perf_counter()),
    )
    loop.submit("start")
    summary = loop.run()
    if len(stamps) < 2:
        machine.close()
        why = summary.end_reason
        raise SystemExit(f"{profile}/{variant}: the run ended before its ticks: {why}")
    wall = stamps[-1] - stamps[0]  # the ticks only: bring-up and homing excluded
    late = getattr(machine, "late_cycles", 0)
    machine.close()
    mode = "paced to the wall clock" if paced else "unpaced (as fast as possible)"
    print(f"{profile}/{variant}, {mode}, target {hz:.1f} Hz: {summary.end_reason}")
    print(f"  {summary.ticks} ticks in {wall:.2f} s: {(len(stamps) - 1) / wall:.0f} Hz achieved")
    if paced:
        lat = np.array(pacer.lateness) * 1e6  # type: ignore[union-attr]
        p50, p99 = np.percentile(lat, [50, 99])
        print(
            f"  lateness p50 {p50:.0f} µs, p99 {p99:.0f} µs, max {lat.max():.0f} µs; "
            f"missed deadlines (> 1 period) {summary.missed_deadlines}"
        )
    print(f"  cycles whose feedback timed out: {late}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default="tension-bending-torsion")
    ap.add_argument("--variant", default="triangle")
    ap.add_argument("--rate", type=float, help="control rate in Hz (default: highest that fits)")
    ap.add_argument("--can-file", help="CAN YAML (default: engine/data/can-default.yaml)")
    args = ap.parse_args()
    budget = bus_budget(load_can_config(args.can_file))
    print(
        f"bus budget: {budget.describe()}; max {budget.max_rate_hz:.0f} Hz at "
        f"{100 * budget.max_load:.0f} % load, default {budget.default_rate_hz:.1f} Hz"
    )
    # unpaced first: it also compiles the kernels, which would otherwise make the paced run late
    run(args.profile, args.variant, args.rate, args.can_file, paced=False)
    run(args.profile, args.variant, args.rate, args.can_file, paced=True)


if __name__ == "__main__":
    main()
