"""``hexatest simulate``: run a profile headless on the simulated machine and write its results."""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from engine.build import ControllerSettings, build_machine, build_run, settings_for_rate
from engine.machine_config import load_machine
from engine.profile import Profile, find_profile, load_profile
from engine.runloop import RunSummary
from engine.specimens import find_specimen, load_specimen
from engine.units import WRENCH_NAMES, display_wrench

from . import paths
from .controller_args import add_controller_arguments
from .fatigue_outputs import write_cycles_csv, write_fatigue_plots
from .outputs import run_figures, write_plots, write_timeseries_csv


def add_simulate_parser(sub: Any) -> None:
    p = sub.add_parser("simulate", help="run a profile headless on the simulated machine")
    p.add_argument("profile", help="built-in profile name or a YAML file")
    p.add_argument("--variant", help="profile variant (default: the profile's default)")
    p.add_argument("--specimen", help="specimen YAML file or built-in name (default: profile's)")
    add_controller_arguments(p)
    p.add_argument("--machine", help="machine YAML file (default: the built-in machine)")
    p.add_argument(
        "--machine-kind",
        choices=["sim", "can-emulated"],
        default="sim",
        help="sim: the in-process simulator; can-emulated: the CAN path against emulated drives",
    )
    p.add_argument("--can-file", help="CAN YAML file for the CAN kinds (default: built-in)")
    p.add_argument("--out", required=True, type=Path, help="output directory")
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.set_defaults(func=run_simulate)


def controller_settings(
    profile: Profile, controller: str | None, adaptation: str | None
) -> ControllerSettings:
    """The profile's controller with the kind and the adaptation replaced where given (an
    adaptation without a kind is the adaptive controller's: the PID has none)."""
    doc = profile.controller_settings().model_dump()
    if adaptation is not None:
        doc["kind"] = "adaptive"
        doc["estimator"]["adaptation"] = adaptation
    if controller is not None:
        doc["kind"] = controller
    return ControllerSettings.model_validate(doc)


def simulate(
    profile_ref: str,
    *,
    variant: str | None,
    specimen_ref: str | None,
    controller: str | None,
    machine_file: str | None,
    seed: int,
    progress: Progress | None = None,
    machine_kind: str = "sim",
    can_file: str | None = None,
    control_rate_hz: float | None = None,
    adaptation: str | None = None,
) -> tuple[np.ndarray, RunSummary, dict[str, Any]]:
    """Run one simulation to the end; returns (samples, summary, context).

    ``controller`` (``pid``/``adaptive``) and ``adaptation`` (``rls``/``unloading``) replace the
    profile's controller's kind and adaptation where given (None: the profile's)."""
    profile = load_profile(find_profile(profile_ref, paths.profile_dirs()))
    variant = variant or profile.default_variant
    program = profile.program(variant)
    spec_ref = specimen_ref or profile.specimen_for(variant)
    if spec_ref is None:
        spec_ref = "paper-steel"
    specimen = load_specimen(find_specimen(spec_ref, paths.specimen_dirs()))
    machine_cfg = load_machine(machine_file)
    can_cfg = None
    if machine_kind != "sim":
        from engine.can import can_machine_config, load_can_config

        can_cfg = load_can_config(can_file)
        machine_cfg = can_machine_config(machine_cfg, can_cfg, rate_hz=control_rate_hz)
    elif control_rate_hz is not None:
        rates = machine_cfg.rates.model_copy(update={"control_rate_hz": control_rate_hz})
        machine_cfg = machine_cfg.model_copy(update={"rates": rates})
    settings = settings_for_rate(
        controller_settings(profile, controller, adaptation), machine_cfg.rates.control_rate_hz
    )
    machine = build_machine(machine_kind, machine_cfg, specimen=specimen, seed=seed, can=can_cfg)
    rate_hz = machine.config.rates.control_rate_hz
    # A fatigue profile's rows go through its waveform log, as in the console: only the logged
    # cycles' rows are kept (a 10^6-cycle HCF test is 5·10^7 ticks), with every cycle's summary;
    # its progress is cycles against the target or runout.
    log = profile.waveform_log(variant)
    f = profile.fatigue
    total = round(program.duration_s * rate_hz)
    if f is not None:
        total = f.cycles_target or f.runout_cycles
    task = progress.add_task("simulating", total=total) if progress is not None else None
    cycles: list[dict[str, Any]] = []

    def take(drained: list[np.ndarray]) -> None:
        if log is None:
            blocks.extend(drained)
            return
        for block in drained:
            kept, done = log.feed(block)
            if kept.shape[0]:
                blocks.append(kept)
            cycles.extend(asdict(c) for c in done)

    blocks: list[np.ndarray] = []
    try:
        loop = build_run(
            machine,
            program,
            settings,
            compensation=profile.compensation(variant),
            end_of_test=profile.end_of_test(variant),
            gauge_length_m=specimen.geometry.gauge_length_m,
        )
        loop.submit("start")
        thread = loop.start_thread()
        while thread.is_alive():
            thread.join(0.05)
            take(loop.recorder.drain())
            if progress is not None and task is not None:
                if log is None:
                    progress.update(task, completed=min(total, loop.recorder.rows_written))
                else:  # to failure or runout: the count says more than the % of the runout
                    n = log.cycles_done
                    what = f"cycle {n:,} of ≤ {total:,}"
                    progress.update(task, completed=min(total, n), description=what)
    finally:
        machine.close()
    summary = loop.last_summary
    take(loop.recorder.drain())
    if log is not None:
        tail = log.finish()
        if tail.shape[0]:
            blocks.append(tail)
    data = np.concatenate(blocks) if blocks else np.empty((0, 0))
    events = []
    while not loop.events.empty():
        events.append(asdict(loop.events.get()))
    context = {
        "profile": profile.name,
        "variant": variant,
        "specimen": specimen.name,
        "controller": settings.model_dump(mode="json"),
        "machine": machine_cfg.name,
        "machine_kind": machine_kind,
        "control_rate_hz": rate_hz,
        "seed": seed,
        "events": events,
        "specimen_schedule": [e.model_dump() for e in specimen.schedule],
        "program": program,
    }
    if f is not None:
        monitored = getattr(loop.end_of_test, "cycles", None)
        context["fatigue"] = {
            "channel": f.channel,
            "cycles_done": int(monitored) if isinstance(monitored, int) else log.cycles_done,
            "runout_cycles": f.runout_cycles,
            "cycles_target": f.cycles_target,
            "rows_kept": log.rows_kept if log is not None else 0,
            "ticks": loop.recorder.rows_written,
        }
        context["cycles"] = cycles
    return data, summary, context


def run_simulate(args: argparse.Namespace) -> int:
    console = Console()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    wall0 = time.perf_counter()
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>5.1f} %"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
        transient=False,
    ) as progress:
        data, summary, ctx = simulate(
            args.profile,
            variant=args.variant,
            specimen_ref=args.specimen,
            controller=args.controller,
            adaptation=args.adaptation,
            machine_file=args.machine,
            seed=args.seed,
            progress=progress,
            machine_kind=args.machine_kind,
            can_file=args.can_file,
        )
    wall = time.perf_counter() - wall0
    program = ctx.pop("program")
    cycles = ctx.pop("cycles", None)
    fatigue = ctx.get("fatigue")
    figures = {} if fatigue is not None else run_figures(data, program, ctx["specimen_schedule"])
    summary_doc = {
        **ctx,
        "end_state": str(summary.end_state),
        "end_reason": summary.end_reason,
        "ticks": summary.ticks,
        "rows": summary.rows,
        "dropped_blocks": summary.dropped_blocks,
        "simulated_s": summary.duration_s,
        "wall_s": wall,
        "speed_factor": summary.duration_s / wall if wall > 0 else None,
        "figures": figures,
    }
    write_timeseries_csv(out / "timeseries.csv", data)
    (out / "summary.json").write_text(json.dumps(summary_doc, indent=2, default=str))
    if fatigue is not None:  # the logged cycles' rows, and every cycle's summary
        write_cycles_csv(out / "cycles.csv", cycles or [])
        if not args.no_plots:
            write_fatigue_plots(out, data, cycles or [], fatigue["channel"])
        console.print(
            f"{summary.end_reason}: {fatigue['cycles_done']} cycles, {summary.duration_s:.1f} s "
            f"simulated in {wall:.1f} s ({summary_doc['speed_factor']:.1f}× real time); "
            f"{fatigue['rows_kept']} of {fatigue['ticks']} rows kept"
        )
        return 0 if str(summary.end_state) == "finished" else 1
    if not args.no_plots:
        write_plots(out, data, program)
    _print_table(console, summary_doc)
    return 0 if summary.end_reason == "program completed" else 1


def _print_table(console: Console, doc: dict[str, Any]) -> None:
    table = Table(title=f"{doc['profile']} / {doc['variant']} — {doc['controller']['kind']}")
    for col in ("DOF", "amplitude", "error p95", "error max", "stiffness err", "overshoot"):
        table.add_column(col, justify="right")
    for f in doc["figures"]["dofs"]:
        i = WRENCH_NAMES.index(f["dof"])
        amp, unit = display_wrench(f["amplitude"], i)
        over = "—" if f["overshoot"] is None else f"{100 * f['overshoot']:.2f} %"
        table.add_row(
            f["dof"],
            f"{amp:.3g} {unit}",
            f"{100 * f['error_p95']:.2f} %",
            f"{100 * f['error_max']:.2f} %",
            f"{100 * f['stiffness_error_max']:.2f} %",
            over,
        )
    console.print(table)
    for d in doc["figures"].get("drop", []):
        console.print(
            f"  {d['dof']}: error after drop {d['ratio']:.2f}× before, "
            f"stiffness error after {100 * d['stiffness_error_after']:.2f} %, "
            f"gains ×{d['gain_ratio']:.1f}"
        )
    console.print(
        f"{doc['end_reason']}: {doc['rows']} rows, {doc['simulated_s']:.3f} s simulated in "
        f"{doc['wall_s']:.2f} s wall ({doc['speed_factor']:.1f}× real time)"
    )
