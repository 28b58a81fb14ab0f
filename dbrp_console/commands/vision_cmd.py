"""``dbrp vision ...``: perception data and models.

``generate`` renders kitchen scene pairs for training and evaluation (the folder
format is in docs/architecture.md, "Vision data"). Further actions join the group by
appending a ``register(actions)`` function to :data:`ACTIONS`.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from collections.abc import Callable
from pathlib import Path

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
MAX_OBJECTS = 16


def _fail(msg: str) -> int:
    print(f"dbrp vision generate: {msg}", file=sys.stderr)
    return EXIT_BAD_INPUT


def output_problem(path: str | Path, option: str, folder: bool = False) -> str | None:
    """Why ``path`` (given as ``option``) cannot be written, or None: checked before any
    work starts, so a long run never ends in a traceback with nothing saved. A missing
    parent is fine (it is made) as long as the nearest existing one is a writable folder;
    ``folder``: the output is a folder (else a file)."""
    path = Path(path)
    if path.exists():
        if folder and not path.is_dir():
            return f"{option} {path}: exists and is not a folder"
        if not folder and path.is_dir():
            return f"{option} {path}: is a folder, expected a file name"
    above = path.parent if not path.exists() or not folder else path
    while not above.exists() and above != above.parent:
        above = above.parent
    if not above.is_dir():
        return f"{option} {path}: {above} is a file, not a folder"
    if not os.access(above, os.W_OK | os.X_OK):
        return f"{option} {path}: cannot write in {above}"
    return None


def parse_objects(text: str) -> tuple[int, int]:
    """``"LO-HI"`` or ``"N"`` to (LO, HI); raises ValueError with the reason."""
    m = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", text)
    if not m:
        raise ValueError(f"--objects must look like LO-HI (e.g. 4-12), got {text!r}")
    lo = int(m.group(1))
    hi = int(m.group(2)) if m.group(2) else lo
    if not 1 <= lo <= hi <= MAX_OBJECTS:
        raise ValueError(f"--objects needs 1 <= LO <= HI <= {MAX_OBJECTS}, got {lo}-{hi}")
    return lo, hi


def register_generate(actions) -> None:
    g = actions.add_parser(
        "generate",
        help="render kitchen scene pairs (initial and target images with labels)",
        description="Render N scene pairs of 4 to 12 kitchen objects (stacks in both "
        "arrangements, duplicates, objects side by side) with their cameras and ground "
        "truth from the segmentation mask. Pair K depends only on (--seed, K); pairs "
        "already complete in DIR are skipped, so an interrupted run resumes.",
    )
    g.add_argument("--count", type=int, required=True, metavar="N", help="number of pairs")
    g.add_argument("--seed", type=int, required=True, metavar="S")
    g.add_argument("-o", "--out", required=True, metavar="DIR")
    g.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="W",
        help="processes (default: the CPU count, at most 4)",
    )
    g.add_argument(
        "--objects", default="4-12", metavar="LO-HI", help="objects per scene (default 4-12)"
    )
    g.add_argument(
        "--jitter",
        choices=("none", "camera", "light", "both"),
        default="none",
        help="none: the training range; camera/light/both: stronger variation beyond it "
        "(to measure how perception degrades)",
    )
    g.add_argument("--size", type=int, nargs=2, default=(640, 640), metavar=("W", "H"))
    g.add_argument("--catalogue", default=None, help="catalogue file (default: bundled)")
    g.set_defaults(handler=generate_handler)


def _register_perception(actions) -> None:
    from dbrp_console.commands.vision_perception_cmd import register_perception

    register_perception(actions)


ACTIONS: list[Callable] = [register_generate, _register_perception]


def register(subparsers) -> None:
    p = subparsers.add_parser("vision", help="perception: training data and models")
    actions = p.add_subparsers(dest="vision_command", metavar="ACTION")
    actions.required = True
    for reg in ACTIONS:
        reg(actions)


def generate_handler(args: argparse.Namespace) -> int:
    if args.count < 1:
        return _fail(f"--count must be at least 1, got {args.count}")
    try:
        objects = parse_objects(args.objects)
    except ValueError as exc:
        return _fail(str(exc))
    workers = args.workers if args.workers is not None else min(os.cpu_count() or 1, 4)
    if workers < 1:
        return _fail(f"--workers must be at least 1, got {workers}")
    w, h = args.size
    if not (64 <= w <= 4096 and 64 <= h <= 4096):
        return _fail(f"--size must be between 64 and 4096 pixels a side, got {w}x{h}")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        return _fail(f"{out}: exists and is not a folder")

    from drivers.vision_data import DataSpec, VisionDataError, generate
    from planning.catalogue import CatalogueError, default_catalogue, load_catalogue
    from planning.kitchen import KitchenError

    try:
        cat = load_catalogue(args.catalogue) if args.catalogue else default_catalogue()
    except CatalogueError as exc:
        return _fail(str(exc))
    spec = DataSpec(seed=args.seed, objects=objects, jitter=args.jitter, width=w, height=h)

    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    progress = Progress(
        TextColumn("rendering pairs"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        transient=False,
        disable=not sys.stderr.isatty(),
        console=None,
    )
    task = progress.add_task("pairs", total=None)

    def on_pair(done: int, total: int) -> None:
        progress.update(task, completed=done, total=total)

    try:
        with progress:
            stats = generate(out, spec, args.count, workers, cat, on_pair)
    except (VisionDataError, KitchenError) as exc:
        print(f"dbrp vision generate: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT if isinstance(exc, VisionDataError) else EXIT_FAILED
    except OSError as exc:
        return _fail(f"{out}: cannot write ({exc.strerror or exc})")
    per = f", {stats.pair_seconds:.2f} s per pair in a worker" if stats.written else ""
    print(
        f"{out}: wrote {stats.written} pairs, kept {stats.skipped} already there "
        f"({stats.seconds:.1f} s with {workers} worker{'s' if workers != 1 else ''}{per}; "
        f"{stats.attempts - stats.written} layouts redrawn after the physics moved them)"
    )
    return EXIT_OK
