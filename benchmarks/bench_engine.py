"""Engine benchmark: the closed loop of paper case 5.2 in simulated time on one core.

Runs the 2-s six-component case (profile ``six-component``, variant ``sine``, specimen
``paper-softening``, adaptive controller, sensor seed 0) at the machine's 1 kHz control rate with
the :class:`~engine.pacing.SimulatedTime` pacer, i.e. as fast as the CPU allows, and prints

- the wall time of ``RunLoop.run`` (the quickest of ``--runs`` uninstrumented runs; building
  the machine and loading the files is not timed),
- the speed factor, simulated seconds per wall second, against the 10× target and the 50× goal;
  simulated time is ticks × dt: the 2 s program plus the 0.1 s controlled unload ramp,
- the same for the one-substep plant (``MachineConfig.one_substep_plant``, the default before
  session 15, docs/step-halving.md), its runs alternating with the default's, and the default's
  tick as a ratio of its tick: what resolving the plant costs,
- the cost per tick split into kinematics, dynamics, estimator, controller, plant and other, from
  separate *instrumented* runs (the quickest of ``--runs``) with timers wrapped around the
  component methods (exclusive time: a wrapped call inside another is charged to its own
  component only). The speed factor never comes from an instrumented run.

Usage::

    .venv/bin/python benchmarks/bench_engine.py [--runs 3] [--cpu N] [--json PATH]

See benchmarks/README.md for what each figure contains and the latest results.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from host_probe import probed  # benchmarks/ is on sys.path as the script's folder

REPO = Path(__file__).resolve().parent.parent
PROFILE = REPO / "profiles" / "six-component.yaml"
SPECIMEN = REPO / "profiles" / "specimens" / "paper-softening.yaml"
VARIANT = "sine"
CONTROLLER = "adaptive"
SEED = 0
TARGET = 10.0  # speed factor the engine must reach (simulated s per wall s)
GOAL = 50.0  # speed factor we aim for
# The one-substep plant (MachineConfig.one_substep_plant, the default before session 15): timed
# too, alternating with the default runs, for what the default's resolved plant costs.

QUIET = 1.10  # a run is quiet if both its probes are within 10 % of the best probe

# The split: component → its parts, each charged with the exclusive time of some wrapped methods
# (see ``instrument``). Methods are wrapped on the instances of one run only.
COMPONENTS: dict[str, tuple[str, ...]] = {
    "kinematics": ("ik", "fk"),  # Hexapod.legs from Python; Newton FK (the estimator's: apart)
    "dynamics": ("terms",),  # PlatformDynamics from Python, plus its compiled form in kernels
    "estimator": ("state", "stiffness"),  # StateEstimator.update, StiffnessObserver.update
    "controller": ("update",),  # ForceController.update
    "plant": ("advance",),  # Plant.advance: drives, specimen, integration
    "other": ("sensors", "truth", "setpoint", "recording", "loop", "run"),
}


def pin_to_one_core(cpu: int | None) -> str:
    """Pin this process to one CPU (the last one allowed unless ``cpu`` is given)."""
    if not hasattr(os, "sched_setaffinity"):
        return "not pinned (os.sched_setaffinity is not available on this platform)"
    allowed = sorted(os.sched_getaffinity(0))
    chosen = allowed[-1] if cpu is None else cpu
    try:
        os.sched_setaffinity(0, {chosen})
    except OSError as err:
        return f"not pinned ({err})"
    return f"pinned to CPU {chosen} of {allowed}"


def build_loop(one_substep: bool = False) -> Any:
    """The benchmark case, assembled exactly as ``hexatest simulate`` assembles it; with
    ``one_substep`` on the one-substep plant (``MachineConfig.one_substep_plant``) instead of the
    machine file's; the estimator's ``auto`` timing follows."""
    from engine.build import ControllerSettings, build_machine, build_run
    from engine.machine_config import load_machine
    from engine.profile import load_profile
    from engine.specimens import load_specimen

    program = load_profile(PROFILE).program(VARIANT)
    machine_cfg = load_machine(None)
    if one_substep:
        machine_cfg = machine_cfg.one_substep_plant()
    machine = build_machine("sim", machine_cfg, specimen=load_specimen(SPECIMEN), seed=SEED)
    loop = build_run(machine, program, ControllerSettings(kind=CONTROLLER))
    loop.submit("start")
    return loop


@dataclass
class RunFigures:
    wall_s: float
    cpu_s: float  # process CPU time: wall minus the time other processes held the core
    ticks: int
    sim_s: float


def timed_run(loop: Any) -> RunFigures:
    c0, t0 = time.process_time(), time.perf_counter()
    summary = loop.run()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    if summary.end_reason != "program completed":
        raise SystemExit(f"benchmark run did not complete: {summary.end_reason}")
    return RunFigures(wall, cpu, summary.ticks, summary.ticks * loop.dt_s)


@dataclass
class Split:
    """Exclusive wall time per category, from timers wrapped around methods."""

    exclusive: dict[str, float] = field(default_factory=lambda: defaultdict(float))
    calls: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    _stack: list[list[float]] = field(default_factory=list)

    def wrap(self, obj: Any, name: str, category: str) -> None:
        fn = getattr(obj, name, None)
        if fn is None:
            return
        stack, exclusive, calls, clock = self._stack, self.exclusive, self.calls, time.perf_counter

        def timed(*args: Any, **kwargs: Any) -> Any:
            frame = [0.0]  # time spent in wrapped calls made from this one
            stack.append(frame)
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                elapsed = clock() - t0
                stack.pop()
                exclusive[category] += elapsed - frame[0]
                calls[category] += 1
                if stack:
                    stack[-1][0] += elapsed

        setattr(obj, name, timed)


def instrument(loop: Any) -> Split:
    split = Split()
    machine = loop.machine
    plant = machine.plant
    hexapods = (plant.hexapod, loop.estimator.hexapod, getattr(loop.controller, "hexapod", None))
    for hexapod in {id(h): h for h in hexapods if h is not None}.values():
        for name in ("legs", "leg_lengths", "jacobian"):
            split.wrap(hexapod, name, "kinematics/ik")
        split.wrap(hexapod, "forward", "kinematics/fk")
    for dynamics in {id(d): d for d in (plant.dynamics, loop.estimator.dynamics)}.values():
        for name in ("terms", "gravity", "mass_matrix", "bias"):
            split.wrap(dynamics, name, "dynamics/terms")
    split.wrap(loop.estimator, "update", "estimator/state")
    split.wrap(loop.stiffness, "update", "estimator/stiffness")
    split.wrap(loop.controller, "update", "controller/update")
    split.wrap(plant, "advance", "plant/advance")
    # 'other', itemised: sensor models, the truth record, the set-point (command program and
    # state logic), the recorder row, the rest of the tick ('loop', which also carries the
    # timers' own overhead) and, computed in ``measure``, RunLoop.run around the ticks ('run').
    split.wrap(machine, "read", "other/sensors")
    split.wrap(machine, "truth", "other/truth")
    split.wrap(loop, "_setpoint", "other/setpoint")
    split.wrap(loop, "_record", "other/recording")
    split.wrap(loop, "_tick", "other/loop")
    return split


def timer_overhead_s() -> float:
    """Cost of one wrapped call beyond the call itself (charged to the caller's component)."""
    split = Split()

    class Probe:
        def f(self) -> None:
            return None

    probe = Probe()
    plain = probe.f
    n = 200_000
    t0 = time.perf_counter()
    for _ in range(n):
        plain()
    bare = time.perf_counter() - t0
    split.wrap(probe, "f", "probe")
    wrapped = probe.f
    t0 = time.perf_counter()
    for _ in range(n):
        wrapped()
    return max(0.0, (time.perf_counter() - t0 - bare) / n)


def kernel_dynamics_s(calls: int = 1_000_000) -> float:
    """Seconds per M(θ) and C θ̇ + G computed inside a kernel
    (:func:`engine.kernels_dynamics.platform_terms`, called from compiled code, as the estimator's
    wrench kernel and the plant's linear period do once a tick each): timed apart in a compiled
    loop, since no Python timer reaches inside a kernel."""
    import numpy as np
    from numba import njit

    from engine.dynamics import PlatformDynamics
    from engine.kernels_dynamics import platform_terms

    @njit
    def repeat(  # type: ignore[no-untyped-def]  # noqa: PLR0917 - positional, as kernels
        n, R, twist, mass, lever, inertia, g, matrix, bias
    ):
        acc = 0.0
        for i in range(n):
            twist[3] = 1e-9 * i  # a new input each call: nothing to hoist out of the loop
            platform_terms(R, twist, mass, lever, inertia, g, matrix, bias)
            acc += bias[3]
        return acc

    loop = build_loop()
    dynamics: PlatformDynamics = loop.estimator.dynamics
    pose = loop.machine.plant.pose
    args = (pose.R, np.full(6, 0.1), *dynamics.body, np.empty((6, 6)), np.empty(6))
    repeat(10, *args)  # compile
    t0 = time.perf_counter()
    repeat(calls, *args)
    return (time.perf_counter() - t0) / calls


def kernel_fk_s(repeats: int = 20) -> tuple[float, float]:
    """(seconds, Newton iterations) per forward kinematics inside the estimator's kernel
    (:func:`engine.kernels_sensing.forward_motion` calls :func:`engine.kernels.forward_kinematics`
    once a tick): the FK of every tick of a benchmark run, each from its own tick's guess,
    recorded and then solved again ``repeats`` times in a compiled loop (no Python timer
    reaches inside a kernel)."""
    import numpy as np
    from numba import njit

    from engine.kernels import forward_kinematics
    from engine.kinematics import FK_MAX_ITERATIONS, FK_MAX_STEP, FK_TOLERANCE_M

    loop = build_loop()
    est = loop.estimator
    cases: list[tuple[Any, Any, Any]] = []
    solve = est._forward_motion

    def recording(lengths: Any, *args: Any) -> Any:
        cases.append((lengths.copy(), est.pose.p.copy(), est.pose.R.copy()))
        return solve(lengths, *args)

    est._forward_motion = recording
    timed_run(loop)
    targets = np.array([c[0] for c in cases])
    guesses_p, guesses_r = np.array([c[1] for c in cases]), np.array([c[2] for c in cases])

    @njit
    def repeat(  # type: ignore[no-untyped-def]  # noqa: PLR0917 - positional, as kernels
        reps, A, B, targets, guesses_p, guesses_r, tol, max_it, max_step, p, R, lengths, units,
        arms, jac, info,
    ):  # fmt: skip
        iterations = 0
        for _ in range(reps):
            for k in range(targets.shape[0]):
                p[:] = guesses_p[k]
                R[:, :] = guesses_r[k]
                forward_kinematics(
                    A, B, targets[k], p, R, tol, max_it, max_step, lengths, units, arms, jac, info
                )
                iterations += int(info[0])
        return iterations

    A, B = est.hexapod.joint_arrays
    args = (A, B, targets, guesses_p, guesses_r, FK_TOLERANCE_M, FK_MAX_ITERATIONS, FK_MAX_STEP)
    out = (np.empty(3), np.empty((3, 3)), np.empty(6), np.empty((6, 3)), np.empty((6, 3)))
    out = (*out, np.empty((6, 6)), np.empty(3))
    repeat(1, *args, *out)  # compile
    t0 = time.perf_counter()
    iterations = repeat(repeats, *args, *out)
    calls = repeats * len(targets)
    return (time.perf_counter() - t0) / calls, iterations / calls


def instrumented_run() -> tuple[Split, RunFigures, float]:
    loop = build_loop()
    split = instrument(loop)
    return split, timed_run(loop), loop.dt_s


def measure(runs: int) -> dict[str, Any]:
    results, coarse, probes = [], [], []
    for _ in range(runs):  # alternating, so that a drift of the shared host hits both alike
        run, pair = probed(lambda: timed_run(build_loop()))  # the host's pace around it
        results.append(run)
        probes.append(pair)
        coarse_loop = build_loop(one_substep=True)
        coarse.append(timed_run(coarse_loop))
    best = min(results, key=lambda r: r.wall_s)
    host = host_pace(results, probes, best)
    best_coarse = min(coarse, key=lambda r: r.wall_s)
    default_cfg = build_loop().machine.config
    # The split from the quickest of as many instrumented runs (the machine is shared: noise only
    # ever adds time).
    split, inst, dt_s = min((instrumented_run() for _ in range(runs)), key=lambda r: r[1].wall_s)
    ticks = inst.ticks
    parts = {
        f"{c}/{p}": 1e6 * split.exclusive.get(f"{c}/{p}", 0.0) / ticks
        for c, names in COMPONENTS.items()
        for p in names
    }
    # The dynamics computed inside kernels, once a tick in the estimator's and once in the
    # plant's (the wrapped ``terms`` only sees the Python callers: the fatigue and Python
    # substep paths): timed apart, moved from those components' exclusive time to dynamics.
    inner_us = 1e6 * kernel_dynamics_s()
    parts["dynamics/terms"] += 2 * inner_us
    parts["estimator/state"] -= inner_us
    parts["plant/advance"] -= inner_us
    # The estimator's FK, inside its kinematics kernel (the wrapped ``forward`` sees only the
    # Python callers): timed apart the same way, moved from the estimator to kinematics.
    fk_s, fk_iterations = kernel_fk_s()
    parts["kinematics/fk"] += 1e6 * fk_s
    parts["estimator/state"] -= 1e6 * fk_s
    # What the wrapped calls do not cover: RunLoop.run's own loop (pacer, command queue poll).
    parts["other/run"] = max(0.0, 1e6 * inst.wall_s / ticks - sum(parts.values()))
    breakdown = {c: sum(parts[f"{c}/{p}"] for p in names) for c, names in COMPONENTS.items()}
    n_calls = sum(split.calls.values())
    speed = best.sim_s / best.wall_s
    return {
        "case": {
            "profile": PROFILE.stem,
            "variant": VARIANT,
            "specimen": SPECIMEN.stem,
            "controller": CONTROLLER,
            "seed": SEED,
            "control_rate_hz": 1.0 / dt_s,
        },
        "ticks": best.ticks,
        "sim_s": best.sim_s,
        "wall_s": best.wall_s,
        "wall_s_runs": [r.wall_s for r in results],
        "cpu_s": best.cpu_s,
        "speed_factor": speed,
        "us_per_tick": 1e6 * best.wall_s / best.ticks,
        "target": TARGET,
        "goal": GOAL,
        "ratio_to_target": speed / TARGET,
        "ratio_to_goal": speed / GOAL,
        "plant_substeps": default_cfg.rates.plant_substeps,
        "setpoint_interpolation": default_cfg.actuator.setpoint_interpolation,
        "one_substep": {
            "plant_substeps": coarse_loop.machine.config.rates.plant_substeps,
            "setpoint_interpolation": coarse_loop.machine.config.actuator.setpoint_interpolation,
            "state_timing": coarse_loop.estimator.timing,
            "us_per_tick": 1e6 * best_coarse.wall_s / best_coarse.ticks,
            "speed_factor": best_coarse.sim_s / best_coarse.wall_s,
            "default_ratio": (best.wall_s / best.ticks) / (best_coarse.wall_s / best_coarse.ticks),
        },
        "split_us_per_tick": breakdown,
        "parts_us_per_tick": parts,
        "instrumented_us_per_tick": 1e6 * inst.wall_s / ticks,
        "timer_overhead_us_per_tick": 1e6 * timer_overhead_s() * n_calls / ticks,
        "kernel_dynamics_us_per_call": inner_us,
        "kernel_fk_us_per_call": 1e6 * fk_s,
        "kernel_fk_iterations_per_call": fk_iterations,
        "wrapped_calls_per_tick": n_calls / ticks,
        "host": host,
    }


def host_pace(
    results: list[RunFigures], probes: list[tuple[float, float]], best: RunFigures
) -> dict[str, Any]:
    """The host probe around each timed run (benchmarks/host_probe.py): its best, the runs
    whose probes before and after were both within ``QUIET`` of it, and the quickest run's
    tick in probe rounds (its µs over the mean of its two probes)."""
    best_probe = min(min(pair) for pair in probes)
    quiet = [max(pair) <= QUIET * best_probe for pair in probes]
    i = results.index(best)
    pair = probes[i]
    return {
        "probe_us_best": best_probe,
        "probe_us_runs": probes,
        "quiet_runs": sum(quiet),
        "quickest_run_probes": pair,
        "quickest_run_quiet": quiet[i],
        "tick_in_probe_rounds": (1e6 * best.wall_s / best.ticks) / (0.5 * sum(pair)),
    }


def print_report(fig: dict[str, Any], pinning: str) -> None:
    case = fig["case"]
    print(
        f"hexatest engine benchmark: {case['profile']}/{case['variant']}, specimen "
        f"{case['specimen']}, {case['controller']} controller, seed {case['seed']}, "
        f"{case['control_rate_hz']:.0f} Hz, simulated time"
    )
    print(f"python {platform.python_version()} on {platform.machine()}; {pinning}")
    runs = ", ".join(f"{w:.3f}" for w in fig["wall_s_runs"])
    print()
    print(f"  wall time      {fig['wall_s']:8.3f} s   (best of {len(fig['wall_s_runs'])}: {runs})")
    print(f"  cpu time       {fig['cpu_s']:8.3f} s   (same run; wall ≫ cpu means a busy machine)")
    print(f"  simulated      {fig['sim_s']:8.3f} s   ({fig['ticks']} ticks)")
    print(f"  per tick       {fig['us_per_tick']:8.1f} µs")
    print(
        f"  speed factor   {fig['speed_factor']:8.2f} ×   "
        f"{fig['ratio_to_target']:.2f} of the {fig['target']:.0f}× target, "
        f"{fig['ratio_to_goal']:.2f} of the {fig['goal']:.0f}× goal"
    )
    host = fig["host"]
    pair = host["quickest_run_probes"]
    print(
        f"  host pace      probe {host['probe_us_best']:.2f} µs a round at best; around the "
        f"quickest run {pair[0]:.2f} / {pair[1]:.2f} µs "
        f"({'quiet' if host['quickest_run_quiet'] else 'NOT quiet: the host was slow'})"
    )
    print(
        f"                 {host['quiet_runs']} of {len(host['probe_us_runs'])} runs quiet (both "
        f"probes within {100 * (QUIET - 1):.0f} % of the best); the tick = "
        f"{host['tick_in_probe_rounds']:.1f} probe rounds"
    )
    one = fig["one_substep"]
    print(
        f"  (the default plant: {fig['plant_substeps']} substeps a tick, "
        f"{fig['setpoint_interpolation']} set-points)"
    )
    print(
        f"  one substep    {one['us_per_tick']:8.1f} µs a tick, {one['speed_factor']:.2f} ×; the "
        f"default's tick is {one['default_ratio']:.2f} of it ({one['setpoint_interpolation']} "
        f"set-points, {one['state_timing']} state timing; the default before session 15)"
    )
    print()
    total = fig["instrumented_us_per_tick"]
    print("  µs per tick (quickest instrumented run, exclusive time)")
    print(f"  {'component':<14}{'µs':>9}{'share':>9}")
    for name, value in fig["split_us_per_tick"].items():
        print(f"  {name:<14}{value:9.1f}{100 * value / total:8.1f}%")
        parts = [(k, v) for k, v in fig["parts_us_per_tick"].items() if k.startswith(name + "/")]
        for key, v in parts if len(parts) > 1 else []:
            print(f"    {key.split('/', 1)[1]:<12}{v:9.1f}{100 * v / total:8.1f}%")
    print(f"  {'total':<14}{total:9.1f}")
    print(
        f"  (dynamics: M and C θ̇ + G inside the estimator's and the plant's kernels, "
        f"{fig['kernel_dynamics_us_per_call']:.2f} µs each, timed apart)"
    )
    print(
        f"  (kinematics: the estimator's FK inside its kernel, {fig['kernel_fk_us_per_call']:.2f} "
        f"µs a tick ({fig['kernel_fk_iterations_per_call']:.2f} Newton steps), timed apart; the "
        "plant's IK is inside its substeps)"
    )
    print(
        f"  (timers: {fig['wrapped_calls_per_tick']:.1f} wrapped calls per tick, "
        f"≈{fig['timer_overhead_us_per_tick']:.1f} µs/tick of overhead inside the split)"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--runs", type=int, default=3, help="runs of each kind (the quickest is kept)"
    )
    parser.add_argument("--cpu", type=int, help="CPU to pin to (default: the last allowed)")
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    pinning = pin_to_one_core(args.cpu)
    fig = measure(max(1, args.runs))
    fig["pinning"] = pinning
    fig["python"] = platform.python_version()
    print_report(fig, pinning)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(fig, indent=2) + "\n")
        print(f"\nfigures written to {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
