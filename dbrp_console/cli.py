"""The ``dbrp`` command line. Each subcommand lives in ``dbrp_console/commands/``
and exposes ``register(subparsers)``; its handler returns the exit code.

Exit codes: 0 success, 1 a run that did not succeed (no plan, failed step),
2 bad input (the message names the file, object or field).
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMAND_MODULES = [
    "plan_cmd",
    "validate_cmd",
    "run_cmd",
    "review_cmd",
    "bench_cmd",
    "scenes_cmd",
    "emulator_cmd",
    "vision_cmd",
    "calibrate_cmd",
]

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_NO_PLAN = 3


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dbrp", description="Tabletop rearrangement with dynamic buffers"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(f"dbrp_console.commands.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
