"""Where built-in profiles and specimens live (next to the source tree, or HEXATEST_PROFILES)."""

from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent


def profile_dirs() -> list[Path]:
    extra = os.environ.get("HEXATEST_PROFILES")
    dirs = [Path(p) for p in extra.split(os.pathsep)] if extra else []
    return [*dirs, REPO_ROOT / "profiles"]


def specimen_dirs() -> list[Path]:
    return [d / "specimens" for d in profile_dirs()]
