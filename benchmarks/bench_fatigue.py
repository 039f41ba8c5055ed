"""Fatigue benchmark: how fast a virtual HCF test runs, and what it stores per decade of cycles.

Speed. The ``hcf`` profile's ``sine`` variant (Fz sine at 20 Hz, R = 0.1, σa = 560 MPa on the
AISI 4340 preset, peak/valley compensated, the profile's end-of-test monitor, fixed-gain PID) is
run for ``--cycles`` cycles (the monitor's cycles target) with the ``SimulatedTime`` pacer, on one
core, at the machine's 1 kHz control rate. Printed: wall and CPU time of ``RunLoop.run``,
simulated time, the **speed factor** (simulated s per wall s), **cycles per wall second**, and
the wall time to 10^6 and 10^7 cycles extrapolated at that rate. Two reference runs of the same
length separate the costs: the same program without compensation and monitor (what the fatigue
hooks cost per tick), and the paper's elastic specimen instead of the fatigue one (what the
Masing/rainflow/Miner specimen costs). Ratios: against the engine's 10× target and against
"10^6 cycles in 10 minutes" (1,667 cycles per wall second), issue #5 part 7's "in minutes".

Storage. :class:`engine.fatigue.CycleLogPlan` at 20 Hz and 1 kHz: full waveforms of the cycles
on the 1-2-5 schedule plus the per-cycle summary of every cycle; bytes in each decade of cycles
(waveforms: constant per decade; summaries: 9·10^k per decade), the total for 10^6 and 10^7
cycles, against the issue's 1 GB for a 10^7-cycle test; the same for the 1…9 schedule.

Usage::

    .venv/bin/python benchmarks/bench_fatigue.py [--cycles 1000] [--runs 1] [--cpu N] [--json PATH]

See benchmarks/README.md for what each figure contains and the latest results.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import yaml
from bench_engine import host_pace, pin_to_one_core  # benchmarks/ is on sys.path
from host_probe import probed

REPO = Path(__file__).resolve().parent.parent
PROFILE = REPO / "profiles" / "hcf.yaml"
SPECIMENS = REPO / "profiles" / "specimens"
VARIANT = "sine"
CONTROLLER = (
    "pid"  # see profiles/hcf.yaml: the adaptive loop is unstable on this preset's first loading
)
SEED = 0
TARGET = 10.0  # the engine's speed-factor target (benchmarks/bench_engine.py)
CYCLES_PER_S_GOAL = 1e6 / 600.0  # 10^6 cycles in 10 minutes
GB = 1e9


@dataclass
class Case:
    name: str
    specimen: str
    hooks: bool  # compensation + end-of-test monitor


CASES = (
    Case("hcf (compensated, monitored)", "smooth-steel-4340", True),
    Case("same, no fatigue hooks", "smooth-steel-4340", False),
    Case("same hooks, elastic specimen", "paper-steel", True),
)


@dataclass
class RunFigures:
    wall_s: float
    cpu_s: float
    ticks: int
    sim_s: float
    cycles: int


def build_loop(case: Case, cycles: int) -> tuple[Any, Any]:
    """The hcf profile's variant run for ``cycles`` cycles, as engine.build assembles it."""
    from engine.build import ControllerSettings, build_machine, build_run
    from engine.machine_config import load_machine
    from engine.profile import profile_from_dict
    from engine.recorder import SampleRecorder
    from engine.specimens import load_specimen

    doc = yaml.safe_load(PROFILE.read_text())
    doc["fatigue"]["cycles_target"] = cycles
    profile = profile_from_dict(doc, str(PROFILE))
    program = profile.program(VARIANT)
    specimen = load_specimen(SPECIMENS / f"{case.specimen}.yaml")
    machine = build_machine("sim", load_machine(None), specimen=specimen, seed=SEED)
    # the rows are filled every tick as in any run; nobody drains them here, so the full queue
    # drops blocks (a consumer's cost is not the engine's)
    loop = build_run(
        machine, program, ControllerSettings(kind=CONTROLLER), recorder=SampleRecorder(max_blocks=2)
    )
    monitor = profile.end_of_test(VARIANT)
    if case.hooks:
        loop.compensation = profile.compensation(VARIANT)
        loop.end_of_test = monitor
    else:  # the same length by the program clock: ramp + cycles
        from engine.commands import Program

        seg = program.segments("Fz")
        program = Program({"Fz": seg}, duration_s=1.0 + cycles / 20.0)
        loop.program = program
    loop.submit("start")
    return loop, monitor


def timed_run(case: Case, cycles: int) -> RunFigures:
    loop, monitor = build_loop(case, cycles)
    c0, t0 = time.process_time(), time.perf_counter()
    summary = loop.run()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    expected = f"cycles target {cycles} reached" if case.hooks else "program completed"
    if summary.end_reason != expected:
        raise SystemExit(f"{case.name}: the run ended with {summary.end_reason!r}")
    done = monitor.cycles if case.hooks else cycles
    return RunFigures(wall, cpu, summary.ticks, summary.ticks * loop.dt_s, done)


def speed(cases: tuple[Case, ...], cycles: int, runs: int) -> list[dict[str, Any]]:
    out = []
    for case in cases:
        timed_run(case, 20)  # warm-up: numba's cache load and first calls
        results, probes = [], []
        for _ in range(runs):  # the host's pace just before and after each run
            run, pair = probed(lambda: timed_run(case, cycles))  # noqa: B023 - called at once
            results.append(run)
            probes.append(pair)
        best = min(results, key=lambda f: f.wall_s)
        cps = best.cycles / best.wall_s
        out.append(
            {
                "case": case.name,
                **asdict(best),
                "host": host_pace(results, probes, best),
                "speed_factor": best.sim_s / best.wall_s,
                "us_per_tick": 1e6 * best.wall_s / best.ticks,
                "cycles_per_wall_s": cps,
                "wall_to_1e6_cycles_s": 1e6 / cps,
                "wall_to_1e7_cycles_s": 1e7 / cps,
            }
        )
    return out


def checkpoints(snapshots: int = 30) -> dict[str, Any]:
    """A snapshot of the HCF loop (engine.checkpoint): bytes and loop-thread time, restore time."""
    from engine.checkpoint import snapshot

    loop, _ = build_loop(CASES[0], 100)
    loop.begin()
    for tick in range(3000):  # ramp and 40 cycles: the specimen's memory and damage are live
        loop.step(tick)
    times, blob = [], b""
    for _ in range(snapshots):
        t0 = time.perf_counter()
        blob = snapshot(loop)
        times.append(time.perf_counter() - t0)
    fresh, _ = build_loop(CASES[0], 100)
    t0 = time.perf_counter()
    fresh.restore(blob)
    restore_s = time.perf_counter() - t0
    snap_s = sorted(times)[len(times) // 2]
    return {
        "bytes": len(blob),
        "snapshot_ms_median": 1e3 * snap_s,
        "snapshot_ms_max": 1e3 * max(times),
        "restore_ms": 1e3 * restore_s,
        "loop_share_at_5_s": snap_s / 5.0,
    }


def storage() -> dict[str, Any]:
    from engine.fatigue import CycleLogPlan, LogSchedule

    out: dict[str, Any] = {}
    for label, schedule in (("1-2-5", LogSchedule()), ("1..9", LogSchedule(tuple(range(1, 10))))):
        plan = CycleLogPlan(frequency_hz=20.0, schedule=schedule)
        out[label] = {
            "waveform_bytes_per_cycle": plan.waveform_bytes_per_cycle,
            "summary_bytes_per_cycle": plan.summary_bytes_per_cycle,
            "waveform_bytes_per_decade": plan.waveform_bytes_per_decade,
            "bytes_in_decade": {k: plan.bytes_in_decade(k) for k in range(7)},
            "total_1e6": plan.total_bytes(10**6),
            "total_1e7": plan.total_bytes(10**7),
        }
    return out


def report(figures: dict[str, Any]) -> None:
    print(f"python {platform.python_version()} on {platform.machine()}; {figures['pinning']}")
    print(f"virtual HCF: {figures['cycles']} cycles at 20 Hz, controller {CONTROLLER}, 1 kHz")
    print()
    head = f"  {'case':<32}{'wall s':>8}{'cpu s':>8}{'sim s':>8}{'×real':>7}{'µs/tick':>9}"
    print(head + f"{'cyc/s':>8}{'1e6 cyc':>10}{'1e7 cyc':>10}")
    for f in figures["speed"]:
        print(
            f"  {f['case']:<32}{f['wall_s']:8.2f}{f['cpu_s']:8.2f}{f['sim_s']:8.1f}"
            f"{f['speed_factor']:7.1f}{f['us_per_tick']:9.1f}{f['cycles_per_wall_s']:8.0f}"
            f"{f['wall_to_1e6_cycles_s'] / 60:8.0f} m{f['wall_to_1e7_cycles_s'] / 3600:8.1f} h"
        )
    for f in figures["speed"]:
        host = f["host"]
        print(
            f"  {f['case']:<32}host probe {host['probe_us_best']:.2f} µs at best, "
            f"{'quiet' if host['quickest_run_quiet'] else 'NOT quiet'} around the quickest run; "
            f"the tick = {host['tick_in_probe_rounds']:.1f} probe rounds"
        )
    main, bare, elastic = figures["speed"]
    print()
    print(
        f"  speed factor {main['speed_factor']:.1f}×: {main['speed_factor'] / TARGET:.2f} of the "
        f"{TARGET:.0f}× target; {main['cycles_per_wall_s']:.0f} cycles/s is "
        f"{main['cycles_per_wall_s'] / CYCLES_PER_S_GOAL:.3f} of 10^6 cycles in 10 minutes"
    )
    hooks = main["us_per_tick"] - bare["us_per_tick"]
    spec = main["us_per_tick"] - elastic["us_per_tick"]
    print(f"  fatigue hooks (compensation + monitor): {hooks:+.1f} µs/tick")
    print(f"  fatigue specimen vs the elastic one:     {spec:+.1f} µs/tick")
    c = figures["checkpoints"]
    print()
    print(
        f"  checkpoint (engine.checkpoint): {c['bytes'] / 1e3:.0f} kB, snapshot "
        f"{c['snapshot_ms_median']:.2f} ms median ({c['snapshot_ms_max']:.2f} max) in the loop's "
        f"thread, restore {c['restore_ms']:.1f} ms; every 5 s: "
        f"{100 * c['loop_share_at_5_s']:.3f} % of the loop's time"
    )
    print()
    print("  storage at 20 Hz, 1 kHz, 74 float64 channels (engine.fatigue.CycleLogPlan)")
    for label, s in figures["storage"].items():
        print(
            f"  schedule {label}: waveform {s['waveform_bytes_per_cycle']:,} B per logged cycle, "
            f"{s['waveform_bytes_per_decade']:,} B per decade; summary "
            f"{s['summary_bytes_per_cycle']} B per cycle"
        )
        for k, b in s["bytes_in_decade"].items():
            print(f"    decade 10^{k}..10^{k + 1}: {b:>14,} B")
        print(
            f"    total 10^6 cycles {s['total_1e6'] / 1e6:8.2f} MB, 10^7 cycles "
            f"{s['total_1e7'] / 1e6:8.2f} MB ({s['total_1e7'] / GB:.3f} of 1 GB)"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cycles", type=int, default=1000, help="cycles per timed run")
    ap.add_argument("--runs", type=int, default=1, help="timed runs per case; the quickest counts")
    ap.add_argument("--cpu", type=int, default=None, help="CPU to pin to (default: the last)")
    ap.add_argument("--json", type=Path, default=None, help="write every figure to this file")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(REPO))
    pinning = pin_to_one_core(args.cpu)
    figures = {
        "pinning": pinning,
        "cycles": args.cycles,
        "speed": speed(CASES, args.cycles, args.runs),
        "checkpoints": checkpoints(),
        "storage": storage(),
    }
    report(figures)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2))
        print(f"\nfigures written to {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
