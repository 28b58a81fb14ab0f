"""The ``dbrp`` command line. Each subcommand lives in ``dbrp_console/commands/``
and exposes ``register(subparsers)``; its handler returns the exit code.

Exit codes: 0 success, 1 a run that did not succeed (a failed step, or a fault in the
code: one line, the traceback only with ``DBRP_TRACEBACK=1``), 2 bad input (the message
names the file, object or field; a path that cannot be read or written), 3 no plan.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

COMMAND_MODULES = [
    "plan_cmd",
    "validate_cmd",
    "bound_cmd",
    "run_cmd",
    "review_cmd",
    "bench_cmd",
    "scenes_cmd",
    "emulator_cmd",
    "vision_cmd",
    "calibrate_cmd",
]

# the subcommand each module registers: ``dbrp plan ...`` imports plan_cmd alone, so a
# quick plan does not pay for the robot, viewer and vision imports (about 3 s)
COMMAND_OF_MODULE = {name: name.removesuffix("_cmd") for name in COMMAND_MODULES}

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2
EXIT_NO_PLAN = 3


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The full parser, or (``only``: a subcommand's name) one with that subcommand alone;
    an unknown ``only`` gives the full parser, so argparse's own message lists them all."""
    modules = [m for m in COMMAND_MODULES if COMMAND_OF_MODULE[m] == only] or COMMAND_MODULES
    parser = argparse.ArgumentParser(
        prog="dbrp", description="Tabletop rearrangement with dynamic buffers"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in modules:
        importlib.import_module(f"dbrp_console.commands.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args_in = sys.argv[1:] if argv is None else argv
    first = args_in[0] if args_in and not args_in[0].startswith("-") else None
    parser = build_parser(only=first)
    args = parser.parse_args(args_in)
    try:
        return int(args.handler(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # a path the command could not read or write
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"dbrp: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # a fault no check foresaw: one line, never a traceback
        if os.environ.get("DBRP_TRACEBACK"):
            raise
        print(
            f"dbrp: internal error: {type(exc).__name__}: {exc} (a bug: please report it with "
            "the command; DBRP_TRACEBACK=1 shows where it happened)",
            file=sys.stderr,
        )
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
