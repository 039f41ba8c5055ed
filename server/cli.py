"""The ``hexatest`` command line: the edge where files, progress bars and exit codes live."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from engine.errors import EngineError

from .admin_cli import add_migrate_parser
from .auth_cli import add_create_admin_parser
from .client import add_run_parser
from .errors import ServiceError
from .report_cli import add_report_parser
from .serve import add_serve_parser
from .simulate import add_simulate_parser


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hexatest",
        description="Operator console for a 6-DOF Stewart-platform material-testing machine.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    add_simulate_parser(sub)
    add_serve_parser(sub)
    add_run_parser(sub)
    add_report_parser(sub)
    add_migrate_parser(sub)
    add_create_admin_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (EngineError, ServiceError) as err:
        print(f"hexatest: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
