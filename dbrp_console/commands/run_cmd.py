"""``dbrp run``: one session end to end without the TUI (scripts and tests)."""

from __future__ import annotations

import math
import sys

from dbrp_console.commands.live import add_viewer_options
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
    p.add_argument(
        "--scene",
        metavar="FILE",
        help="task scene file (the stand-in lays it out; needed unless --images is given)",
    )
    p.add_argument(
        "--perception",
        choices=("vision", "oracle"),
        default="vision",
        help="where the objects come from: vision (the detector, default) or oracle (the "
        "stand-in's own ground truth, labelled ORACLE everywhere)",
    )
    p.add_argument(
        "--weights", metavar="FILE", help="perception weights (default: the shipped ones)"
    )
    p.add_argument(
        "--images",
        nargs=2,
        metavar=("INITIAL", "TARGET"),
        help="perceive these two image files instead of the stand-in camera (with --camera-file)",
    )
    p.add_argument(
        "--camera",
        metavar="DEVICE",
        help="capture with an OpenCV camera: a device index, stream URL or video file. The "
        "first capture is the target, the second the start (a video file: its next frame each "
        "time; a device: after you arrange the table and press Enter). No --scene needed: the "
        "table comes from the robot profile",
    )
    p.add_argument("--camera-file", metavar="FILE", help="the camera's calibration (dbrp-camera/1)")
    p.add_argument(
        "--verify-steps",
        action="store_true",
        help="after each step the camera looks; a difference from the belief stops the run",
    )
    p.add_argument(
        "--auto-replan",
        type=int,
        default=0,
        metavar="K",
        help="with --verify-steps: replan from the seen table up to K times without asking",
    )
    p.add_argument(
        "--settle",
        action="store_true",
        help="after the plan's steps, the camera looks and each object on the table is "
        "aligned with the target image by its pixels; one that lies 5 mm or more off (and "
        "is matched surely) is set down again by that shift, up to two rounds, then one "
        "look checks. Prints a line per move and a summary; its moves are costed apart "
        "from the plan's. Needs vision perception and a live camera (the stand-in's, or "
        "--camera with --camera-file); refused before the robot moves with --images, "
        "--perception oracle, or a robot's objects from --scene alone",
    )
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
        "--interchangeable",
        action="store_true",
        help="let look-alike duplicates (same class and size) fill each other's goals",
    )
    p.add_argument(
        "--session-dir", metavar="DIR", help="session folder (default sessions/DATE-TIME)"
    )
    add_viewer_options(p)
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
    if args.images and not args.camera_file:
        print("dbrp run: --images needs --camera-file FILE (dbrp-camera/1)", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.weights and args.perception == "oracle":
        print(
            "dbrp run: --weights: the oracle reads no weights (--perception vision does)",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    if args.images and args.perception == "oracle":
        print("dbrp run: --perception oracle knows only the stand-in's table", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.auto_replan < 0:
        print(
            f"dbrp run: --auto-replan: must be 0 or more, got {args.auto_replan}", file=sys.stderr
        )
        return EXIT_BAD_INPUT
    if args.images and args.camera:
        print("dbrp run: give --images or --camera, not both", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.camera and not args.camera_file:
        print(
            "dbrp run: --camera needs --camera-file FILE (dbrp-camera/1; dbrp calibrate makes "
            "one, and the console's Calibrate step)",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    if args.scene is None and not (args.images or args.camera):
        print(
            "dbrp run: --scene FILE is needed (or --images / --camera with --camera-file)",
            file=sys.stderr,
        )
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
            viewer_port=args.viewer_port if args.viewer else None,
            camera=args.camera,
            budget=args.budget,
            perception=args.perception,
            weights=args.weights,
            images=list(args.images) if args.images else None,
            camera_file=args.camera_file,
            verify_steps=args.verify_steps,
            auto_replan=args.auto_replan,
            interchangeable=args.interchangeable,
            settle=args.settle,
        )
    )
