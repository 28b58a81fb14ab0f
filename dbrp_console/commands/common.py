"""Helpers shared by the ``dbrp`` subcommands: loading inputs with clear errors."""

from __future__ import annotations

import sys

from planning import (
    CatalogueError,
    PlanFileError,
    SceneError,
    load_catalogue,
    load_plan,
    load_scene,
)


def fail(message: str, code: int = 2) -> int:
    print(f"dbrp: error: {message}", file=sys.stderr)
    return code


def add_catalogue_arg(parser) -> None:
    parser.add_argument(
        "--catalogue",
        metavar="FILE",
        help="object catalogue (default: $DBRP_CATALOGUE, else the bundled catalogue.json)",
    )


def load_inputs(args, need_plan: bool = False):
    """(catalogue, scene, plan-or-None) from a command with --catalogue and --mode; raises
    InputError with a one-line message."""
    try:
        cat = load_catalogue(args.catalogue)
        scene = load_scene(args.scene, cat, mode=args.mode)
        plan = load_plan(args.plan, scene) if need_plan else None
    except (SceneError, CatalogueError, PlanFileError) as exc:
        raise InputError(_describe(exc)) from None
    return cat, scene, plan


def _describe(exc: Exception) -> str:
    if isinstance(exc, SceneError) and len(exc.problems) > 1:
        head = (
            f"{exc.source}: {len(exc.problems)} problems"
            if exc.source
            else f"{len(exc.problems)} problems"
        )
        return head + "\n" + "\n".join(f"  - {p}" for p in exc.problems)
    return str(exc)


class InputError(Exception):
    pass
