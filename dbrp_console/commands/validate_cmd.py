"""``dbrp validate SCENE PLAN``: replay a plan and report validity and cost."""

from __future__ import annotations

from dbrp_console.commands.common import InputError, add_catalogue_arg, fail, load_inputs
from planning.api import PLANNERS, stacking_of
from planning.interchange import describe
from planning.validate import PlanError, replay


def register(sub) -> None:
    p = sub.add_parser("validate", help="check a plan against a scene and recompute its cost")
    p.add_argument("scene", help="scene file")
    p.add_argument("plan", help="dbrp-plan/1 file")
    p.add_argument(
        "--paper-metric",
        action="store_true",
        help="mobile cost in the authors' ring numbering (to compare with their stored costs)",
    )
    p.add_argument(
        "--stacking",
        choices=("ds", "ss", "ns"),
        default=None,
        help="rules to check (default: from the plan's planner name, else ds)",
    )
    p.add_argument(
        "--mode", choices=("stationary", "mobile"), help="override the scene's robot mode"
    )
    add_catalogue_arg(p)
    p.set_defaults(handler=run)


def run(args) -> int:
    try:
        cat, scene, pl = load_inputs(args, need_plan=True)
    except InputError as exc:
        return fail(str(exc))
    stacking = args.stacking or (stacking_of(pl.planner) if pl.planner in PLANNERS else "ds")
    try:
        rep = replay(
            scene,
            pl.actions,
            stacking=stacking,
            paper_metric=args.paper_metric,
            catalogue=cat,
            check_waste=True,
        )
    except PlanError as exc:
        print(f"INVALID: {exc}")
        return 1
    metric = (
        "authors' ring metric" if args.paper_metric and scene.mode == "mobile" else "true metric"
    )
    print(
        f"valid: {len(pl.actions)} actions, cost {rep.cost:.6f} "
        f"({scene.mode}, {metric}, rules {stacking})"
    )
    if rep.assignment is not None:  # interchangeable groups: which goal each one took
        print(f"assignment reached: {describe(rep.assignment)}")
    if pl.cost and abs(pl.cost - rep.cost) > 1e-6 and not args.paper_metric:
        print(f"note: the plan file says cost {pl.cost:.6f}")
    if pl.scene and pl.scene != scene.name:
        print(f"note: the plan file was made for scene {pl.scene!r}, this is {scene.name!r}")
    if pl.mode != scene.mode:
        print(f"note: the plan file was made for the {pl.mode} robot, this scene is {scene.mode}")
    for w in rep.warnings:  # valid, but not good: the exit status stays 0
        print(f"warning: {w}")
    return 0
