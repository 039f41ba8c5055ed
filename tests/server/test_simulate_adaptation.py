"""``hexatest simulate --adaptation unloading``: the adaptive controller following the chord
stiffness of the unloading branches (engine.stiffness.unloading), chosen on the command line."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from engine.profile import find_profile, load_profile
from server import paths
from server.client import controller_request
from server.simulate import controller_settings

REPO = Path(__file__).resolve().parents[2]


def test_simulate_with_the_unloading_adaptation(tmp_path: Path) -> None:
    out = tmp_path / "square"
    cmd = [
        sys.executable, "-m", "server.cli", "simulate", "tension-bending-torsion",
        "--variant", "square", "--adaptation", "unloading", "--no-plots", "--out", str(out),
    ]  # fmt: skip
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller"]["estimator"]["adaptation"] == "unloading"
    with (out / "timeseries.csv").open() as f:
        rows = list(csv.DictReader(f))
    late = [r for r in rows if float(r["t"]) > 1.0]
    # the square wave's branches on the elastic paper specimen: its stiffness, within 5 %
    # (measured 1.7-3.2 % high on z, 2.3-4.1 % on rx and rz: the chord just after a shaped step)
    for dof in ("z", "rx", "rz"):
        ratio = np.array([float(r[f"kest_{dof}"]) / float(r[f"ktrue_{dof}"]) for r in late])
        assert abs(ratio - 1).max() < 0.05, (dof, ratio.min(), ratio.max())


@pytest.mark.parametrize(
    ("profile", "controller", "adaptation", "kind", "follows"),
    [
        ("hcf", None, None, "pid", "rls"),  # the profile's: the PID
        ("hcf", "adaptive", None, "adaptive", "rls"),
        ("hcf", None, "unloading", "adaptive", "unloading"),  # an adaptation: the adaptive's
        ("hcf", "pid", "unloading", "pid", "unloading"),  # the kind named wins
        ("six-component", None, None, "adaptive", "rls"),  # no `controller:`: the defaults
    ],
)
def test_the_command_line_replaces_the_profiles_controller_where_it_names_one(
    profile: str, controller: str | None, adaptation: str | None, kind: str, follows: str
) -> None:
    p = load_profile(find_profile(profile, paths.profile_dirs()))
    settings = controller_settings(p, controller, adaptation)
    assert (settings.kind, settings.estimator.adaptation) == (kind, follows)


def test_hexatest_run_names_a_controller_only_when_asked() -> None:
    assert controller_request(None, None) is None  # the console takes the profile's
    assert controller_request("pid", None) == {"kind": "pid"}
    assert controller_request(None, "unloading") == {
        "kind": "adaptive",
        "estimator": {"adaptation": "unloading"},
    }
