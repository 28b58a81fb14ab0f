"""``dbrp run``: one session end to end without the TUI (scripts and tests)."""

from __future__ import annotations

import math
import sys

from dbrp_console.headless import EXIT_BAD_INPUT, RunOptions, run_headless
from drivers.registry import driver_names
from planning import DEFAULT_PLANNER, PLANNERS


def register(sub) -> None:
    p = sub.add_parser(
        "run",
        help="run a whole session without the TUI",
        description="Connect, capture, plan, execute and check a scene without the console. "
        "With --driver sim the PyBullet stand-in lays out the scene's start; with "
        "serial the table is taken to be in the start arrangement. Exit 0 only "
        "when every step was acknowledged (and on the stand-in the goal was reached).",
    )
    p.add_argument("--driver", choices=driver_names(), required=True)
    p.add_argument("--port", metavar="URL", help="serial port URL (serial driver)")
    p.add_argument(
        "--profile", metavar="FILE", help="robot profile TOML (default: the bundled delta.toml)"
    )
    p.add_argument("--scene", required=True, metavar="FILE", help="task scene file")
    p.add_argument("--planner", default=DEFAULT_PLANNER, choices=PLANNERS)
    p.add_argument("-t", "--time-limit", type=float, default=5.0, metavar="SECONDS")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--budget",
        type=int,
        metavar="N",
        help="stop the planner after N A* expansions or MCTS iterations (with --seed, the "
        "same plan every run, whatever the machine's speed); the time limit still applies",
    )
    p.add_argument(
        "--session-dir", metavar="DIR", help="session folder (default sessions/DATE-TIME)"
    )
    p.add_argument("--connect", metavar="URL", help="also stream to a running Rerun viewer")
    p.add_argument(
        "--yes", action="store_true", help="confirm that the robot may move without asking"
    )
    p.set_defaults(handler=run)


def run(args) -> int:
    if not args.yes:
        print("dbrp run: the robot will move without asking; add --yes to confirm", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not math.isfinite(args.time_limit) or args.time_limit <= 0:
        print(
            f"dbrp run: --time-limit: must be a positive number of seconds, got {args.time_limit}",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    if args.budget is not None and args.budget <= 0:
        print(f"dbrp run: --budget: must be a positive count, got {args.budget}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return run_headless(
        RunOptions(
            driver=args.driver,
            scene=args.scene,
            port=args.port,
            profile=args.profile,
            planner=args.planner,
            time_limit=args.time_limit,
            seed=args.seed,
            session_dir=args.session_dir,
            connect=args.connect,
            budget=args.budget,
        )
    )
