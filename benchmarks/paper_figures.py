"""The README's paper-case figures, measured again: case 5.1 and case 5.2 (issue #2).

Runs every case of the README's two tables through the same path as ``hexatest simulate`` (seed
0, the machine file given or the default one) and prints the tables in the README's layout, so
that a change of the default machine (its plant, say) re-measures them with one command.
``tests/engine/test_paper_cases.py`` asserts the same figures against the issue's thresholds.

Usage::

    .venv/bin/python benchmarks/paper_figures.py [--machine FILE] [--seed 0]

Takes ~10 s on the project's 2-vCPU VM (14 runs of ~2 s simulated time).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:  # run as a script from anywhere
    sys.path.insert(0, str(REPO))

from engine import analysis  # noqa: E402
from engine import channels as ch  # noqa: E402
from server.outputs import run_figures  # noqa: E402
from server.simulate import simulate  # noqa: E402

CASE_5_1 = "tension-bending-torsion"
CASE_5_2 = "six-component"


def run(
    profile: str,
    variant: str,
    controller: str,
    specimen: str | None,
    *,
    machine: Path | None,
    seed: int,
) -> tuple[np.ndarray, dict[str, Any]]:
    data, summary, ctx = simulate(
        profile,
        variant=variant,
        specimen_ref=specimen,
        controller=controller,
        machine_file=machine,
        seed=seed,
    )
    if summary.end_reason != "program completed":
        raise SystemExit(f"{profile}/{variant}/{controller}: {summary.end_reason}")
    print(
        f"  ran {profile}/{variant}, {controller}, {specimen or 'the profile specimen'}", flush=True
    )
    return data, run_figures(data, ctx["program"], ctx["specimen_schedule"])


def pct(values: list[float]) -> str:
    return " | ".join(f"{100 * v:.2f} %" for v in values)


def ratios(values: list[float]) -> str:
    return " | ".join(f"{v:.2f}×" for v in values)


def case_5_1(machine: Path | None, seed: int) -> list[str]:
    rows = []
    for label, specimen in (("", None), (", 5× stiffer", "paper-steel-5x-stiffer"),
                            (", 5× softer", "paper-steel-5x-softer")):  # fmt: skip
        _, figs = run(CASE_5_1, "triangle", "adaptive", specimen, machine=machine, seed=seed)
        rows.append(
            f"| triangle 2.5 Hz{label}, following error p95 | "
            f"{pct([f['error_p95'] for f in figs['dofs']])} |"
        )
        if specimen is None:
            rows.append(
                f"| triangle, stiffness error where \\|F\\| > 10 % A | "
                f"{pct([f['stiffness_error_max'] for f in figs['dofs']])} |"
            )
    for label, specimen in (("", None), (", 5× stiffer", "paper-steel-5x-stiffer"),
                            (", 5× softer", "paper-steel-5x-softer")):  # fmt: skip
        _, figs = run(CASE_5_1, "square", "adaptive", specimen, machine=machine, seed=seed)
        rows.append(
            f"| square 3 Hz{label}, overshoot | {pct([f['overshoot'] for f in figs['dofs']])} |"
        )
    return ["| variant / specimen | Fz | Mx | Mz |", "|---|---|---|---|", *rows]


def case_5_2(machine: Path | None, seed: int, specimen: str | None = None) -> list[str]:
    """The case 5.2 table; on another ``specimen`` (the 5× stiffer one) without the classic PID
    rows."""
    rows = []
    extra = ""
    cases = [("sine", "adaptive"), ("sine", "pid"), ("triangle", "pid"), ("triangle", "adaptive")]
    for variant, controller in cases if specimen is None else cases[::3]:
        _, figs = run(CASE_5_2, variant, controller, specimen, machine=machine, seed=seed)
        name = "classic PID" if controller == "pid" else "adaptive"
        rows.append(f"| {variant}, {name} | {ratios([d['ratio'] for d in figs['drop']])} |")
        if (variant, controller) == ("sine", "adaptive"):
            kerr = max(d["stiffness_error_after"] for d in figs["drop"])
            gains = [d["gain_ratio"] for d in figs["drop"]]
            extra = (
                f"(sine, adaptive: stiffness error ≤ {100 * kerr:.1f} % from 0.1 s after the "
                f"drop, gains rise {min(gains):.1f}–{max(gains):.1f}×)"
            )
    data, figs = run(CASE_5_2, "rectangular", "adaptive", specimen, machine=machine, seed=seed)
    amps = [f["amplitude"] for f in figs["dofs"]]
    for label, window in (("before", analysis.BEFORE_DROP), ("after", analysis.AFTER_DROP)):
        over = [analysis.overshoot(data, i, a, window=window) for i, a in enumerate(amps)]
        rows.append(f"| rectangular, adaptive, overshoot {label} the drop | {pct(over)} |")
    true_as_meas = data.copy()
    true_as_meas[:, ch.span("meas")] = data[:, ch.span("true")]
    over = [analysis.overshoot(true_as_meas, i, a) for i, a in enumerate(amps)]
    rows.append(f"| rectangular, adaptive, true overshoot, every plateau | {pct(over)} |")
    head = [
        "| variant, controller | Fx | Fy | Fz | Mx | My | Mz |",
        "|---|---|---|---|---|---|---|",
    ]
    return [*head, *rows, "", extra]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--machine", type=Path, default=None, help="machine file (default: built-in)"
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print("case 5.1 …", flush=True)
    t51 = case_5_1(args.machine, args.seed)
    print("case 5.2 …", flush=True)
    t52 = case_5_2(args.machine, args.seed)
    print()
    print("Case 5.1 (following error p95, stiffness error and overshoot, of the amplitude):")
    print("\n".join(t51))
    print()
    print("Case 5.2 (p95 error after the drop, from 1.0 s, over before it, 0.3–0.7 s; overshoots):")
    print("\n".join(t52))
    print()
    print("Case 5.2 on the 5× stiffer specimen (paper-softening-5x-stiffer), untuned:")
    print("\n".join(case_5_2(args.machine, args.seed, "paper-softening-5x-stiffer")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
